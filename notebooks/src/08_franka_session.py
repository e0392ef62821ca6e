# ruff: noqa: E402
# %% [markdown]
# # 8. A learning session on a Franka FR3, through its own client
#
# A learning session (notebook 6) ends at a file until something runs the trial. Here the
# library runs it: `twolink_pin.robots` drives the robot through a `TrialRunner`, each trial
# being the session's next input, a homing move to its start, the 1 kHz torque loop
# `tau = tau_ff[k] + Kp (q_ref[k] - q) + Kd (v_ref[k] - dq)` clipped to the robot's torque and
# rate limits, and `record` of what the robot logged.
#
# The robot here is one of two implementations of the same protocol:
# - **`FrankaRunner`** through libfranka's Python bindings (`pylibfranka`) against
#   **franky-sim**, a MuJoCo FR3 behind libfranka's network protocol, started below as its own
#   process on 127.0.0.1 (never in this process: a libfranka client beside the server
#   deadlocks) and stopped in a `finally`. On a real FR3 the same cell runs with the robot's
#   address and `realtime="enforce"` (docs/robots.md);
# - **`SimulatedRunner`**, the library's own FR3 model stepped at 1 kHz in Python, when
#   franky-sim is not installed or under `TWOLINK_FAST=1` (the test suite: a shorter move).
#
# Like the real robot, both add gravity compensation to every torque command, so the session
# is made *gravity-compensated*: the model-based law, the feedforward and the stand-in all use
# the arm without gravity, as the robot sees the command.

# %%
import importlib.util
import os
import shutil
import subprocess
import sys
import time
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from twolink_pin.exceptions import ModelWarning

FAST = os.environ.get("TWOLINK_FAST") == "1"  # set by the test suite: shorter runs
OUT = Path(os.environ.get("TWOLINK_NOTEBOOK_OUT", "results/notebooks"))
OUT.mkdir(parents=True, exist_ok=True)
np.set_printoptions(precision=4, suppress=True, linewidth=110)

# the URDF's joint friction is not in the model (viscous damping only): said once, here
warnings.filterwarnings("ignore", category=ModelWarning)

HAVE_FRANKY = all(importlib.util.find_spec(m) is not None for m in ("franky_sim", "pylibfranka"))
USE_SERVER = HAVE_FRANKY and not FAST
print("the robot:", "FrankaRunner against franky-sim" if USE_SERVER else "SimulatedRunner")

# %% [markdown]
# ## The session
#
# The FR3's URDF (franky-sim ships it; without franky-sim, example-robot-data's Panda, the
# FR3's predecessor) with the gripper's fingers locked, a quintic move of all seven joints, the
# PD gains of the trial loop, the model-based law. A URDF holds no rotor inertia; on the wrist
# it is tens of times the links' own, so the model gets it as an edit (`armature`: franky-sim's
# values, as a motor datasheet would give them).

# %%
from twolink_pin import ILCSetup, LawSpec, LearningSession

if HAVE_FRANKY:
    import franky_sim.urdf

    robot = str(franky_sim.urdf.URDF_PATH.parent / "fr3.urdf")
    prefix, fingers = "fr3", ("fr3_finger_joint1", "fr3_finger_joint2")
else:
    robot, prefix, fingers = "panda", "panda", ("panda_finger_joint1", "panda_finger_joint2")
armature = (0.195,) * 4 + (0.074,) * 3  # [kg m^2], joints 1-4 and 5-7
rotors = {f"{prefix}_joint{i + 1}.armature": a for i, a in enumerate(armature)}
q_start = np.array([0.0, 0.0, 0.0, -1.57, 0.0, 1.57, 0.785])
move, horizon, n_trials = (0.1, 0.6, 4) if FAST else (0.3, 3.0, 10)
kp = (300.0, 300.0, 300.0, 300.0, 100.0, 60.0, 30.0)
kd = (30.0, 30.0, 30.0, 20.0, 6.0, 4.0, 2.0)
setup = ILCSetup(
    law=LawSpec("model-based", r_weight=1e-7), robot=robot, locked_joints=fingers,
    model_params=rotors, q_start=tuple(q_start), q_goal=tuple(q_start + move),
    horizon=horizon, dt=1e-3, kp=kp, kd=kd, gravity_compensated=True,
)  # fmt: skip
directory = OUT / "franka_session"
shutil.rmtree(directory, ignore_errors=True)  # a session directory must be new or empty
session = LearningSession.create(directory, setup)
print(session)

