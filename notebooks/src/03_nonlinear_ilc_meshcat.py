# ruff: noqa: E402
# %% [markdown]
# # 3. Nonlinear ILC on the arm, with model mismatch, replayed in 3D
#
# The paper stops at a linear model. Here the plant is the full nonlinear arm, rolled out by
# Pinocchio (RK4 at the ILC sample time, torque held over each sample), with a PD loop inside
# every trial as industrial arms have (feedback + feedforward ILC, as in Tayebi 2004). The
# learning law never sees the true arm: it learns with the paper's arm (`Arm.paper()`) while
# the plant has 30 % heavier links and a 0.2 kg payload at the tip.
#
# Two laws: the model-based one (linearise the *model* arm along the last trial, take a
# norm-optimal step) and a heuristic PD-type law with a zero-phase Q-filter. Then the trials
# are replayed in meshcat, in this notebook and as a self-contained HTML file.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

FAST = os.environ.get("TWOLINK_FAST") == "1"  # set by the test suite: shorter runs
OUT = Path(os.environ.get("TWOLINK_NOTEBOOK_OUT", "results/notebooks"))
OUT.mkdir(parents=True, exist_ok=True)
np.set_printoptions(precision=4, suppress=True, linewidth=110)

# %%
import ilc
from twolink_pin import Arm, ArmPlant, PDFeedback, quintic_reference

model_arm = Arm.paper()  # what the learning law believes
true_arm = Arm.from_params(m1=1.3, m2=1.3, payload=0.2)  # what is really there

T, dt = (2.0, 0.005) if FAST else (8.0, 0.001)
N = round(T / dt)
q_start = np.array([-np.pi / 2, 0.0])  # hanging down, at rest
q_goal = np.array([np.pi / 4, np.pi / 2])
reference = quintic_reference(q_start, q_goal, N=N, dt=dt)
feedback = PDFeedback(kp=[40.0, 20.0], kd=[4.0, 2.0])
plant = ArmPlant(true_arm, dt, N, feedback=feedback, reference=reference)
r = plant.output_reference
t = np.arange(N) * dt
print(f"{N} samples at {dt} s")
print("true arm: ", true_arm.params)
print("model arm:", model_arm.params)

# %% [markdown]
# ## The model-based law
#
# After each trial the model arm is linearised along the measured trajectory of the true
# arm (one `computeABADerivatives` per sample, the PD loop included), and the next input is
# the norm-optimal step on that LTV model, solved by a backward Riccati recursion in $O(N)$.

# %%
import time

from twolink_pin.learning.model_based import ModelBasedILC

start = time.perf_counter()
model_based = ilc.run(plant, r, ModelBasedILC(model_arm), max_trials=10, tol=1e-9, stop="rms")
seconds = (time.perf_counter() - start) / model_based.n_trials
rms = model_based.rms_error
print("RMS error per trial [rad]:", " ".join(f"{e:.2e}" for e in rms))
print(
    f"model-based: {rms[0]:.3g} -> {rms[-1]:.3g} rad, {rms[0] / rms[-1]:.0f}x in "
    f"{model_based.n_trials} trials, {1000 * seconds:.0f} ms per trial (rollout + update)"
)

# %% [markdown]
# ## A heuristic law: PD-type with a Q-filter
#
# $u_{k+1} = Q\,(u_k + k_p e_k + k_d \dot e_k)$, with $Q$ a zero-phase Butterworth low-pass
# at 5 Hz (`scipy.signal.filtfilt`). No model at all.

# %%
heuristic = ilc.QFilter(ilc.PDType(kp=5.0, kd=0.5), cutoff=5.0)
pd_plant = ArmPlant(true_arm, dt, N, feedback=feedback, reference=reference)
start = time.perf_counter()
pd = ilc.run(pd_plant, r, heuristic, max_trials=30, tol=1e-9, stop="rms")
seconds = (time.perf_counter() - start) / pd.n_trials
print(
    f"PD + Q-filter: {pd.rms_error[0]:.3g} -> {pd.rms_error[-1]:.3g} rad, "
    f"{pd.rms_error[0] / pd.rms_error[-1]:.0f}x in {pd.n_trials} trials ({pd.status}), "
    f"{1000 * seconds:.0f} ms per trial"
)

# %%
fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
for name, result in (("model-based", model_based), ("PD + Q-filter", pd)):
    trials = np.arange(1, result.n_trials + 1)
    axes[0].semilogy(trials, result.rms_error, marker="o", ms=3, label=name)
axes[0].set(xlabel="trial", ylabel="RMS error [rad]", title="error per trial")
axes[0].legend()
for k in (0, model_based.n_trials - 1):
    for j in range(2):
        axes[1].plot(t, model_based.e[k, :, j], lw=1, label=f"trial {k + 1}, joint {j + 1}")
axes[1].set(xlabel="t [s]", ylabel="e [rad]", title="model-based: first and last trial")
axes[1].legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "nonlinear_ilc.png", dpi=100)

# %% [markdown]
# ## Replay in 3D
#
# `Replay.from_result` takes the run's joint angles; the reference is the translucent ghost
# arm. The page embeds meshcat's viewer and every selected trial, so it plays here with no
# server, and the same file opens in any browser, offline. Pick a trial (or "all trials") in
# the selector at the top left.

# %%
from twolink_pin.viewer import Replay

replay = Replay.from_result(true_arm, model_based, dt, trials=[0, 1, 2, -1])
html = replay.to_html(OUT / "nonlinear_ilc.html")
print(f"wrote {html} ({html.stat().st_size / 1e6:.1f} MB)")
replay.inline(height=420)

# %% [markdown]
# ### A live viewer
#
# For interactive work: a meshcat server on 127.0.0.1 only (never reachable from the network),
# started in a child process. It returns at once; open the printed URL in a browser on this
# machine, or show it in the notebook with `viewer.iframe()`.

# %%
from twolink_pin.viewer import LiveViewer

viewer = LiveViewer()
replay.show(viewer, trial=-1)
print(viewer, "- serving the last trial")

# %%
viewer.close()  # stops the server
print(viewer)

# %% [markdown]
# The same experiment from the command line, with its `results.json` and the replay:
#
# ```
# twolink-ilc run --law model-based --true m1=1.3,m2=1.3,payload=0.2 --html replay.html
# ```
