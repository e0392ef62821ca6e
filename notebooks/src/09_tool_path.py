# ruff: noqa: E402
# %% [markdown]
# # 9. The tool's path: task-space ILC with elastic joints
#
# Laser cutting, welding, dispensing: what counts is where the tool is, in millimetres. The
# encoders sit on the motors and the tool hangs behind elastic gears, so perfect tracking on the
# motor encoders still leaves a tool-path error that only a tool-side sensor (a laser tracker, a
# camera) sees.
#
# Here a UR5's tool (`tool0`) follows a horizontal circle. The true arm has elastic joints
# (`JointElasticity`: 2e4 N m/rad, 10 N m s/rad, a 0.05 kg m^2 motor on every joint) and carries
# a 1 kg payload at the tool that the model does not know.
#
# 1. the tool circle (`twolink_pin.task.paths.circle`) and the joint reference by inverse
#    kinematics on the model arm (`solve_path`);
# 2. the **task-space law** (`TaskSpaceILC`, `--law model-based-task`: its output the tool
#    position read by a `ToolSensor`) vs the **joint-space law on the motor encoders**
#    (`ModelBasedILC`), the tool error in mm per trial;
# 3. a replay with the reference path and the tool's path drawn as lines.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

FAST = os.environ.get("TWOLINK_FAST") == "1"  # set by the test suite: shorter runs
OUT = Path(os.environ.get("TWOLINK_NOTEBOOK_OUT", "results/notebooks"))
OUT.mkdir(parents=True, exist_ok=True)
np.set_printoptions(precision=4, suppress=True, linewidth=110)

# %% [markdown]
# ## The path and its joint reference
#
# A circle in the horizontal plane through the tool's start, one loop from rest to rest (smooth
# speed ramps), then IK of the *model* arm along it: damped least squares, each sample started
# from the previous solution. An unreachable point, a singularity or a joint limit on the path
# would raise one `PathError` naming the sample and the point.

# %%
from twolink_pin import ILCSetup
from twolink_pin.sim.references import array_reference
from twolink_pin.task.ik import solve_path, tool_positions
from twolink_pin.task.paths import circle

FRAME = "tool0"
Q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
dt = 1e-3  # the PD loop on the motors needs kd dt / motor_inertia < ~2
horizon, radius, speed = (1.5, 0.02, 0.1) if FAST else (4.0, 0.05, 0.1)
trials = 4 if FAST else 10
n = round(horizon / dt)

setup = ILCSetup(robot="ur5_robot", true_params={f"payload@{FRAME}": 1.0})
true_arm, model_arm = setup.arms()
start = tool_positions(model_arm.model, FRAME, Q0[None])[0]
path = circle(start, radius, speed, n, dt)
q_ref = solve_path(model_arm.model, FRAME, path, Q0)
reference = array_reference(q_ref, dt=dt)
ik_error = np.linalg.norm(tool_positions(model_arm.model, FRAME, q_ref) - path.position, axis=1)
print(f"{path.name}: {n} samples, peak speed {path.speed().max() * 1e3:.0f} mm/s")
print(f"IK on the model arm: max position error {ik_error.max():.1e} m")

# %% [markdown]
# ## The true arm and the two laws
#
# The same as `twolink-ilc run --robot ur5_robot --true payload=1.0@tool0 --tool tool0 --path
# circle:radius=0.05,speed=0.1 --effects elasticity=2e4,gear_damping=10,motor_inertia=0.05
# --law model-based-task --u0 model`, written out. The PD loop runs on the motor encoders; both
# laws start from the model's (rigid) inverse dynamics along the reference.
#
# - `TaskSpaceILC`: the elastic LTV model (link and motor states) with the frame Jacobian of the
#   link side as its output matrix, learning from the tool sensor's readings;
# - `ModelBasedILC`: learns the motor encoders onto the joint reference. The motors track, but
#   the links sag behind the springs under the unknown payload, and nothing tells the law.

# %%
import pinocchio as pin

import ilc
from twolink_pin import ArmPlant, Effects, JointElasticity, PDFeedback, RolloutOptions
from twolink_pin.learning.feedback_design import design_pd
from twolink_pin.learning.model_based import ModelBasedILC, default_r_weight
from twolink_pin.task.laws import TaskSpaceILC
from twolink_pin.task.sensor import ToolPlant, ToolSensor

