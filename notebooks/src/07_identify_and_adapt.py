# ruff: noqa: E402
# %% [markdown]
# # 7. Identify the arm from its own trials, and let the model-based law adapt
#
# A trial records what system identification needs: the joint angles along a rich motion and
# the torques that made it. Here the UR5 carries a 2.0 kg payload at its flange (`tool0`) that
# the model does not know, and the joint angles are measured with 1e-4 rad of noise.
#
# 1. **identification** of the payload from one trial (`twolink_pin.identify`): estimates with
#    standard errors, the identified arm;
# 2. the **excitation check**: the regressor's singular values, and what a motion that does not
#    excite the payload gives;
# 3. **adaptive vs fixed model-based ILC**: `ModelBasedILC(model, adapt="payload@tool0")`
#    re-identifies after every trial and learns with the identified arm; the true and the
#    measured RMS error per trial.

# %%
import os
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

FAST = os.environ.get("TWOLINK_FAST") == "1"  # set by the test suite: shorter runs
OUT = Path(os.environ.get("TWOLINK_NOTEBOOK_OUT", "results/notebooks"))
OUT.mkdir(parents=True, exist_ok=True)
np.set_printoptions(precision=4, suppress=True, linewidth=110)

# %% [markdown]
# ## The set-up
#
# The same experiment as `twolink-ilc run --robot ur5_robot --true payload=2.0@tool0`: a
# quintic move of every joint by up to 0.5 rad from mid-limits, PD feedback designed from the
# model's mass matrix, and a true arm with a 2 kg point mass at `tool0`.

# %%
from twolink_pin import ILCSetup, Noise, PDFeedback, RolloutOptions, simulate

T, dt = (4.0, 4e-3) if FAST else (8.0, 1e-3)
SIGMA = 1e-4  # output noise on q [rad]
setup = ILCSetup(robot="ur5_robot", true_params={"payload@tool0": 2.0}, horizon=T, dt=dt)
true_arm, model_arm = setup.arms()
reference = setup.make_reference(model_arm)
feedback = PDFeedback(*setup.feedback_gains(model_arm))
noise = RolloutOptions(noise=Noise(position=SIGMA))
for change in model_arm.parameter_diff(true_arm):
    print("unknown to the model:", change.to_dict())

# %% [markdown]
# ## Identification from one trial
#
# One trial: the model's inverse dynamics along the reference as feedforward, the PD loop,
# noisy measurements. `identify` reads its measured angles (`q_meas`) and the applied torques
# (`tau`), low-passes both (3 Hz, zero phase), writes the torque equation linear in the
# payload's ten inertial parameters (mass, first moments, inertia about the frame's origin) and
# solves for physically consistent values with the model as prior.

# %%
from twolink_pin import identify

trial = simulate(
    true_arm, setup.inverse_dynamics(model_arm), dt, reference.q[0], None, feedback, reference,
    options=noise, seed=0,
)  # fmt: skip
result = identify(model_arm, trial, "payload@tool0")
truth = np.zeros(10)
truth[0] = 2.0  # a point mass at the frame's origin: m = 2, everything else 0
print(f"{'parameter':22s} {'true':>8s} {'estimate':>12s} {'std. error':>11s} {'error/SE':>9s}")
for name, t, e, s in zip(result.names, truth, result.estimates, result.standard_errors,
                         strict=True):  # fmt: skip
    print(f"{name:22s} {t:8.4g} {e:12.6f} {s:11.2e} {(e - t) / s:9.2f}")
mass, se = result.estimate("payload@tool0.m")
print(f"\nmass {mass:.6f} +- {se:.1e} kg: {100 * abs(mass - 2.0) / 2.0:.4f} % off")
print("torque residual RMS per joint [N m], model -> identified:")
print(" ", result.residual_rms_prior, "\n ", result.residual_rms)

# %% [markdown]
# The identified arm is the model arm with the estimate as a `payload` link of its URDF
# (`Arm.with_payload`): its Pinocchio model, URDF text and replay agree.

# %%
for change in result.arm.parameter_diff(model_arm):
    print(change.to_dict())

# %% [markdown]
# ## Excitation check
#
# Before trusting an estimate: how well does the motion excite the unknowns? The singular
# values of the (weighted, column-scaled) base regressor say it; a direction whose singular
# value is below 1e-3 of the largest is one the motion hardly changes the torques along, and
# `identify` warns with it (there the estimate is the prior's). A move of the first joint
# alone, the rest of the arm held, turns the payload about one vertical axis only: some
# combinations of its rotational inertia never change the torques.

# %%
import pinocchio as pin

from twolink_pin import IdentificationWarning, quintic_reference

goal = reference.q[0].copy()
goal[0] += 1.0
one_joint = quintic_reference(reference.q[0], goal, N=setup.n_samples, dt=dt, duration=T)
u_one = np.array([pin.rnea(model_arm.model, model_arm.data, one_joint.q[k], one_joint.v[k],
                           one_joint.a[k]) for k in range(setup.n_samples)])  # fmt: skip
