"""Benchmark: one task-space ILC trial (the elastic rollout, the tool sensor, the
model-based-task update) against one joint-space trial (the rollout and the model-based
update on the motor encoders), 8000 samples at 1 ms on the Panda, same true arm.

Run on demand::

    python benchmarks/bench_task_trial.py [--rounds 5] [--robot panda]

Medians of interleaved rounds in this one run; the ratio is what to read. Also splits the
task-space trial into its parts.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import task_space_ilc as acc

from ilc.law import Trial
from twolink_pin.learning.model_based import ModelBasedILC
from twolink_pin.task.laws import TaskSpaceILC
from twolink_pin.task.sensor import ToolPlant, ToolSensor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--robot", default="panda")
    args = parser.parse_args()
    acc.HORIZON = 8.0
    x = acc.experiment(args.robot, 0.1)
    n = x["n"]
    u0 = acc.inverse_dynamics(x)
    joint_plant = acc.arm_plant(x)
    joint_law = ModelBasedILC(x["model"])
    joint_law.setup(joint_plant, joint_plant.output_reference)
    tool_plant = ToolPlant(acc.arm_plant(x), ToolSensor(x["frame"]))
    ref = x["path"].position[:n]
    laws = {
        "task (elastic model)": TaskSpaceILC(x["model"], x["frame"], elasticity=acc.ELASTIC),
        "task (rigid model)": TaskSpaceILC(x["model"], x["frame"]),
    }
    for law in laws.values():
        law.setup(tool_plant, ref)

    def joint() -> None:
        y = joint_plant.simulate(u0)
        e = joint_plant.output_reference - y
        joint_law.update(u0, e, Trial(0, u0, y, e, joint_plant.output_reference, joint_plant, None))

    def task(law: Any) -> Callable[[], None]:
        def go() -> None:
            y = tool_plant.simulate(u0)
            e = ref - y
            law.update(u0, e, Trial(0, u0, y, e, ref, tool_plant, None))

        return go

    cases = {"joint (motor encoders)": joint, **{k: task(v) for k, v in laws.items()}}
    cases["task: rollout + sensor only"] = lambda: tool_plant.simulate(u0)
    cases["joint: rollout only"] = lambda: joint_plant.simulate(u0)
    times: dict[str, list[float]] = {k: [] for k in cases}
    for fn in cases.values():
        fn()  # compile / warm up
    for _ in range(args.rounds):
        for name, fn in cases.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    base = statistics.median(times["joint (motor encoders)"])
    print(f"{args.robot}, {n} samples at 1 ms, medians of {args.rounds} rounds")
    print("| trial | s | / joint-space trial |\n|---|---|---|")
    for name, ts in times.items():
        med = statistics.median(ts)
        print(f"| {name} | {med:.3f} | {med / base:.2f} |")


if __name__ == "__main__":
    main()
