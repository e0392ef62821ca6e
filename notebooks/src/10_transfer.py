# ruff: noqa: E402
# %% [markdown]
# # 10. Learn once, move anywhere
#
# What ILC learns holds for one trajectory. A learnt trial also records what the arm needed:
# its rigid body, its friction, its actuator. Here the true UR5 carries 1.5 kg at `tool0` the
# model does not know, has 0.5 N m of Coulomb friction per joint and a 5 ms actuator lag.
#
# 1. learn the default move with the model-based law;
# 2. fit a `FeedforwardModel` to that trial: the identified arm plus a cross-validated residual
#    (friction, lag, inertia); read its report;
# 3. on a move never learnt, start from the nominal model's computed torque, from the identified
#    rigid arm alone, and from the prediction; let the law refine each.

# %%
import os
from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

FAST = os.environ.get("TWOLINK_FAST") == "1"  # set by the test suite: shorter runs
OUT = Path(os.environ.get("TWOLINK_NOTEBOOK_OUT", "results/notebooks"))
OUT.mkdir(parents=True, exist_ok=True)
np.set_printoptions(precision=4, suppress=True, linewidth=110)

# %% [markdown]
# ## Learn one move
#
# The same as `twolink-ilc run --robot ur5_robot --true payload=1.5@tool0 --effects
# friction=0.5,lag=0.005 --law model-based --horizon 4 --u0 model --save-transfer`.

# %%
from twolink_pin import ILCSetup, LawSpec
from twolink_pin.transfer import FeedforwardModel, trial_from_result

dt, trials = (2e-3, 5) if FAST else (1e-3, 10)
setup = ILCSetup(law=LawSpec("model-based"), robot="ur5_robot", horizon=4.0, dt=dt,
                 true_params={"payload@tool0": 1.5}, effects="friction=0.5,lag=0.005",
                 u0="model", trials=trials, tol=1e-12)  # fmt: skip
learnt = setup.run()
print("learnt move, RMS per trial [rad]:", " ".join(f"{e:.2e}" for e in learnt.rms_error))

# %% [markdown]
# ## Fit the feedforward model
#
# The trial is read along its measured motion with the actuators' torque (exact whether or not
# it converged) and its command (for the lag). The report: what each part misses of the
# feedforward, the residual held out (one trial: five time blocks).

# %%
model = FeedforwardModel.fit(setup.model_arm(), [trial_from_result(setup, learnt)],
                             "payload@tool0")  # fmt: skip
print(model.report.text())
print("payload mass [kg]:", dict(zip(model.names, model.estimates, strict=True))["payload@tool0.m"])
print("actuator lead [s]:", model.actuator_lag)

# %% [markdown]
# ## A move never learnt
#
# Another start, goal and duration. Three first inputs, then the law refines each.

# %%
model_arm = setup.model_arm()
start = setup.endpoints(model_arm)[0]
q_start = start + np.array([0.1, 0.2, -0.2, 0.2, -0.1, -0.2])
q_goal = start + np.array([0.5, 0.6, 0.3, 0.1, -0.5, -0.8])
new = replace(setup, q_start=tuple(q_start), q_goal=tuple(q_goal), horizon=5.0,
              trials=3 if FAST else 10, tol=1e-5)  # fmt: skip
parts = model.parts(new.make_reference(model_arm))
starts = {"--u0 model": None, "identified rigid arm": parts["rigid"],
          "transfer": np.sum(list(parts.values()), axis=0)}  # fmt: skip
runs = {}
for name, u0 in starts.items():
    run = new.run() if u0 is None else replace(new, u0="zero").run(u0=u0)
    runs[name] = run.rms_error
    print(f"{name:22s}", " ".join(f"{e:.2e}" for e in run.rms_error))

# %%
fig, ax = plt.subplots(figsize=(6.5, 3.8))
for name, rms in runs.items():
    ax.semilogy(np.arange(1, len(rms) + 1), rms, "o-", label=name)
ax.axhline(1e-5, color="k", ls=":", lw=1)
ax.set(xlabel="trial", ylabel="RMS error [rad]", title="UR5, a move never learnt")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "transfer.png", dpi=100)

# %% [markdown]
# Measured on five such moves (`python benchmarks/transfer_moves.py`, 1 ms, 10 training trials;
# `docs/transfer.md`): the first trial from the prediction is 121x to 714x below the nominal
# model's computed torque and 107x to 663x below the identified rigid arm alone, and reaches
# 1e-5 rad in 4 to 25 trials where `--u0 model` needs 59 or more than 60.
