"""Benchmark: IK along tool paths, the library's damped least squares
(:func:`twolink_pin.task.ik.solve_path`) against ``pin-pink``'s differential IK (one QP per
sample, a FrameTask with gain 1 and a light posture task, clarabel), on UR5 and Panda circles.

Run on demand::

    python benchmarks/bench_ik.py [--samples 4000] [--pink-iterations 1,3]

Accuracy: the largest distance between the frame and the path [m] and the largest orientation
error [rad] over the path. Speed: wall time for the path [s], medians of interleaved rounds in
this one run (read the ratio). pink iterates ``k`` QPs per sample (``--pink-iterations``): one
is its usual use (a velocity per control step); more converge towards the exact solution.
"""

from __future__ import annotations

import argparse
import functools
import statistics
import time
import warnings
from typing import Any

import numpy as np
import pink
import pinocchio as pin
from pink.tasks import FrameTask, PostureTask

from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.task.ik import solve_path, tool_positions
from twolink_pin.task.paths import ToolPath, circle

DT = 1e-3
ROBOTS = {
    "ur5_robot": ("tool0", (0.0, -1.2, 1.5, -1.9, -1.57, 0.0)),
    "panda": ("panda_hand_tcp", (0.0, -0.5, 0.0, -2.2, 0.0, 1.7, 0.8)),
}


def pink_path(model: Any, frame: str, path: ToolPath, q0: np.ndarray, iterations: int) -> Any:
    """pink's differential IK along the path: ``iterations`` QP steps per sample."""
    data = model.createData()
    config = pink.Configuration(model, data, q0)
    rot = config.get_transform_frame_to_world(frame).rotation.copy()
    task = FrameTask(frame, position_cost=1.0, orientation_cost=1.0, gain=1.0)
    posture = PostureTask(cost=1e-6)
    posture.set_target(q0)
    out = np.empty((path.n_samples + 1, model.nq))
    q = q0.copy()
    for k, p in enumerate(path.position):
        task.set_target(pin.SE3(rot, p))
        for _ in range(iterations):
            velocity = pink.solve_ik(config, [task, posture], DT, solver="clarabel")
            q = config.integrate(velocity, DT)
            config.update(q)
        out[k] = q
    return out


def errors(model: Any, frame: str, path: ToolPath, q: np.ndarray, rot0: np.ndarray) -> tuple:
    pos = np.max(np.linalg.norm(tool_positions(model, frame, q) - path.position, axis=1))
    data, fid = model.createData(), model.getFrameId(frame)
    worst = 0.0
    for qk in q[::10]:
        pin.forwardKinematics(model, data, qk)
        rot = pin.updateFramePlacement(model, data, fid).rotation
        worst = max(worst, float(np.linalg.norm(pin.log3(rot0 @ rot.T))))
    return float(pos), worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=4000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--pink-iterations", default="1,3")
    args = parser.parse_args()
    warnings.simplefilter("ignore")  # qpsolvers' note that it converts pink's matrices to sparse
    n = args.samples
    print(f"circle r = 5 cm at 100 mm/s, {n} samples at 1 ms, medians of {args.rounds} rounds")
    print("| robot | solver | max position error [m] | max orientation error [rad] | time [s] "
          "| / DLS |\n|---|---|---|---|---|---|")  # fmt: skip
    for robot, (frame, q0_) in ROBOTS.items():
        model = ILCSetup(robot=robot).model_arm().model
        q0 = np.array(q0_)
        data = model.createData()
        pin.forwardKinematics(model, data, q0)
        rot0 = pin.updateFramePlacement(model, data, model.getFrameId(frame)).rotation.copy()
        path = circle(tool_positions(model, frame, q0[None])[0], 0.05, 0.1, n, DT)
        bound = functools.partial
        cases = {"damped least squares": bound(solve_path, model, frame, path, q0)}
        for it in (int(x) for x in args.pink_iterations.split(",")):
            cases[f"pink, {it} QP/sample"] = bound(pink_path, model, frame, path, q0, it)
        times: dict[str, list[float]] = {k: [] for k in cases}
        results: dict[str, Any] = {}
        for _ in range(args.rounds):
            for name, fn in cases.items():
                t0 = time.perf_counter()
                results[name] = fn()
                times[name].append(time.perf_counter() - t0)
        base = statistics.median(times["damped least squares"])
        for name in cases:
            pos, ori = errors(model, frame, path, results[name], rot0)
            med = statistics.median(times[name])
            print(f"| {robot} | {name} | {pos:.2e} | {ori:.2e} | {med:.2f} | {med / base:.2f} |",
                  flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