# %% [markdown]
# ## The robot, and the trials
#
# `run_session_trials` is what `twolink-ilc session run DIR --franka HOST` runs: next input ->
# home -> run -> record, one line per trial (RMS and max error, the cycles the robot reports as
# missed, the samples whose command was clipped). Each trial's whole robot log (the robot's time
# stamps, q, dq, commanded and measured torque, clip flags) is committed with it as
# `robot_log.npz`. A fault (a tracking error past its bound, a reflex, a broken connection,
# Ctrl-C) stops the robot and raises `TrialAborted` naming the cause and the sample; nothing is
# learned from that trial.
#
# The simulated robot is the FR3 *with* gravity (it adds the compensation itself, as the robot
# does) and with rotor inertia 20 % above the model's: the model is not the robot.

# %%
from twolink_pin.model.robots import load_robot
from twolink_pin.robots import SafetyLimits, SimulatedRunner, TrialRunner
from twolink_pin.robots.session_run import run_session_trials

READY = "Connect to the server"  # what franky-sim prints once it listens


def start_franky_sim(timeout: float = 180.0) -> subprocess.Popen[str]:
    """franky-sim in its own process, bound to 127.0.0.1, once it is ready."""
    cmd = [sys.executable, "-m", "franky_sim.run_server", "--simulator", "mujoco",
           "--hostname", "127.0.0.1"]  # fmt: skip
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)  # fmt: skip
    assert proc.stdout is not None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if READY in line:
            return proc
        if not line and proc.poll() is not None:
            break
    proc.kill()
    proc.wait()
    raise RuntimeError("franky-sim did not start")


server = start_franky_sim() if USE_SERVER else None
try:
    kp_s, kd_s = session.plan.gains
    limits = SafetyLimits(tracking_error=0.25)  # the default, written out
    if server is not None:
        from twolink_pin.robots.franka import FrankaRunner  # pylibfranka, imported when used

        runner: TrialRunner = FrankaRunner(
            "127.0.0.1", realtime="ignore", kp=kp_s, kd=kd_s,
            joint_names=session.joint_names, limits=limits,
        )  # fmt: skip
    else:
        arm = load_robot(robot, locked_joints=fingers)  # the URDF as it is, gravity included
        runner = SimulatedRunner(
            arm.with_armature(1.2 * np.array(armature)), kp_s, kd_s, q0=q_start + 0.02,
            limits=limits,
        )  # fmt: skip
    try:
        done = run_session_trials(session, runner, n_trials, print)
    finally:
        runner.close()
finally:
    if server is not None:
        server.kill()
        server.wait()
        assert server.stdout is not None
        server.stdout.close()

# %% [markdown]
# ## What the session holds
#
# `session status` (here `status_lines`) shows each trial and, under it, what the robot
# reported: the homing residual at the start, missed cycles, clipped samples; an aborted trial
# would be listed with its stage, cause and sample.

# %%
from twolink_pin.session.report import status, status_lines

print("\n".join(status_lines(status(session))))
rms = np.array([t.outcome.rms_error for t in done])
print(f"RMS error cut {rms[0] / rms[-1]:.0f}x in {len(rms)} trials")

# %% [markdown]
# ## The errors
#
# Left: the RMS error per trial. Right: the last trial's tracking error per joint, from its
# robot log (1 kHz, the robot's own time stamps). What is left sits mostly in the first tenths
# of a second, where the joints break away from their Coulomb friction, which the model (and so
# the law's prediction) does not hold; the start state that homing left, which no feedforward
# changes at the first sample, is a smaller part (docs/robots.md).

# %%
log = done[-1].log
plan = session.plan
q_ref = np.array([np.interp(log.t, plan.t, plan.q_ref[:, j]) for j in range(7)]).T
fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 3.8), layout="constrained")
ax0.semilogy(np.arange(1, len(rms) + 1), rms, "o-")
ax0.set_xticks(np.arange(1, len(rms) + 1))
ax0.set_xlabel("trial")
ax0.set_ylabel("RMS error [rad]")
ax0.grid(True, which="both", alpha=0.3)
for j, name in enumerate(log.joint_names):
    ax1.plot(log.t, 1e3 * (q_ref[:, j] - log.q[:, j]), label=name)
ax1.set_xlabel("t [s]")
ax1.set_ylabel(f"trial {len(rms)}: q_ref - q [mrad]")
ax1.legend(fontsize=7, ncol=2)
ax1.grid(True, alpha=0.3)
fig.savefig(OUT / "franka_session.png", dpi=110)
session.close()
