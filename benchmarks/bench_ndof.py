"""Benchmark: speed on n-DOF arms (issue 10, item 5): UR5 (6 joints) and Panda (7, fingers locked).

Run on demand (not part of the test suite), from the repository root::

    python benchmarks/bench_ndof.py             # all three parts, 9 interleaved rounds
    python benchmarks/bench_ndof.py --quick     # 3 rounds
    python benchmarks/bench_ndof.py --part ilc  # one part: rollout, ilc or batch

Each part times ours and its baseline in the same run, interleaved round by round, and prints
the medians and their ratio (the median of the per-round ratios), so the comparison holds on a
shared, noisy machine. The trial is the ``twolink-ilc run --robot ...`` experiment: 8 s at
1 ms, the quintic reference from mid-limits, PD feedback designed from the model arm's mass
matrix, the true arm carrying 1 kg at the tool.

1. **rollout**: one trial of ``simulate`` (the compiled kernel) against ``mujoco.rollout`` on
   MuJoCo's compilation of the same URDF text (``peers/mujoco_urdf.py``), 1 thread each, with
   the PD loop evaluated at every RK4 stage on both sides (``PDFeedback(mode="continuous")``;
   the two trajectories agree to rounding, printed); target <= 0.5. Our default sampled PD
   loop is timed too.
2. **ilc**: one model-based ILC trial as :func:`ilc.run` does it (``plant.simulate``, the error,
   ``ModelBasedILC.update``: linearisation along the trial plus the Riccati step) against the
   rollout plus ``N`` calls of ``pin.computeABADerivatives`` at the trial's states; target
   <= 1.3.
3. **batch**: ``simulate_batch`` of B = 64 UR5 trials on 1 and 2 threads against 64 single
   ``simulate`` calls; targets <= 1.2 on 1 thread and < 1 (faster than 1 thread) on 2.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))

from ilc.law import Trial
from twolink_pin import PDFeedback, simulate, simulate_batch
from twolink_pin.experiments.setup import ILCSetup, LawSpec

ROBOTS = {"ur5_robot": "tool0", "panda": "panda_hand_tcp"}


def rounds(cases: dict[str, Callable[[], Any]], repeats: int) -> dict[str, list[float]]:
    """Wall times [s] of each case over ``repeats`` interleaved rounds (after one warm-up)."""
    for fn in cases.values():
        fn()
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, fn in cases.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return times


def report(
    times: dict[str, list[float]], pairs: list[tuple[str, str, str]], scale: float = 1.0
) -> None:
    """A table of medians [ms] and a ratio line per ``(ours, base, target)``."""
    print("| case | median ms | min ms |\n|---|---|---|")
    for name, ts in times.items():
        print(
            f"| {name} | {1e3 * statistics.median(ts) * scale:.2f} | {1e3 * min(ts) * scale:.2f} |"
        )
    for ours, base, target in pairs:
        each = [a / b for a, b in zip(times[ours], times[base], strict=True)]
        print(f"ratio {ours} / {base}: {statistics.median(each):.3f} (rounds "
              f"{min(each):.3f}-{max(each):.3f}; target {target})")  # fmt: skip


def experiment(robot: str) -> tuple[ILCSetup, Any, np.ndarray, Any]:
    """The issue's set-up on ``robot``: ``(setup, plant, reference (N, nv), model arm)``."""
    setup = ILCSetup(
        robot=robot, law=LawSpec("model-based"), true_params={f"payload@{ROBOTS[robot]}": 1.0}
    )
    plant, ref, model = setup.build()
    return setup, plant, ref, model


