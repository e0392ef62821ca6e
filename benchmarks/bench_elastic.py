"""Benchmark: the elastic-joint rollout (JointElasticity: motor and link states) against the
rigid one, one trial of 8 s at 1 ms under the sampled PD loop, compiled kernel.

Run on demand (not part of the test suite)::

    python benchmarks/bench_elastic.py            # the paper arm, the UR5 and the Panda
    python benchmarks/bench_elastic.py --quick    # fewer rounds

Every figure is the median of interleaved rounds measured in this one run; read the ratios
(elastic / rigid), the machine may be loaded. The rigid case is the kernel's plain loop (no
effects); ``rigid + friction`` the loop with effects, for the cost of that loop alone.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import twolink_pin as tp
from twolink_pin.experiments.setup import ILCSetup

DT, N = 1e-3, 8000
ELASTIC = tp.JointElasticity(stiffness=2e4, damping=10.0, motor_inertia=0.05)


def _case(robot: str) -> tuple[Any, np.ndarray, tp.PDFeedback, Any]:
    setup = ILCSetup(robot=robot, horizon=N * DT, dt=DT)
    arm = setup.model_arm()
    ref = setup.make_reference(arm)
    fb = tp.PDFeedback(*setup.feedback_gains(arm))
    u = np.zeros((N, arm.nv))
    return arm, u, fb, ref


def median_ms(cases: dict[str, Callable[[], Any]], rounds: int) -> dict[str, float]:
    times: dict[str, list[float]] = {name: [] for name in cases}
    for fn in cases.values():
        fn()  # compile or load the cache
    for _ in range(rounds):
        for name, fn in cases.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {name: 1e3 * statistics.median(t) for name, t in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="5 rounds instead of 15")
    parser.add_argument("--robots", default="paper,ur5_robot,panda")
    args = parser.parse_args()
    rounds = 5 if args.quick else 15
    friction = tp.Friction(coulomb=0.2, smoothing=0.5)
    options = {
        "rigid": tp.RolloutOptions(),
        "rigid + friction": tp.RolloutOptions(effects=tp.Effects(friction=friction)),
        "elastic": tp.RolloutOptions(effects=tp.Effects(elasticity=ELASTIC)),
        "elastic + friction": tp.RolloutOptions(
            effects=tp.Effects(elasticity=ELASTIC, friction=friction)
        ),
    }
    print(f"one trial, {N} samples at {DT * 1e3:g} ms, sampled PD, compiled; {rounds} rounds")
    print(f"| robot | {' | '.join(options)} | elastic / rigid |")
    print(f"|---|{'---|' * len(options)}---|")
    for robot in args.robots.split(","):
        arm, u, fb, ref = _case(robot)

        def run(opt: tp.RolloutOptions, arm: Any = arm, u: Any = u, fb: Any = fb,
                ref: Any = ref) -> Callable[[], Any]:  # fmt: skip
            return lambda: tp.simulate(arm, u, DT, feedback=fb, reference=ref, options=opt)

        ms = median_ms({name: run(opt) for name, opt in options.items()}, rounds)
        cells = " | ".join(f"{ms[name]:.2f}" for name in options)
        print(f"| {robot} | {cells} | {ms['elastic'] / ms['rigid']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
