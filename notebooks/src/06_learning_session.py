# ruff: noqa: E402
# %% [markdown]
# # 6. A learning session: learn on the robot, one recorded trial at a time
#
# On a real cell ILC is a loop through files: the next feedforward goes out to the robot's
# controller, the robot runs the trial and logs its joints, the log comes back and the law
# computes the next feedforward. Days may pass between trials, and the process may crash.
# `twolink_pin.LearningSession` keeps that loop in a directory: the configuration, and one
# directory per trial with the log as given, the log on the ILC grid and the next input. Every
# write is atomic, a process killed at any instant leaves the last complete trial, and a second
# process recording at the same time gets a lock error.
#
# Here a *stand-in robot* (a simulated true arm, heavier than the model and with a payload the
# model does not know, with measurement noise) plays the robot, through the same files a real
# controller would read and write.

# %%
import os
import shutil
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

FAST = os.environ.get("TWOLINK_FAST") == "1"  # set by the test suite: shorter runs
OUT = Path(os.environ.get("TWOLINK_NOTEBOOK_OUT", "results/notebooks"))
OUT.mkdir(parents=True, exist_ok=True)
np.set_printoptions(precision=4, suppress=True, linewidth=110)

# %%
from twolink_pin import ILCSetup, LawSpec, LearningSession, Noise, TrialLogError
from twolink_pin.session.feedforward_io import write_feedforward
from twolink_pin.session.measured import MeasuredTrial
from twolink_pin.session.report import status, status_lines, write_replay
from twolink_pin.session.stand_in import StandInRobot, simulate_next
from twolink_pin.session.trial_io import read_trial, write_trial

horizon, dt = (1.0, 0.002) if FAST else (4.0, 0.002)
n_trials = 6 if FAST else 10
directory = OUT / "learning_session"
shutil.rmtree(directory, ignore_errors=True)  # a session directory must be new or empty
work = OUT / "learning_session_files"
work.mkdir(exist_ok=True)

# %% [markdown]
# ## Creating the session
#
# An `ILCSetup` names the robot, the model arm the law learns with, the reference, the grid,
# the PD loop and the law. `create` writes the configuration and the first input (trial 0):
# here zero feedforward, so the first trial is the PD loop alone.

# %%
setup = ILCSetup(law=LawSpec("model-based"), horizon=horizon, dt=dt)
session = LearningSession.create(directory, setup)
print(session)
ff = session.next_input()
print("next input:", ff.tau_ff.shape, "on t = 0 ..", ff.t[-1], "s; joints", ff.joint_names)

# %% [markdown]
# ## What the robot's controller gets
#
# `next_input()` is a `Feedforward`: grid times, the feedforward torque per joint (held over
# each sample) and the PD loop's reference. `write_feedforward` writes it as CSV (or `.npz`):
# columns `t`, `tau_ff:<joint>`, `q_ref:<joint>`, `v_ref:<joint>`, the URDF's joint names.

# %%
u_file = write_feedforward(work / "u.csv", ff)
print("\n".join(u_file.read_text().splitlines()[:3]))

# %% [markdown]
# ## One trial by hand
#
# The stand-in reads that file, runs it on the true arm (masses +30 % and +20 %, a 0.3 kg
# payload, position and velocity noise) under the same PD loop, and writes the joint log a
# controller would: `t`, `q:<joint>`, `v:<joint>`, `tau:<joint>` (the total applied torque).
# `record` checks the log, puts it on the ILC grid, takes the error and computes the next input:
# the model-based law linearises the *model* arm along the *measured* trajectory.

# %%
true_arm = setup.with_true({"m1": 1.3, "m2": 1.2, "payload": 0.3}).arms()[0]
noise = Noise(position=1e-5, velocity=1e-4)
robot = StandInRobot.for_session(session, true_arm, noise=noise, seed=1)
log_file = robot.run_file(u_file, work / "measured_1.csv", trial=1)
print("\n".join(log_file.read_text().splitlines()[:3]))
outcome = session.record(log_file)
print(outcome.summary())

# %% [markdown]
# ## The loop
#
# `simulate_next` does the same through files: writes the next input, lets the stand-in run it
# and log it, and records the log.

# %%
for _ in range(n_trials // 2 - 1):
    print(simulate_next(session, robot).summary())

# %% [markdown]
# ## A restart
#
# The session is closed (or the process dies) and opened again later. The law keeps no state
# between trials (the model-based step is computed afresh from the last input and the last
# trial, both stored), so `open` rebuilds it from the configuration and learning goes on as if
# nothing had happened.

# %%
session.close()
session = LearningSession.open(directory)
print(session)
for _ in range(n_trials - session.n_trials):
    print(simulate_next(session, robot).summary())

# %% [markdown]
# ## Logs that cannot be right are refused
#
# A log in degrees, with NaN, with time going backwards, missing a joint, too short, with
# samples lost or wrapped angles is refused with a message naming the column and the sample,
# and the session is untouched. Logs at another rate, with timestamp jitter, a clock offset or
# a few dropped samples are resampled onto the grid instead.

# %%
good = read_trial(log_file)
in_degrees = MeasuredTrial(good.t, np.degrees(good.q), good.joint_names, good.v, good.tau)
try:
    session.record(write_trial(work / "degrees.csv", in_degrees))
except TrialLogError as exc:
    print("refused:", exc)
print("trials still:", session.n_trials)

# %% [markdown]
# ## History
#
# `session.history` holds every input, measured output, error and the per-trial RMS and max
# errors. `twolink-ilc session status DIR` prints the same from the command line.

# %%
history = session.history
print("\n".join(status_lines(status(session))))
fig, ax = plt.subplots(1, 2, figsize=(11, 3.6), layout="constrained")
trials = np.arange(1, history.n_trials + 1)
ax[0].semilogy(trials, history.rms_error, "o-", label="RMS")
ax[0].semilogy(trials, history.max_error, "s--", label="max")
ax[0].set(xlabel="trial", ylabel="error [rad]", title="tracking error per trial")
ax[0].legend()
for k in (0, history.n_trials - 1):
    ax[1].plot(history.t, history.errors[k, :, 1], label=f"trial {k + 1}")
ax[1].set(xlabel="t [s]", ylabel="e (joint 2) [rad]", title="error along the trial")
ax[1].legend()
fig.savefig(OUT / "learning_session.png", dpi=110)

# %% [markdown]
# ## The files
#
# Each trial directory holds the log as given (`measured.csv`), the log on the ILC grid with
# the torque used and the error (`aligned.npz`) and the input computed from it
# (`next_input.csv`); `manifest.json` lists the complete trials with every file's SHA-256.
# The measured trials also play in Meshcat, the reference as a ghost arm.

# %%
for path in sorted(directory.rglob("*")):
    if path.is_file():
        print(f"{path.relative_to(directory)!s:28} {path.stat().st_size:>9} bytes")
print("replay:", write_replay(session, OUT / "learning_session.html"))
session.close()

# %% [markdown]
# ## From the command line
#
# The same loop, with a robot cell instead of the stand-in:
#
# ```
# twolink-ilc session new DIR --robot ur5_robot --law model-based --horizon 4 --dt 0.002
# twolink-ilc session next DIR --out u.csv          # the controller runs u.csv, logs the joints
# twolink-ilc session record DIR measured.csv       # trial k: rms ... max ...
# twolink-ilc session status DIR --plot errors.png
# twolink-ilc session replay DIR --html replay.html
# twolink-ilc session simulate DIR --true payload=1.0@tool0   # the stand-in instead
# ```
