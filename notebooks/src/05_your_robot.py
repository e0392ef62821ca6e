# ruff: noqa: E402
# %% [markdown]
# # 5. Your robot: a UR5 carrying an unknown payload
#
# Everything of the earlier notebooks on an arm of your own: here the UR5 of
# `example-robot-data` (any fixed-base revolute URDF works the same: `robot=` takes an
# example-robot-data name or a URDF path). The true arm carries a 1.5 kg payload at its flange
# (`tool0`) that the learning law does not know: it learns with the bare UR5.
#
# 1. the **prediction**, before any trial: the laws on the arm's closed loop linearised at the
#    start (`ilc.analyze` and a run on that linear model);
# 2. **model-based vs PD learning** on the nonlinear arm, RMS error per trial;
# 3. the **replay** of the trials in 3D, inline, with the payload drawn (magenta) and the
#    reference as a ghost arm;
# 4. **exploration**: sliders for the payload, a link's mass, the law and the gains, which
#    re-run the prediction and a short learning run and update the plot and a live 3D view.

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
# ## The experiment
#
# An `ILCSetup` names the robot, the edits that make the true arm (`payload@tool0`: 1.5 kg at
# the flange), the law and the trial. The reference is a quintic move of every joint by up to
# 0.5 rad from mid-limits; the PD loop inside each trial is designed per joint from the model
# arm's mass matrix at the start (natural frequency 10 rad/s, critically damped) and checked
# for stability at the sample time before the first trial.

# %%
import ilc
from twolink_pin import ILCSetup
from twolink_pin.experiments.law_spec import LawSpec
from twolink_pin.learning.model_based import default_r_weight

T, dt = (2.0, 5e-3) if FAST else (8.0, 1e-3)
trials_mb, trials_pd = (5, 8) if FAST else (10, 20)
setup = ILCSetup(
    robot="ur5_robot",
    true_params={"payload@tool0": 1.5},
    law=LawSpec("model-based"),
    horizon=T,
    dt=dt,
    trials=trials_mb,
    tol=1e-12,
)
true_arm, model_arm = setup.arms()
reference = setup.make_reference(model_arm)
kp, kd = setup.feedback_gains(model_arm)
print(f"{true_arm.nv} joints: {', '.join(true_arm.joint_names)}; {setup.n_samples} samples")
print("PD loop: kp =", kp, "\n         kd =", kd)
for change in model_arm.parameter_diff(true_arm):
    print("unknown to the law:", change.to_dict())

# %% [markdown]
# ## Prediction, before any trial
#
# On the closed loop linearised at rest at the start (`setup.linear_model`), the model-based
# law's linear counterpart is the norm-optimal law on the *model* arm's linearisation, with the
# same weight; the PD law is itself linear. `ilc.analyze` gives the spectral radius of the
# trial-to-trial map (< 1: converges) and its 2-norm (< 1: monotonic) on a coarse grid (its
# lifted matrices grow as $N^2$); the same laws run on the linear model predict the error per
# trial. The linearisation leaves out gravity's pull away from the start, so it predicts the
# *rate* of learning better than the first trial's error.

# %%
r_weight = default_r_weight(model_arm, reference.q[0])
laws = {
    "model-based": LawSpec("norm-optimal", r_weight=r_weight),  # its linear counterpart
    "PD + Q-filter": LawSpec("pd"),
}
coarse = replace(setup, plant="linear", dt=T / 40)
predicted = {}
for name, law in laws.items():
    linear = replace(setup, plant="linear", law=law, trials=trials_pd)
    predicted[name] = linear.run().rms_error
    c_true, c_model = coarse.arms()
    a = ilc.analyze(coarse.linear_model(c_true, c_model), law.build(coarse, c_model))
    print(
        f"{name:14s} spectral radius {a.spectral_radius:.4f}, 2-norm {a.monotonic_norm:.4f}; "
        f"predicted RMS x{predicted[name][0] / predicted[name][-1]:.3g} in {trials_pd} trials"
    )

# %% [markdown]
# ## Model-based vs PD learning on the nonlinear arm
#
# The model-based law linearises the model arm along each measured trial and takes a
# norm-optimal step (`ModelBasedILC`); the PD-type law with a 2 Hz zero-phase Q-filter needs no
# model at all.

