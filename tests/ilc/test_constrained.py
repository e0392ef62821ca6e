"""ilc.ConstrainedNormOptimal and ilc.constrained_norm_optimal_step: equal to the unconstrained
step when no limit binds, within the limits when they do, optimal, sparse, and typed errors."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import ilc
from ilc.constrained.qp import build_qp, qp_model
from ilc.constrained.solve import RawSolution

N = 60


def _plant(n: int = N, d: bool = False) -> ilc.LinearPlant:
    """A damped 2-input, 2-output, 4-state plant (two coupled oscillators)."""
    a = np.array(
        [[0, 0, 1, 0], [0, 0, 0, 1], [-4.0, 1.0, -0.8, 0.1], [1.0, -3.0, 0.1, -0.6]], dtype=float
    )
    b = np.array([[0, 0], [0, 0], [1.0, 0.2], [-0.3, 1.5]])
    c = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
    dd = np.array([[0.05, 0.0], [0.01, 0.02]]) if d else None
    return ilc.LinearPlant(a, b, c, 0.05, n, D=dd)


def _reference(n: int = N) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)
    return np.stack([np.sin(2 * np.pi * t), 0.5 * (1 - np.cos(2 * np.pi * t))], axis=1)


def _step_data(plant: ilc.LinearPlant) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r = _reference(plant.n_samples)
    u = np.zeros((plant.n_samples, 2))
    e = r - plant.simulate(u)
    du = ilc.norm_optimal_step(plant.Ad, plant.Bd, plant.C, np.eye(2), 1e-3 * np.eye(2), e)
    return e, u, du


def test_loose_limits_give_the_unconstrained_step() -> None:
    plant = _plant()
    e, u, du = _step_data(plant)
    big = 10 * np.abs(du).max(axis=0)
    u_next, info = ilc.constrained_norm_optimal_step(
        plant.Ad, plant.Bd, plant.C, e, u, 1.0, 1e-3, -big, big, 10 * np.abs(du).max()
    )
    assert np.abs(u_next - (u + du)).max() <= 1e-6
    assert info.qp.polished and info.qp.n_active == 0 and info.violation == 0.0


def test_loose_limits_run_equals_norm_optimal_run() -> None:
    plant, r = _plant(), _reference()
    free = ilc.run(plant, r, ilc.NormOptimal(1.0, 1e-3), max_trials=6, tol=1e-9, stop="max")
    law = ilc.ConstrainedNormOptimal(1.0, 1e-3, -1e3, 1e3, 1e3)
    lim = ilc.run(plant, r, law, max_trials=6, tol=1e-9, stop="max")
    assert lim.n_trials == free.n_trials == 6
    assert np.abs(lim.u - free.u).max() <= 1e-6
    assert law.last_info is not None and law.last_info.qp.warm_started


def test_ltv_step_with_loose_limits_equals_the_riccati_ltv_step() -> None:
    plant = _plant()
    rng = np.random.default_rng(3)
    a = plant.Ad[None] * (1 + 0.02 * rng.standard_normal((N, 1, 1)))
    b = plant.Bd[None] + 0.01 * rng.standard_normal((N, 4, 2))
    e = rng.standard_normal((N, 2)) * 0.1
    u = 0.1 * rng.standard_normal((N, 2))
    du = ilc.norm_optimal_step(a, b, plant.C, np.eye(2), 1e-3 * np.eye(2), e)
    u_next, _ = ilc.constrained_norm_optimal_step(a, b, plant.C, e, u, 1.0, 1e-3, -1e3, 1e3)
    assert np.abs(u_next - (u + du)).max() <= 1e-6


def test_feedthrough_is_handled_like_the_lifted_norm_optimal() -> None:
    plant, r = _plant(d=True), _reference()
    free = ilc.run(
        plant, r, ilc.NormOptimal(1.0, 1e-3, method="lifted"), max_trials=3, tol=1e-9, stop="max"
    )
    lim = ilc.run(
        plant, r, ilc.ConstrainedNormOptimal(1.0, 1e-3, -1e3, 1e3), max_trials=3, stop="max"
    )
    assert np.abs(lim.u - free.u[: lim.n_trials]).max() <= 1e-6


def test_binding_limits_hold_on_every_trial() -> None:
    plant, r = _plant(), _reference()
    free = ilc.run(plant, r, ilc.NormOptimal(1.0, 1e-3), max_trials=8, tol=1e-9, stop="max")
    peak = np.abs(free.u).max(axis=(0, 1))
    rate = np.abs(np.diff(free.u, axis=1)).max()
    law = ilc.ConstrainedNormOptimal(1.0, 1e-3, -0.6 * peak, 0.6 * peak, 0.5 * rate)
    res = ilc.run(plant, r, law, max_trials=8, tol=1e-9, stop="max")
    limits = ilc.input_limits(-0.6 * peak, 0.6 * peak, 0.5 * rate, 2)
    assert res.n_trials == 8
    assert max(limits.violation(u) for u in res.u) <= 1e-9
    assert law.last_info is not None and law.last_info.qp.n_active > 0
    # the optimiser uses the limits: far better than the free law's input clipped
    clipped = plant.simulate(np.clip(free.u[-1], -0.6 * peak, 0.6 * peak))
    assert res.rms_error[-1] < np.sqrt(np.mean((r - clipped)[res.mask] ** 2))


def _objective(qp: ilc.constrained.qp.SparseQP, x: np.ndarray) -> float:
    p_full = qp.P + sp.triu(qp.P, 1).T
    return float(0.5 * x @ (p_full @ x) + qp.q @ x)


def test_the_constrained_step_is_the_optimum_of_the_lifted_qp() -> None:
    """Against the dense lifted QP in du alone, solved by Clarabel at a tight tolerance."""
    import clarabel

    plant = _plant(40)
    e, u, du = _step_data(plant)
    lo, hi, rate = -0.5 * np.abs(du).max(0), 0.4 * np.abs(du).max(0), 0.3 * np.abs(du).max()
    q_w, r_w = np.eye(2), 1e-3 * np.eye(2)
    u_next, info = ilc.constrained_norm_optimal_step(
        plant.Ad, plant.Bd, plant.C, e, u, q_w, r_w, lo, hi, rate
    )
    assert info.qp.n_active > 0
    g = plant.lifted()
    n = plant.n_samples
    hess = g.T @ g + 1e-3 * np.eye(2 * n)
    lin = -g.T @ e.reshape(-1)
    diff = sp.diags([np.ones(2 * n - 2), -np.ones(2 * n - 2)], [2, 0], shape=(2 * n - 2, 2 * n))
    rows = sp.vstack([sp.eye(2 * n), -sp.eye(2 * n), diff, -diff], format="csc")
    bound = np.concatenate([np.tile(hi, n), -np.tile(lo, n), np.full(4 * n - 4, rate)])
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = 1e-11
    cones = [clarabel.NonnegativeConeT(rows.shape[0])]
    ref = clarabel.DefaultSolver(sp.csc_matrix(np.triu(hess)), lin, rows, bound, cones, st).solve()
    x_ref = np.asarray(ref.x)
    dx = (u_next - u).reshape(-1)

    def cost(x: np.ndarray) -> float:
        return float(0.5 * x @ hess @ x + lin @ x)

    assert cost(dx) <= cost(x_ref) + 1e-9 * abs(cost(x_ref))
    assert np.abs(dx - x_ref).max() <= 1e-5 * (1 + np.abs(x_ref).max())


@pytest.mark.parametrize("n", [200, 400])
def test_the_qp_matrices_are_sparse_with_o_n_nonzeros(n: int) -> None:
    plant = _plant(n)
    model = qp_model(plant.Ad, plant.Bd, plant.C, 1.0, 1e-3, n)
    limits = ilc.input_limits(-1.0, 1.0, 0.1, 2)
    qp = build_qp(model, limits, np.zeros((n, 2)), np.zeros((n, 2)))
    nx, m = 4, 2
    for mat in (qp.P, qp.A_eq, qp.G):
        assert sp.issparse(mat)
    assert qp.P.nnz <= n * (nx + m) ** 2
    assert qp.A_eq.nnz <= n * nx * (1 + nx + m)
    assert qp.G.nnz <= 3 * n * m
    assert qp.G.shape == (n * m + (n - 1) * m, n * (nx + m))


def test_warm_start_skips_the_solver_on_the_same_problem() -> None:
    plant = _plant()
    e, u, _ = _step_data(plant)
    args = (plant.Ad, plant.Bd, plant.C, e, u, 1.0, 1e-3, -0.5, 0.45, 0.047)
    first, info = ilc.constrained_norm_optimal_step(*args)
    assert info.qp.polished and info.qp.n_active > 0
    again, info2 = ilc.constrained_norm_optimal_step(*args, warm_start=info.warm_start)
    assert info2.qp.stage == "warm" and info2.qp.solver_iterations == 0
    assert np.abs(again - first).max() <= 1e-9


def test_degenerate_limits_still_give_a_polished_input_within_them() -> None:
    """(u_max - u_min) / du_max = 20: a full swing at the rate limit makes both amplitude rows
    and the rate rows between them active (dependent rows)."""
    plant = _plant()
    e, u, _ = _step_data(plant)
    args = (plant.Ad, plant.Bd, plant.C, e, u, 1.0, 1e-3, -0.5, 0.5, 0.05)
    first, info = ilc.constrained_norm_optimal_step(*args)
    assert info.qp.polished
    assert ilc.input_limits(-0.5, 0.5, 0.05, 2).violation(first) <= 1e-9
    again, _ = ilc.constrained_norm_optimal_step(*args, warm_start=info.warm_start)
    assert np.abs(again - first).max() <= 1e-6


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"u_min": 1.0, "u_max": -1.0}, ilc.ILCValueError, "u_min"),
        ({"du_max": -0.1}, ilc.ILCValueError, "du_max"),
        ({"u_max": float("nan")}, ilc.NonFiniteError, "u_max"),
        ({"u_min": [-1.0, -1.0, -1.0]}, ilc.ShapeError, "u_min"),
        ({"u_max": [[1.0, 1.0]]}, ilc.ShapeError, "u_max"),
    ],
)
def test_bad_limits_raise_typed_errors_naming_the_argument(
    kwargs: dict[str, object], error: type[Exception], match: str
) -> None:
    plant = _plant()
    e, u, _ = _step_data(plant)
    with pytest.raises(error, match=match):
        ilc.constrained_norm_optimal_step(plant.Ad, plant.Bd, plant.C, e, u, 1.0, 1.0, **kwargs)
    with pytest.raises(error, match=match):
        ilc.run(
            plant,
            _reference(),
            ilc.ConstrainedNormOptimal(1.0, 1.0, **kwargs),
            max_trials=2,
            stop="max",
        )


def test_bad_arrays_raise_typed_errors_naming_the_argument() -> None:
    plant = _plant()
    e, u, _ = _step_data(plant)
    step = ilc.constrained_norm_optimal_step
    with pytest.raises(ilc.ShapeError, match=r"^e:"):
        step(plant.Ad, plant.Bd, plant.C, e[:, :1], u, 1.0, 1.0)
    with pytest.raises(ilc.ShapeError, match=r"^u:"):
        step(plant.Ad, plant.Bd, plant.C, e, u[:-1], 1.0, 1.0)
    with pytest.raises(ilc.ShapeError, match=r"^A:"):
        step(np.stack([plant.Ad] * (N - 1)), plant.Bd, plant.C, e, u, 1.0, 1.0)
    with pytest.raises(ilc.NonFiniteError, match=r"^e:"):
        step(plant.Ad, plant.Bd, plant.C, np.full_like(e, np.nan), u, 1.0, 1.0)
    with pytest.raises(ilc.ILCValueError, match=r"^R:"):
        step(plant.Ad, plant.Bd, plant.C, e, u, 1.0, 0.0)


def test_a_first_input_outside_the_limits_is_refused() -> None:
    plant = _plant()
    law = ilc.ConstrainedNormOptimal(1.0, 1e-3, -0.5, 0.5)
    with pytest.raises(ilc.ILCValueError, match=r"^u0:") as info:
        ilc.run(plant, _reference(), law, u0=np.ones((N, 2)), max_trials=3, stop="max")
    assert info.value.argument == "u0"


class _FailingSolver:
    name = "failing"

    def __init__(self, how: str) -> None:
        self.how = how

    def solve(self, qp: ilc.constrained.qp.SparseQP, warm_start: object) -> RawSolution:
        if self.how == "raise":
            raise RuntimeError("solver internals exploded")
        x = np.full(qp.n_variables, np.nan)
        return RawSolution(x, np.zeros(qp.G.shape[0]), "PrimalInfeasible", False, 3)


@pytest.mark.parametrize("how", ["raise", "infeasible"])
def test_a_solver_failure_is_an_ilc_error(how: str) -> None:
    plant = _plant()
    e, u, _ = _step_data(plant)
    with pytest.raises(ilc.QPSolveError, match="failing"):
        ilc.constrained_norm_optimal_step(
            plant.Ad, plant.Bd, plant.C, e, u, 1.0, 1e-3, -0.5, 0.5, solver=_FailingSolver(how)
        )
    law = ilc.ConstrainedNormOptimal(1.0, 1e-3, -0.5, 0.5, solver=_FailingSolver(how))
    with pytest.raises(ilc.QPSolveError, match="after trial 1"):
        ilc.run(plant, _reference(), law, max_trials=3, stop="max")


def test_on_failure_diverge_reports_a_diverged_run() -> None:
    plant = _plant()
    law = ilc.ConstrainedNormOptimal(
        1.0, 1e-3, -0.5, 0.5, solver=_FailingSolver("raise"), on_failure="diverge"
    )
    res = ilc.run(plant, _reference(), law, max_trials=3, stop="max")
    assert res.status == "diverged" and res.n_trials == 1
    assert "exploded" in law.failure


def test_an_iteration_starved_solver_never_leaks_its_exception() -> None:
    plant = _plant()
    e, u, _ = _step_data(plant)
    try:
        u_next, _ = ilc.constrained_norm_optimal_step(
            plant.Ad, plant.Bd, plant.C, e, u, 1.0, 1e-3, -0.3, 0.3, 0.02,
            solver=ilc.ClarabelSolver(max_iter=1),
        )  # fmt: skip
    except ilc.QPSolveError as exc:
        assert "clarabel" in str(exc)
    else:  # the polish rescued it: then it is within the limits
        assert ilc.input_limits(-0.3, 0.3, 0.02, 2).violation(u_next) <= 1e-9


def test_analyze_sees_the_unconstrained_map() -> None:
    plant = _plant(30)
    a = ilc.analyze(plant, ilc.ConstrainedNormOptimal(1.0, 1e-2, -5.0, 5.0))
    b = ilc.analyze(plant, ilc.NormOptimal(1.0, 1e-2))
    assert np.abs(a.map - b.map).max() <= 1e-8


def test_ltv_steps_with_warm_starts_stay_within_binding_limits() -> None:
    """The robot-side use: a new per-sample model every trial, the last info's warm start."""
    plant = _plant()
    rng = np.random.default_rng(5)
    r = _reference()
    u, warm = np.zeros((N, 2)), None
    for _ in range(4):
        a = plant.Ad[None] * (1 + 0.01 * rng.standard_normal((N, 1, 1)))
        b = plant.Bd[None] * (1 + 0.01 * rng.standard_normal((N, 1, 1)))
        e = r - plant.simulate(u)
        u, info = ilc.constrained_norm_optimal_step(
            a, b, plant.C, e, u, 1.0, 1e-3, -2.0, 2.0, 0.3, warm_start=warm
        )
        warm = info.warm_start
        assert ilc.input_limits(-2.0, 2.0, 0.3, 2).violation(u) <= 1e-9
    assert info.qp.warm_started