def rollout_case(robot: str, repeats: int) -> None:
    """Part 1 on one robot."""
    from mujoco_urdf import MuJoCoArm

    setup, plant, _, model = experiment(robot)
    arm, reference = plant.arm, plant.reference
    kp, kd = setup.feedback_gains(model)
    u = setup.inverse_dynamics(model)  # the model's computed torque: a realistic input
    q0, dt = reference.q[0], setup.dt
    peer = MuJoCoArm(arm, dt, kp, kd, q0)
    ctrl = peer.controls(u[None], reference.q, reference.v)
    cont, samp = PDFeedback(kp, kd, mode="continuous"), PDFeedback(kp, kd)

    def ours(feedback: PDFeedback) -> Callable[[], Any]:
        return lambda: simulate(arm, u, dt, q0, feedback=feedback, reference=reference)

    gap = np.abs(ours(cont)().q[1:] - peer.positions(peer.run(ctrl))[0]).max()
    print(f"\n### rollout: {robot} ({arm.nv} joints), {len(u)} samples at {dt * 1e3:g} ms, "
          f"1 thread; max |q_ours - q_mujoco| = {gap:.1e} rad")  # fmt: skip
    cases = {
        "ours, continuous PD": ours(cont),
        "ours, sampled PD (default)": ours(samp),
        "mujoco.rollout": lambda: peer.run(ctrl),
    }
    report(rounds(cases, repeats), [("ours, continuous PD", "mujoco.rollout", "<= 0.5"),
           ("ours, sampled PD (default)", "mujoco.rollout", "<= 0.5")])  # fmt: skip


def ilc_case(robot: str, repeats: int) -> None:
    """Part 2 on one robot."""
    setup, plant, ref, model = experiment(robot)
    law = setup.law.build(setup, model)  # ModelBasedILC, as twolink-ilc run builds it
    law.setup(plant, ref)
    n, nv = plant.n_samples, plant.n_inputs
    mask = np.ones((n, nv), dtype=bool)
    u = np.zeros((n, nv))
    plant.simulate(u)
    result = plant.last_result
    states = list(zip(result.q_meas[:n], result.v_meas[:n], result.tau[:n], strict=True))
    mm, data = model.model, model.model.createData()
    aba_derivatives = pin.computeABADerivatives

    def baseline() -> None:
        plant.simulate(u)
        for q, v, tau in states:
            aba_derivatives(mm, data, q, v, tau)

    def trial() -> Any:
        y = plant.simulate(u)  # what ilc.run does per trial
        e = ref - y
        return law.update(u, e, Trial(0, u, y, e, ref, plant, mask))

    print(f"\n### model-based ILC trial: {robot} ({nv} joints), N = {n}")
    base = "rollout + N x computeABADerivatives"
    report(rounds({"ours: ILC trial": trial, base: baseline}, repeats),
           [("ours: ILC trial", base, "<= 1.3")])  # fmt: skip


def part_rollout(repeats: int) -> None:
    for robot in ROBOTS:
        rollout_case(robot, repeats)


def part_ilc(repeats: int) -> None:
    for robot in ROBOTS:
        ilc_case(robot, repeats)


def part_batch(repeats: int) -> None:
    setup, plant, _, model = experiment("ur5_robot")
    arm, reference, feedback = plant.arm, plant.reference, plant.feedback
    b = 64
    rng = np.random.default_rng(0)
    scale = 1.0 + 0.1 * rng.uniform(-1.0, 1.0, (b, 1, plant.n_inputs))
    ub = np.ascontiguousarray(setup.inverse_dynamics(model)[None] * scale)  # 64 seeded variants
    q0, dt = plant.q0, plant.dt

    def singles() -> None:
        for i in range(b):
            simulate(arm, ub[i], dt, q0, feedback=feedback, reference=reference)

    def batch(threads: int) -> Callable[[], Any]:
        return lambda: simulate_batch(
            arm, ub, dt, q0, feedback=feedback, reference=reference, threads=threads
        )

    print(f"\n### simulate_batch: ur5_robot, B = {b} trials of N = {plant.n_samples}; "
          "ms per trial")  # fmt: skip
    times = rounds(
        {"B single simulate": singles, "batch threads=1": batch(1), "batch threads=2": batch(2)},
        repeats,
    )
    report(times, [("batch threads=1", "B single simulate", "<= 1.2"),
                   ("batch threads=2", "batch threads=1", "< 1")], scale=1 / b)  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 rounds instead of 9")
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--part", choices=("rollout", "ilc", "batch"), action="append")
    args = parser.parse_args()
    repeats = 3 if args.quick else args.repeats
    print(f"bench_ndof: {repeats} interleaved rounds; {os.cpu_count()} cores; "
          f"load average {os.getloadavg()[0]:.1f} at the start")  # fmt: skip
    parts = args.part or ["rollout", "ilc", "batch"]
    for name, fn in (("rollout", part_rollout), ("ilc", part_ilc), ("batch", part_batch)):
        if name in parts:
            fn(repeats)
    print(f"\nload average {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