elastic = JointElasticity(stiffness=2e4, damping=10.0, motor_inertia=0.05)
feedback = PDFeedback(*design_pd(model_arm, Q0, 10.0, 1.0))
data = model_arm.model.createData()
u0 = np.array([pin.rnea(model_arm.model, data, reference.q[j], reference.v[j], reference.a[j])
               for j in range(n)]) + reference.v[:n] * model_arm.damping  # fmt: skip


def arm_plant() -> ArmPlant:
    return ArmPlant(true_arm, dt, n, q0=Q0, feedback=feedback, reference=reference,
                    options=RolloutOptions(effects=Effects(elasticity=elastic)))  # fmt: skip


def tool_error_mm(q_link: np.ndarray) -> np.ndarray:
    """The tool's distance to the path per sample [mm] (link side, true arm)."""
    p = tool_positions(true_arm.model, FRAME, q_link[:n])
    return np.linalg.norm(p - path.position[:n], axis=1) * 1e3


def learn(name: str) -> tuple[list[float], np.ndarray]:
    base = arm_plant()
    rms: list[float] = []
    last: dict[str, np.ndarray] = {}

    def record(*_: object) -> None:
        err = tool_error_mm(base.last_result.q)
        rms.append(float(np.sqrt(np.mean(err**2))))
        last["q"] = base.last_result.q

    if name == "task space (tool sensor)":
        plant = ToolPlant(base, ToolSensor(FRAME))
        law = TaskSpaceILC(model_arm, FRAME, elasticity=elastic)
        ilc.run(plant, path.position[:n], law, u0, max_trials=trials, tol=1e-12, stop="rms",
                callback=record)  # fmt: skip
    else:
        law = ModelBasedILC(model_arm, r_weight=default_r_weight(model_arm, Q0))
        ilc.run(base, base.output_reference, law, u0, max_trials=trials, tol=1e-12, stop="rms",
                callback=record)  # fmt: skip
    return rms, last["q"]


runs = {name: learn(name) for name in ("task space (tool sensor)", "joint space (motor encoders)")}
for name, (rms, _) in runs.items():
    print(f"{name:30s} tool RMS [mm]:", " ".join(f"{e:.4f}" for e in rms))

# %%
fig, ax = plt.subplots(figsize=(6.5, 3.8))
for name, (rms, _) in runs.items():
    ax.semilogy(np.arange(1, len(rms) + 1), rms, "o-", label=name)
ax.axhline(0.1, color="k", ls=":", lw=1, label="0.1 mm")
ax.set(xlabel="trial", ylabel="tool RMS error [mm]",
       title=f"UR5, {path.name}, elastic joints, unknown 1 kg")  # fmt: skip
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "tool_path.png", dpi=100)

# %% [markdown]
# ## Replay with the paths as lines
#
# The link side of the last trial of each law, the reference arm as a ghost, and three lines:
# the reference path and each law's last tool path (at mm scale the lines overlap; zoom in).

# %%
from twolink_pin.viewer import Replay

lines = {"reference path": path.position}
lines.update({f"{name}, last trial": tool_positions(true_arm.model, FRAME, q)
              for name, (_, q) in runs.items()})  # fmt: skip
replay = Replay(true_arm, np.array([q for _, q in runs.values()]), dt, reference=reference.q,
                labels=list(runs), paths=lines)  # fmt: skip
html = replay.to_html(OUT / "tool_path.html")
print(f"wrote {html} ({html.stat().st_size / 1e6:.1f} MB)")
replay.inline(height=420)

# %% [markdown]
# This notebook without `TWOLINK_FAST` (r = 5 cm at 100 mm/s, 4 s at 1 ms, 10 trials) printed:
# the task-space law 39.6, 2.30, 0.154, 0.0125 mm, ..., 0.0010 mm at trial 10; the joint-space
# law on the motor encoders 39.6, 2.08, 1.49, 1.47, 1.47 mm, then growing to 10.8 mm at trial
# 10 (its rigid model excites the springs it does not know). The same runs at 250 mm/s and on
# the Panda: `python benchmarks/task_space_ilc.py --trials 10` (`docs/task-space.md`).
