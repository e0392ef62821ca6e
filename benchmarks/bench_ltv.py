"""Cost of one model-based ILC update (LTV linearisation + norm-optimal step), against a rollout.

Run from the repository root::

    python benchmarks/bench_ltv.py            # targets, horizon scaling, wall time per trial
    python benchmarks/bench_ltv.py --quick    # fewer repeats, no horizon scaling

Issue 6's targets: one full update (linearise the model arm along a trial with one
``computeABADerivatives`` per sample + the norm-optimal step) within 100 ms at N = 800 samples
and within 1 s at N = 8000 through the Riccati path with O(N) memory. The baseline measured in
the same run is one rollout of the same trial (``twolink_pin.simulate``, RK4, PD feedback). Every
time is the median of ``--repeat`` runs, interleaved with the baseline so both see the same load.
Memory is the peak of Python allocations (``tracemalloc``) during one Riccati step; the lifted
path would hold the ``(N p, N m)`` matrix ``G``, whose size is printed beside it.

Last, the issue-5 experiment (model ``Arm.paper()``, plant ``m1 = m2 = 1.3``, payload 0.2, 8 s at
1 ms, quintic reference, PD feedback): RMS error per trial of the model-based law (10 trials)
and of PD + Q-filter (30 trials), and wall time per trial.
"""

from __future__ import annotations

import argparse
import statistics
import time
import tracemalloc
from collections.abc import Callable

import numpy as np

from twolink_pin import Arm, ArmPlant, PDFeedback, quintic_reference, simulate
from twolink_pin.experiments.setup import GOAL, Q0, ILCSetup, LawSpec
from twolink_pin.learning.model_based import ltv_norm_optimal_step, trial_ltv

MISMATCH = {"m1": 1.3, "m2": 1.3, "payload": 0.2}


def _plant(n: int, dt: float) -> ArmPlant:
    ref = quintic_reference(Q0, GOAL, N=n, dt=dt, duration=0.75 * n * dt)
    fb = PDFeedback(kp=[50.0, 20.0], kd=[5.0, 2.0])
    return ArmPlant(Arm.from_params(**MISMATCH), dt, n, q0=Q0, feedback=fb, reference=ref)  # type: ignore[arg-type]


def _median(funcs: dict[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    """Median wall time [s] of each function, interleaved."""
    times: dict[str, list[float]] = {k: [] for k in funcs}
    for f in funcs.values():
        f()
    for _ in range(repeat):
        for k, f in funcs.items():
            t0 = time.perf_counter()
            f()
            times[k].append(time.perf_counter() - t0)
    return {k: statistics.median(v) for k, v in times.items()}


def _case(n: int, dt: float, repeat: int, lifted: bool) -> dict[str, float]:
    plant = _plant(n, dt)
    model = Arm.paper()
    u = np.zeros((n, 2))
    e = plant.output_reference - plant.simulate(u)
    ref = plant.reference
    fb = plant.feedback

    def rollout() -> object:
        return simulate(plant.arm, u, dt, Q0, None, fb, ref)

    def linearise() -> object:
        return trial_ltv(model, plant)

    ltv = trial_ltv(model, plant)

    def step() -> object:
        return ltv_norm_optimal_step(ltv, e, 1.0, 1e-8, method="numba")

    def update() -> object:
        return ltv_norm_optimal_step(trial_ltv(model, plant), e, 1.0, 1e-8)

    funcs: dict[str, Callable[[], object]] = {
        "rollout": rollout, "linearise": linearise, "riccati step": step, "full update": update,
    }  # fmt: skip
    if lifted:
        funcs["lifted step"] = lambda: ltv_norm_optimal_step(ltv, e, 1.0, 1e-8, method="lifted")
    out = _median(funcs, repeat)
    tracemalloc.start()
    ltv_norm_optimal_step(ltv, e, 1.0, 1e-8)
    out["riccati peak MB"] = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    out["lifted G MB"] = (2 * n) ** 2 * 8 / 1e6
    return out


def _report(n: int, r: dict[str, float], target: float | None) -> None:
    base = r["rollout"]
    print(f"\nN = {n} samples  (baseline: one rollout {1e3 * base:.1f} ms)")
    for k in ("linearise", "riccati step", "lifted step", "full update"):
        if k in r:
            print(f"  {k:<14} {1e3 * r[k]:9.1f} ms   x{r[k] / base:6.2f} of a rollout")
    if target is not None:
        ok = "met" if r["full update"] <= target else "NOT met"
        print(f"  target: full update <= {1e3 * target:.0f} ms -> {ok}")
    print(f"  memory: Riccati peak {r['riccati peak MB']:.1f} MB; lifted G alone "
          f"{r['lifted G MB']:.0f} MB")  # fmt: skip


def _experiment() -> None:
    print(
        "\nIssue 5 experiment: model Arm.paper(), plant m1=m2=1.3 kg, payload 0.2 kg, 8 s at 1 ms"
    )
    for spec, trials in ((LawSpec("model-based"), 10), (LawSpec("pd", q_cutoff=2.0), 30)):
        setup = ILCSetup(law=spec, true_params=MISMATCH, trials=trials, tol=1e-12)
        setup.run()  # warm-up (compiles and caches)
        t0 = time.perf_counter()
        res = setup.run()
        wall = time.perf_counter() - t0
        rms = res.rms_error
        best = int(np.argmin(rms))
        print(f"  {spec.name}: status {res.status}, best reduction x{rms[0] / rms[best]:.3g} at "
              f"trial {best + 1}, final x{rms[0] / rms[-1]:.3g}; wall time per trial "
              f"{1e3 * wall / len(rms):.0f} ms")  # fmt: skip
        print("    RMS [rad] per trial: " + " ".join(f"{x:.2e}" for x in rms))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    repeat = 3 if args.quick else args.repeat
    _report(800, _case(800, 1e-2, repeat, lifted=True), 0.1)
    _report(8000, _case(8000, 1e-3, repeat, lifted=False), 1.0)
    if not args.quick:
        print("\nhorizon scaling (dt = 1 ms): full update / rollout")
        for n in (1000, 4000, 16000, 64000):
            r = _case(n, 1e-3, 3, lifted=False)
            print(f"  N = {n:>6}: update {1e3 * r['full update']:8.1f} ms, rollout "
                  f"{1e3 * r['rollout']:7.1f} ms, per sample {1e6 * r['full update'] / n:.1f} us, "
                  f"Riccati peak {r['riccati peak MB']:.1f} MB")  # fmt: skip
    _experiment()


if __name__ == "__main__":
    main()