def test_projection_lands_within_the_limits_and_keeps_feasible_inputs() -> None:
    limits = ilc.input_limits([-1.0, -0.5], [1.0, 0.5], [0.1, 0.05], 2)
    rng = np.random.default_rng(2)
    wild = 2.0 * rng.standard_normal((200, 2))
    assert limits.violation(limits.project(wild)) <= 1e-12
    tame = limits.project(wild)
    assert np.array_equal(limits.project(tame), tame)


def test_screening_changes_the_cost_not_the_answer() -> None:
    """Seeds far from where the limits bind: constraint generation adds the rows the reduced
    solution violates, and the result is the full QP's."""
    from ilc.constrained.problem import StepProblem
    from ilc.constrained.solve import solve

    plant = _plant(400)
    e, u, du = _step_data(plant)
    hi = 0.7 * np.abs(du).max(axis=0)
    limits = ilc.input_limits(-hi, hi, None, 2)
    qp = StepProblem(qp_model(plant.Ad, plant.Bd, plant.C, 1.0, 1e-3, 400), limits).qp(e, u)
    full, info = solve(qp, ilc.ClarabelSolver())
    seeds = np.zeros(qp.G.shape[0], dtype=bool)
    seeds[-1] = True  # the last sample: nowhere near the peaks
    screened, info_s = solve(qp, ilc.ClarabelSolver(), seeds=seeds)
    assert info.polished and info_s.polished and info_s.n_active > 0
    assert np.abs(qp.du(screened.x) - qp.du(full.x)).max() <= 1e-9 * np.abs(hi).max()