# %%
import time

runs = {}
for name, law, k in (("model-based", LawSpec("model-based"), trials_mb),
                     ("PD + Q-filter", LawSpec("pd"), trials_pd)):  # fmt: skip
    start = time.perf_counter()
    runs[name] = replace(setup, law=law, trials=k).run()
    seconds = (time.perf_counter() - start) / runs[name].n_trials
    rms = runs[name].rms_error
    print(
        f"{name:14s} {rms[0]:.3g} -> {rms[-1]:.3g} rad: x{rms[0] / rms[-1]:.3g} in "
        f"{len(rms)} trials ({1000 * seconds:.0f} ms per trial)"
    )
print(
    "model-based RMS per trial [rad]:", " ".join(f"{e:.2e}" for e in runs["model-based"].rms_error)
)

# %%
fig, ax = plt.subplots(figsize=(7, 3.8))
for (name, result), colour in zip(runs.items(), ("C0", "C1"), strict=True):
    k = np.arange(1, result.n_trials + 1)
    ax.semilogy(k, result.rms_error, "o-", color=colour, label=f"{name} (nonlinear arm)")
    p = predicted[name][: result.n_trials]
    ax.semilogy(np.arange(1, len(p) + 1), p, "--", color=colour, alpha=0.7,
                label=f"{name}, predicted (linearised)")  # fmt: skip
ax.set(xlabel="trial", ylabel="RMS error [rad]", title="UR5 with an unknown 1.5 kg payload")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "your_robot.png", dpi=100)

# %% [markdown]
# ## Replay
#
# The first, second and last model-based trials, and the reference as a translucent ghost. The
# payload is the magenta sphere at the flange. The page holds each mesh once (decimated) and
# the key frames as binary buffers, so it stays small; the same file opens in any browser,
# offline, and `your_robot.html#trial=3` opens the third trial listed.

# %%
from twolink_pin.viewer import Replay

replay = Replay.from_result(true_arm, runs["model-based"], dt, trials=[0, 1, -1])
html = replay.to_html(OUT / "your_robot.html")
print(f"wrote {html} ({html.stat().st_size / 1e6:.2f} MB)")
replay.inline(height=420)

# %% [markdown]
# ## Explore
#
# `Explorer` holds the experiment's controls: the payload at `tool0`, a scale on the forearm's
# mass and inertia, the law, the learning gain (p/d/pd: the scale of the feedback gains;
# model-based and norm-optimal: a factor on the step's weight) and the feedback's natural
# frequency. Each change re-runs the prediction and a short learning run (shorter than above,
# to answer quickly), updates the plot and, if a live viewer is attached, shows the last trial
# there. `ExplorerControls` wires ipywidgets to it: move a slider and release it.

# %%
from IPython.display import display

from twolink_pin.viewer import Explorer, ExplorerControls, LiveViewer

explorer = Explorer(
    "ur5_robot", frame="tool0", link="forearm_link", horizon=1.0 if FAST else 2.0, dt=0.01,
    trials=3 if FAST else 5, payload=1.5,
)  # fmt: skip
viewer = LiveViewer(start_timeout=120.0)  # a meshcat server on 127.0.0.1 only
explorer.viewer = viewer
controls = ExplorerControls(explorer, payload_max=4.0)
print(viewer, "- the last trial of each update is shown there (viewer.iframe() embeds it)")
display(controls.box)

# %%
display(explorer.figure)

# %% [markdown]
# The controls can be set from code too (the same callback as a slider's): a heavier payload
# learns more slowly with the same model, and a too stiff feedback is refused before any trial,
# with the largest stable gain in the message.

# %%
controls.controls["payload"].value = 3.0
print(controls.status.value)
controls.controls["wn"].value = 30.0
print(controls.status.value)
display(explorer.figure)

# %%
viewer.close()  # stops the server
print(viewer)

# %% [markdown]
# The same experiment from the command line, with its `results.json` and the replay:
#
# ```
# twolink-ilc run --robot ur5_robot --true payload=1.5@tool0 --law model-based --html replay.html
# ```