base_only = simulate(true_arm, u_one, dt, one_joint.q[0], None, feedback, one_joint,
                     options=noise, seed=1)  # fmt: skip
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always", IdentificationWarning)
    poor = identify(model_arm, base_only, "payload@tool0")
for w in caught:
    print("warning:", w.message)
print(f"\ncondition number: the move {result.condition_number:.3g}, the first joint alone "
      f"{poor.condition_number:.3g}")  # fmt: skip
m_one, se_one = poor.estimate("payload@tool0.m")
print(f"the first joint alone, mass estimate: {m_one:.6f} +- {se_one:.1e} kg")

fig, ax = plt.subplots(figsize=(7, 3.2))
for res, label in ((result, "the quintic move"), (poor, "the first joint alone")):
    sv = res.singular_values / res.singular_values[0]
    ax.semilogy(np.arange(1, len(sv) + 1), sv, "o-", label=label)
ax.axhline(result.excitation.threshold, color="k", ls=":", label="threshold")
ax.set(xlabel="base parameter direction", ylabel="relative singular value",
       title="Excitation of the payload's parameters")  # fmt: skip
ax.legend(fontsize=8)
fig.tight_layout()

# %% [markdown]
# ## Adaptive vs fixed model-based ILC
#
# Both laws start from zero feedforward on the same noisy plant. The fixed law linearises the
# bare UR5 along each trial and steps on the measured error; the adaptive law re-identifies the
# payload from the trials so far after each one, and steps on the *identified* arm's predicted
# error (plus the trials' mean residual, low-passed), so the fresh noise of each trial does not
# go into the next input (`twolink_pin.learning.adaptive_step`). The true RMS error (reference
# minus the arm's actual angles) is what the noise does not hide; the measured one cannot fall
# below about the noise, 1e-4 rad.

# %%
import time

import ilc
from twolink_pin.learning.arm_plant import ArmPlant
from twolink_pin.learning.model_based import ModelBasedILC, default_r_weight

TRIALS = 3 if FAST else 10


def run(adapt):
    plant = ArmPlant(true_arm, dt, setup.n_samples, q0=reference.q[0], feedback=feedback,
                     reference=reference, options=noise, seed=2)  # fmt: skip
    law = ModelBasedILC(
        model_arm, r_weight=default_r_weight(model_arm, reference.q[0]), adapt=adapt
    )
    true_rms = []

    def callback(trial, max_error, rms_error):
        e = plant.output_reference - plant.last_result.q[: setup.n_samples]
        true_rms.append(float(np.sqrt(np.mean(e[trial.mask] ** 2))))

    start = time.perf_counter()
    out = ilc.run(plant, plant.output_reference, law, None, max_trials=TRIALS, tol=1e-12,
                  callback=callback, stop="max")  # fmt: skip
    print(f"{adapt or 'fixed'}: {time.perf_counter() - start:.1f} s")
    return {"true": np.array(true_rms), "measured": out.rms_error, "estimates": law.estimates}


runs = {"fixed model": run(None), "adaptive": run("payload@tool0")}
for name, r in runs.items():
    print(f"{name:12s} true     ", " ".join(f"{x:.2e}" for x in r["true"]))
    print(f"{name:12s} measured ", " ".join(f"{x:.2e}" for x in r["measured"]))

# %%
fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 3.8))
for (name, r), colour in zip(runs.items(), ("C0", "C3"), strict=True):
    k = np.arange(1, len(r["true"]) + 1)
    ax.semilogy(k, r["true"], "o-", color=colour, label=f"{name}: true")
    ax.semilogy(k, r["measured"], "x--", color=colour, alpha=0.6, label=f"{name}: measured")
ax.axhline(1e-5, color="k", ls=":", lw=1)
ax.set(xlabel="trial", ylabel="RMS error [rad]", title="UR5, 2 kg unknown, noise 1e-4 rad")
ax.legend(fontsize=8)
est = runs["adaptive"]["estimates"]
m = np.array([e["values"]["payload@tool0.m"] for e in est])
s = np.array([e["standard_errors"]["payload@tool0.m"] for e in est])
bx.errorbar([e["trial"] for e in est], m - 2.0, yerr=s, fmt="o-", color="C3", capsize=3)
bx.axhline(0.0, color="k", lw=1)
bx.set(xlabel="identified after trial", ylabel="mass estimate - 2 kg [kg]",
       title="the adaptive law's payload mass (+- 1 SE)")  # fmt: skip
fig.tight_layout()
fig.savefig(OUT / "identify_and_adapt.png", dpi=100)

# %% [markdown]
# Measured with `python benchmarks/bench_adapt.py` (8 s trials at 1 ms, 20 trials; see
# `docs/identification.md`): the fixed law's true RMS error stalls near 5e-5 rad, where each
# step puts the last trial's noise back into the input, and never reaches 1e-5 rad; the
# adaptive law is at 1.1e-5 rad after trial 2, below 1e-5 from trial 3 and settles near 5.5e-6
# rad, which is what the PD loop's response to the noise alone leaves (the true arm fed its own
# inverse dynamics: 5.6e-6 rad). Without noise the fixed law needs 6 trials to 1e-5 rad, the
# adaptive law 2.
