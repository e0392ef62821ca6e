"""Benchmark: the rollout and the model-based update in two source trees, ratio in one run.

Run from the repository root, with a second checkout of the project (e.g. ``git worktree add
OLD main`` or ``git archive main | tar -x -C OLD``)::

    python benchmarks/bench_trees.py --old OLD [--new .] [--pairs 7] [--repeats 5]

Each case runs in a fresh process with one tree first on ``PYTHONPATH``; the two trees'
processes alternate (which one goes first alternates too), so both see the same load. A process
warms its kernels up (compiled from numba's cache, or compiled afresh the first time in a tree),
then times ``--repeats`` calls and reports the fastest (the least disturbed by other jobs).
Printed per case: the median over the pairs of each tree's time [ms], and the median and minimum of
the per-pair ratio new/old.

Cases (8000 samples at 1 ms, PD feedback, set up as ``twolink-ilc run`` does):

- ``rollout paper``, ``rollout ur5``: one compiled rollout (``twolink_pin.simulate``) of the
  paper's two-link arm (m1 = m2 = 1.3, payload 0.2) and of the UR5 (example-robot-data, 1.5 kg
  at ``tool0``);
- ``update paper``, ``update ur5``: one model-based update, the LTV linearisation of the model
  arm along the trial (``trial_ltv``) plus the norm-optimal step (``ltv_norm_optimal_step``,
  its default back end).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

DT = 1e-3
CASES = ("rollout paper", "rollout ur5", "update paper", "update ur5")


def _plant(robot: str) -> Any:
    """The arm plant of a case (as the CLI builds it), after one trial with zero feedforward."""
    from twolink_pin.experiments.setup import ILCSetup

    if robot == "paper":
        setup = ILCSetup(true_params={"m1": 1.3, "m2": 1.3, "payload": 0.2})
    else:
        setup = ILCSetup(robot="ur5_robot", true_params={"payload@tool0": 1.5})
    experiment = setup.resolve()
    plant = experiment.plant
    plant.simulate(np.zeros((plant.n_samples, plant.n_inputs)))
    return plant, experiment.model_arm


def _case(name: str) -> Callable[[], object]:
    from twolink_pin import simulate
    from twolink_pin.learning.model_based import ltv_norm_optimal_step, trial_ltv

    kind, robot = name.split()
    plant, model = _plant(robot)
    u = np.zeros((plant.n_samples, plant.n_inputs))
    if kind == "rollout":
        return lambda: simulate(plant.arm, u, DT, plant.q0, None, plant.feedback, plant.reference)
    e = plant.output_reference - plant.last_result.q_meas[: plant.n_samples]
    return lambda: ltv_norm_optimal_step(trial_ltv(model, plant), e, 1.0, 1e-8)


def _child(name: str, repeats: int) -> None:
    call = _case(name)
    call()
    call()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        call()
        times.append(time.perf_counter() - t0)
    print(json.dumps({"min": min(times)}))


def _run(tree: Path, name: str, repeats: int) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree.resolve())}
    cmd = [sys.executable, __file__, "--child", name, "--repeats", str(repeats)]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    return float(json.loads(out.strip().splitlines()[-1])["min"])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", type=Path, help="the baseline tree")
    parser.add_argument("--new", type=Path, default=Path(), help="the tree measured (default .)")
    parser.add_argument("--pairs", type=int, default=7, help="alternating process pairs")
    parser.add_argument("--repeats", type=int, default=5, help="timed calls per process")
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.child, args.repeats)
        return 0
    if args.old is None:
        parser.error("--old: expected the baseline tree")
    print(f"{'case':<14} {'old [ms]':>9} {'new [ms]':>9} {'new/old median':>15} {'min':>6}")
    for name in args.cases:
        old: list[float] = []
        new: list[float] = []
        for k in range(args.pairs):
            order = [(args.old, old), (args.new, new)]
            for tree, out in order if k % 2 == 0 else order[::-1]:
                out.append(_run(tree, name, args.repeats))
        ratios = [b / a for a, b in zip(old, new, strict=True)]
        print(
            f"{name:<14} {1e3 * statistics.median(old):9.1f} {1e3 * statistics.median(new):9.1f} "
            f"{statistics.median(ratios):15.3f} {min(ratios):6.3f}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
