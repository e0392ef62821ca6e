"""Benchmark of the constrained norm-optimal step (:mod:`ilc.constrained.step`) and its QP solver.

One update of ``ilc.constrained_norm_optimal_step`` (build the sparse QP, solve, polish,
check, project) with each candidate solver behind the same adapter interface
(:class:`ilc.constrained.solve.QPSolver`): Clarabel (interior point, ``ilc.ClarabelSolver``), OSQP
(ADMM) and ProxQP (proxsuite's sparse proximal augmented Lagrangian), next to the baseline
measured in the same run: the unconstrained Riccati step ``ilc.norm_optimal_step``.

Models (default weights of ``ilc.NormOptimal``: ``Q = I``, ``r = 1e-7 ||G||^2``; the first
trial from ``u = 0`` on a smooth reference):

- ``two-link``: the paper's eq. 8 (``twolink_pin.paper``), dt = 1 ms, N = 8000 (2 inputs, 4
  states); target: one update <= 1 s.
- ``pd6``: a 6-DOF joint-space model under PD feedback (a seeded random SPD inertia),
  N = 4000 (6 inputs, 12 states); target <= 3 s.
- ``ur5``: ``ur5_robot`` of example-robot-data linearised by ``twolink_pin.Arm`` at a bent
  pose (gravity held), under the same PD feedback, N = 4000.

Limits: ``inactive`` (10 x the unconstrained step's peaks) and ``active`` (amplitude 0.8 x and
rate 0.5 x the peaks, per input). Columns: ``cold`` (no warm start), ``warm`` (trial 2's QP
warm-started from trial 1's solution), ``law`` (``ConstrainedNormOptimal.update`` on trial 2:
QP matrices built at setup, solver instance reused, warm start); error: ``max |u - u_ref|``
against the Riccati step (inactive) or against the best objective found (active: relative
objective excess); medians over ``--repeats`` (a solver slower than ``--slow`` seconds is timed
once).

Run: ``python benchmarks/bench_constrained.py [--repeats 3] [--models two-link pd6 ur5]
[--solvers clarabel osqp proxqp] [--quick]`` (``OPENBLAS_NUM_THREADS=1`` recommended).
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

import ilc
from ilc.constrained.polish import objective
from ilc.constrained.problem import StepProblem
from ilc.constrained.qp import SparseQP, qp_model
from ilc.constrained.solve import RawSolution, WarmStart
from ilc.model import lifted_norm
from ilc.norm_optimal import R_REL


class OSQPSolver:
    """OSQP (ADMM, cached factorisation; warm start from the previous primal)."""

    name = "osqp"

    def __init__(self, eps: float = 1e-6, time_limit: float = 120.0) -> None:
        self.eps, self.time_limit = eps, time_limit

    def solve(self, qp: SparseQP, warm_start: WarmStart | None) -> RawSolution:
        import osqp
        import scipy.sparse as sp

        a = sp.vstack([qp.A_eq, qp.G], format="csc")
        lo = np.concatenate([qp.b_eq, qp.low])
        hi = np.concatenate([qp.b_eq, qp.high])
        s = osqp.OSQP()
        s.setup(
            qp.P, qp.q, a, lo, hi, verbose=False, eps_abs=self.eps, eps_rel=self.eps,
            polishing=False, max_iter=100000, time_limit=self.time_limit,
        )  # fmt: skip
        if warm_start is not None:
            s.warm_start(x=warm_start.x)
        res = s.solve()
        y = np.asarray(res.y, dtype=float)[qp.A_eq.shape[0] :]
        status = str(res.info.status)
        x = np.asarray(res.x, dtype=float)
        return RawSolution(x, y, status, status == "solved", int(res.info.iter))


class ProxQPSolver:
    """proxsuite's sparse ProxQP (SparseCholesky backend; warm start from primal and duals)."""

    name = "proxqp"

    def __init__(self, eps: float = 1e-6, max_iter: int = 2000) -> None:
        self.eps, self.max_iter = eps, max_iter

    def solve(self, qp: SparseQP, warm_start: WarmStart | None) -> RawSolution:
        import scipy.sparse as sp
        from proxsuite import proxqp

        h = (qp.P + sp.triu(qp.P, 1).T).tocsc()
        s = proxqp.sparse.QP(qp.n_variables, qp.A_eq.shape[0], qp.G.shape[0])
        s.settings.eps_abs, s.settings.eps_rel = self.eps, 0.0
        s.settings.max_iter = self.max_iter
        s.settings.verbose = False
        s.settings.sparse_backend = proxqp.SparseBackend.SparseCholesky
        big = 1e20  # ProxQP's infinity
        s.init(h, qp.q, qp.A_eq, qp.b_eq, qp.G, np.maximum(qp.low, -big), np.minimum(qp.high, big))
        if warm_start is not None:
            s.settings.initial_guess = proxqp.InitialGuess.WARM_START
            s.solve(warm_start.x, np.zeros(qp.A_eq.shape[0]), warm_start.y_in)
        else:
            s.solve()
        info = s.results.info
        status = str(info.status).split(".")[-1]
        x = np.asarray(s.results.x, dtype=float)
        y = np.asarray(s.results.z, dtype=float)
        return RawSolution(x, y, status, status == "PROXQP_SOLVED", int(info.iter))


