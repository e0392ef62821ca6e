"""The task-space acceptance runs: a tool circle on the Panda and the UR5 with elastic joints
and an unknown payload, learnt in task space (model-based-task, the inverse-Jacobian baseline)
and in joint space on the motor encoders; tool RMS error [mm] per trial.

Run on demand::

    python benchmarks/task_space_ilc.py                      # both robots, 100 and 250 mm/s
    python benchmarks/task_space_ilc.py --robots panda --speeds 0.1 --trials 10

The set-up (``docs/task-space.md``): a circle of 5 cm radius in the horizontal plane from the
tool's start, one loop with 0.2-0.5 s speed ramps, 4 s at 1 ms; a 1 kg payload at the tool the
model does not know; stiffness 2e4 N m/rad, gear damping 10 N m s/rad, motor inertia 0.05 kg m^2
on every joint (known to the model-based-task law); the PD loop on the motors designed from the
model's mass matrix at the start (wn 10 rad/s, zeta 1); an ideal sensor at 1 kHz.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

import ilc
from twolink_pin import ArmPlant, Effects, JointElasticity, PDFeedback, RolloutOptions
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.learning.feedback_design import design_pd
from twolink_pin.learning.model_based import ModelBasedILC, default_r_weight
from twolink_pin.sim.references import array_reference
from twolink_pin.task.ik import solve_path, tool_positions
from twolink_pin.task.laws import InverseJacobianILC, TaskSpaceILC
from twolink_pin.task.paths import circle
from twolink_pin.task.sensor import ToolPlant, ToolSensor

DT, HORIZON = 1e-3, 4.0
ELASTIC = JointElasticity(stiffness=2e4, damping=10.0, motor_inertia=0.05)
#: robot -> (tool frame, start configuration [rad])
ROBOTS = {
    "panda": ("panda_hand_tcp", (0.0, -0.5, 0.0, -2.2, 0.0, 1.7, 0.8)),
    "ur5_robot": ("tool0", (0.0, -1.2, 1.5, -1.9, -1.57, 0.0)),
}


def experiment(robot: str, speed: float) -> dict[str, Any]:
    """The arms, the reference and the plants' parts of one run."""
    frame, q0 = ROBOTS[robot]
    setup = ILCSetup(robot=robot, true_params={f"payload@{frame}": 1.0})
    true, model = setup.arms()
    n = round(HORIZON / DT)
    q0_ = np.array(q0)
    start = tool_positions(model.model, frame, q0_[None])[0]
    path = circle(start, 0.05, speed, n, DT)
    t0 = time.perf_counter()
    q_ref = solve_path(model.model, frame, path, q0_)
    ik_s = time.perf_counter() - t0
    ref = array_reference(q_ref, dt=DT)
    kp, kd = design_pd(model, q0_, 10.0, 1.0)
    return {"frame": frame, "true": true, "model": model, "n": n, "path": path, "ref": ref,
            "fb": PDFeedback(kp, kd), "q0": q0_, "ik_s": ik_s}  # fmt: skip


def arm_plant(x: dict[str, Any]) -> ArmPlant:
    options = RolloutOptions(effects=Effects(elasticity=ELASTIC))
    return ArmPlant(x["true"], DT, x["n"], q0=x["q0"], feedback=x["fb"], reference=x["ref"],
                    options=options)  # fmt: skip


def tool_error_mm(x: dict[str, Any], q_link: np.ndarray) -> tuple[float, float]:
    p = tool_positions(x["model"].model, x["frame"], q_link[: x["n"]])
    err = np.linalg.norm(p - x["path"].position[: x["n"]], axis=1) * 1e3
    return float(np.sqrt(np.mean(err**2))), float(np.max(err))


def inverse_dynamics(x: dict[str, Any]) -> np.ndarray:
    """The model arm's (rigid) torques along the joint reference: every law's first input."""
    import pinocchio as pin

    model, ref = x["model"], x["ref"]
    data = model.model.createData()
    tau = [pin.rnea(model.model, data, ref.q[j], ref.v[j], ref.a[j]) for j in range(x["n"])]
    return np.array(tau) + ref.v[: x["n"]] * model.damping


def run_law(x: dict[str, Any], name: str, trials: int) -> list[tuple[float, float]]:
    base = arm_plant(x)
    u0 = inverse_dynamics(x)
    rows: list[tuple[float, float]] = []

    def record(trial: Any, *_: Any) -> None:
        rows.append(tool_error_mm(x, base.last_result.q))

    if name == "joint (motor encoders)":
        law: Any = ModelBasedILC(x["model"], r_weight=default_r_weight(x["model"], x["q0"]))
        ilc.run(base, base.output_reference, law, u0, max_trials=trials, tol=1e-12, stop="rms",
                callback=record)  # fmt: skip
        return rows
    plant = ToolPlant(base, ToolSensor(x["frame"]))
    if name == "model-based-task":
        law = TaskSpaceILC(x["model"], x["frame"], elasticity=ELASTIC)
    elif name == "model-based-task (rigid model)":
        law = TaskSpaceILC(x["model"], x["frame"])
    else:
        law = InverseJacobianILC(x["model"], x["frame"])
    ilc.run(plant, x["path"].position[: x["n"]], law, u0, max_trials=trials, tol=1e-12,
            stop="rms", callback=record)  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="panda,ur5_robot")
    parser.add_argument("--speeds", default="0.1,0.25", help="tool speeds [m/s]")
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument(
        "--laws", default="model-based-task,inverse-jacobian,joint (motor encoders)"
    )
    args = parser.parse_args()
    for robot in args.robots.split(","):
        for speed in (float(s) for s in args.speeds.split(",")):
            x = experiment(robot, speed)
            print(f"\n## {robot}, circle r = 5 cm at {speed * 1e3:g} mm/s (IK {x['ik_s']:.2f} s)")
            laws = args.laws.split(",")
            table = {}
            for name in laws:
                t0 = time.perf_counter()
                table[name] = run_law(x, name, args.trials)
                print(f"  {name}: {time.perf_counter() - t0:.1f} s", flush=True)
            print("| trial | " + " | ".join(f"{n} RMS / max [mm]" for n in laws) + " |")
            print("|---|" + "---|" * len(laws))
            for k in range(args.trials):
                cells = [f"{table[n][k][0]:.4f} / {table[n][k][1]:.4f}" if k < len(table[n])
                         else "-" for n in laws]  # fmt: skip
                print(f"| {k + 1} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