SOLVERS: dict[str, Callable[[], Any]] = {
    "clarabel": ilc.ClarabelSolver,
    "osqp": OSQPSolver,
    "proxqp": ProxQPSolver,
}


def _pd_closed_loop(a: np.ndarray, b: np.ndarray, kp: float, kd: float) -> np.ndarray:
    """``A - B [K_p I, K_d I]`` for a joint-space model ``x = [q, v]``, ``B = [0; M^-1]``."""
    n = b.shape[1]
    return a - b @ np.hstack([kp * np.eye(n), kd * np.eye(n)])


def model(name: str, quick: bool) -> tuple[ilc.LinearPlant, np.ndarray]:
    """The plant and the reference ``(N, m)`` of a benchmark model."""
    if name == "two-link":
        from twolink_pin import paper

        n = 800 if quick else 8000
        plant = ilc.LinearPlant(paper.A, paper.B, paper.C, 0.001, n)
    else:
        n = 400 if quick else 4000
        if name == "pd6":
            rng = np.random.default_rng(6)
            f = rng.standard_normal((6, 6))
            mass = f @ f.T / 6 + np.eye(6)
            a = np.zeros((12, 12))
            a[:6, 6:] = np.eye(6)
            b = np.vstack([np.zeros((6, 6)), np.linalg.inv(mass)])
        else:
            from twolink_pin import Arm, example_robot_urdf

            arm = Arm.from_urdf(example_robot_urdf("ur5_robot"))
            a, b = arm.linearize(np.array([0.0, -1.2, 1.4, -0.6, 1.2, 0.3]))
        a = _pd_closed_loop(a, b, 400.0, 40.0)
        c = np.hstack([np.eye(6), np.zeros((6, 6))])
        plant = ilc.LinearPlant(a, b, c, 0.001, n)
    t = np.arange(plant.n_samples) * plant.dt
    p = plant.n_outputs
    phase = np.arange(p)[None, :]
    ref = 0.5 * (1 - np.cos(2 * np.pi * t[:, None] / t[-1])) * np.sin(1.0 + phase) + 0.1 * np.sin(
        2 * np.pi * 3 * t[:, None] / t[-1] + phase
    )
    return plant, ref


def median_time(f: Callable[[], object], repeats: int, slow: float) -> tuple[float, Any]:
    """Median wall time of ``f()`` [s] and its last result (one call if it is slower than
    ``slow``)."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
        if times[0] > slow:
            break
    return statistics.median(times), out


def measure(
    plant: ilc.LinearPlant,
    ref: np.ndarray,
    weights: tuple[np.ndarray, np.ndarray],
    lim: tuple[np.ndarray, np.ndarray, np.ndarray],
    sname: str,
    repeats: int,
    slow: float,
) -> tuple[float, float, float, ilc.StepInfo, np.ndarray, float]:
    """Cold, warm and law-update times [s] of one solver, trial 1's info, input and objective."""
    q, r = weights
    a, b, c = plant.Ad, plant.Bd, plant.C
    u0 = np.zeros((plant.n_samples, plant.n_inputs))
    e0 = ref - plant.simulate(u0)

    def step(e: np.ndarray, u: np.ndarray, warm: Any = None) -> Any:
        return ilc.constrained_norm_optimal_step(
            a, b, c, e, u, q, r, *lim, warm_start=warm, solver=SOLVERS[sname]()
        )

    cold, (u1, info1) = median_time(lambda: step(e0, u0), repeats, slow)
    e1 = ref - plant.simulate(u1)
    warm, _ = median_time(lambda: step(e1, u1, info1.warm_start), repeats, slow)
    law = ilc.ConstrainedNormOptimal(q, r, *lim, solver=SOLVERS[sname]())
    law.setup(plant, ref)
    law.update(u0, e0, ilc.Trial(0, u0, ref - e0, e0, ref, plant, law.mask))
    tr1 = ilc.Trial(1, u1, ref - e1, e1, ref, plant, law.mask)
    saved = law._warm  # every repeat starts from trial 1's solution

    def law_update() -> Any:
        law._warm = saved
        return law.update(u1, e1, tr1)

    lawt, _ = median_time(law_update, repeats, slow)
    problem = StepProblem(qp_model(a, b, c, q, r, plant.n_samples), law.limits)
    qp = problem.qp(e0, u0, info1.warm_start.du_scale)  # trial 1's QP, in its units
    return cold, warm, lawt, info1, u1, objective(qp, info1.warm_start.x)


def bench(name: str, solvers: list[str], repeats: int, slow: float, quick: bool) -> None:
    plant, ref = model(name, quick)
    n, m = plant.n_samples, plant.n_inputs
    q = np.eye(plant.n_outputs)
    r = max(R_REL * lifted_norm(plant) ** 2, 1e-300) * np.eye(m)
    e0 = ref - plant.simulate(np.zeros((n, m)))
    a, b, c = plant.Ad, plant.Bd, plant.C
    step = ilc.norm_optimal_step  # the NumPy back end: the baseline docs/ilc.md reports
    base, du = median_time(lambda: step(a, b, c, q, r, e0, method="riccati"), repeats, slow)
    peak, rate = np.abs(du).max(axis=0), np.abs(np.diff(du, axis=0)).max(axis=0)
    print(
        f"\n{name}: N = {n}, m = {m}, n = {plant.n_states}, r = {r[0, 0]:.3g}; baseline "
        f"norm_optimal_step {base * 1e3:.1f} ms"
    )
    print(
        f"{'limits':9s} {'solver':9s} {'cold [s]':>9s} {'/base':>6s} {'warm [s]':>9s} "
        f"{'/base':>6s} {'law [s]':>8s} {'/base':>6s} {'iters':>6s} {'stage':>8s} "
        f"{'active':>7s} {'error':>9s} {'violation':>9s}"
    )
    modes = {
        "inactive": (-10 * peak, 10 * peak, 10 * rate),
        "active": (-0.8 * peak, 0.8 * peak, 0.5 * rate),
    }
    for mode, lim in modes.items():
        rows = []
        for sname in solvers:
            try:
                rows.append((sname, *measure(plant, ref, (q, r), lim, sname, repeats, slow)))
            except ilc.QPSolveError as exc:
                print(f"{mode:9s} {sname:9s} failed: {exc}")
        best = min((row[-1] for row in rows), default=np.nan)
        for sname, cold, warm, lawt, info, u1, obj in rows:
            err = float(np.abs(u1 - du).max()) if mode == "inactive" else (obj - best) / abs(best)
            print(
                f"{mode:9s} {sname:9s} {cold:9.3f} {cold / base:6.1f} {warm:9.3f} "
                f"{warm / base:6.1f} {lawt:8.3f} {lawt / base:6.1f} "
                f"{info.qp.solver_iterations:6d} {info.qp.stage[:8]:>8s} "
                f"{info.qp.n_active:7d} {err:9.2e} {info.violation:9.1e}"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--models", nargs="+", default=["two-link", "pd6", "ur5"])
    ap.add_argument("--solvers", nargs="+", default=list(SOLVERS))
    ap.add_argument("--slow", type=float, default=20.0, help="time once above this [s]")
    ap.add_argument("--quick", action="store_true", help="N / 10")
    args = ap.parse_args()
    warnings.simplefilter("ignore", ilc.InitialOutputWarning)
    for name in args.models:
        bench(name, args.solvers, args.repeats, args.slow, args.quick)


if __name__ == "__main__":
    main()
