# ruff: noqa: E402
# %% [markdown]
# # 4. Swap the URDF: masses, lengths, payload, another robot
#
# The same ILC set-up on arms that differ from the one it was designed for: heavier links,
# longer links, a payload, and a different robot altogether (`double_pendulum_simple` from
# `example-robot-data`). For each arm, `ilc.analyze` predicts the convergence on the
# closed-loop linearisation at the start configuration, before any trial, and the nonlinear
# runs show what happens.
#
# The controller is fixed, as on a real cell that does not know the payload: the PD loop and
# the learning gains are designed on the paper's arm.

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
from twolink_pin.learning.model_based import ModelBasedILC
from twolink_pin.model.example_robots import example_robot_urdf

T, dt = (2.0, 0.01) if FAST else (4.0, 0.01)
N = round(T / dt)
trials_pd, trials_mb = (10, 5) if FAST else (20, 8)


def pd_feedback(arm, q, wn=12.0, zeta=0.7):
    """PD gains that give each joint a natural frequency wn [rad/s] on arm's inertia at q."""
    m = np.diag(arm.mass_matrix(q))
    return PDFeedback(kp=wn**2 * m, kd=2 * zeta * wn * m)


def learning_law(arm, q, alpha=20.0):
    """PD-type learning scaled by arm's mass matrix at q, with a 5 Hz zero-phase Q-filter."""
    mass = arm.mass_matrix(q)
    return ilc.QFilter(ilc.PDType(kp=alpha * mass, kd=0.1 * alpha * mass), cutoff=5.0)


def closed_loop_model(arm, feedback, q):
    """The PD loop linearised at rest at q: feedforward torque in, joint angles out."""
    A, B = arm.linearize(q)
    n = arm.nv
    gains = np.hstack([np.diag(feedback.kp * np.ones(n)), np.diag(feedback.kd * np.ones(n))])
    C = np.hstack([np.eye(n), np.zeros((n, n))])
    return ilc.LinearPlant(A - B @ gains, B, C, dt, N)


# %% [markdown]
# ## The arms
#
# `Arm.from_params` renders the bundled URDF's template with other parameters; `Arm.from_urdf`
# loads any fixed-base revolute chain. All two-link variants start hanging down and move
# 0.8 rad and 0.6 rad along a minimum-jerk path.

# %%
nominal = Arm.paper()
variants = {
    "paper arm": Arm.paper(),
    "m2 = 2 kg": Arm.from_params(m2=2.0),
    "l1 = l2 = 0.4 m": Arm.from_params(l1=0.4, l2=0.4),
    "payload 0.5 kg": Arm.from_params(payload=0.5),
    "payload 2 kg": Arm.from_params(payload=2.0),
    "m = 1.3 kg, payload 0.2 kg": Arm.from_params(m1=1.3, m2=1.3, payload=0.2),
}
q0 = np.array([-np.pi / 2, 0.0])
move = np.array([0.8, 0.6])
reference = quintic_reference(q0, q0 + move, N=N, dt=dt)
feedback = pd_feedback(nominal, q0)
law = learning_law(nominal, q0)
print("PD loop:", feedback)
for name, arm in variants.items():
    print(f"{name:28s} M(q0) diagonal {np.diag(arm.mass_matrix(q0))}, G(q0) {arm.gravity(q0)}")

# %% [markdown]
# ## Prediction, then the runs
#
# For each arm: the spectral radius of the Q-filtered law's trial-to-trial map on the arm's
# closed-loop model (< 1: converges; the closer to 1, the slower), and its 2-norm (< 1:
# monotonic). Then the nonlinear runs: the same heuristic law, and the model-based law that
# learns with the paper's arm whatever the true arm is.

# %%
rows = {}
for name, arm in variants.items():
    analysis = ilc.analyze(closed_loop_model(arm, feedback, q0), law)
    plant = ArmPlant(arm, dt, N, feedback=feedback, reference=reference)
    r = plant.output_reference
    heuristic = ilc.run(plant, r, law, max_trials=trials_pd, tol=1e-9, stop="rms")
    plant = ArmPlant(arm, dt, N, feedback=feedback, reference=reference)
    model_based = ilc.run(
        plant, r, ModelBasedILC(nominal), max_trials=trials_mb, tol=1e-9, stop="rms"
    )
    rows[name] = (analysis, heuristic, model_based)

header = f"{'arm':28s} {'rho':>7s} {'||map||':>8s} | {'PD+Q gain':>9s} {'per trial':>9s}"
print(header + " | model-based")
for name, (analysis, heuristic, model_based) in rows.items():
    e = heuristic.rms_error
    factor = np.median(e[1:] / e[:-1])
    mb = model_based.rms_error
    print(
        f"{name:28s} {analysis.spectral_radius:7.4f} {analysis.monotonic_norm:8.4f} | "
        f"{e[0] / e[-1]:8.1f}x {factor:9.3f} | {mb[0] / mb[-1]:8.0f}x in {model_based.n_trials}"
    )

# %%
fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True)
for name, (_, heuristic, model_based) in rows.items():
    axes[0].semilogy(np.arange(1, heuristic.n_trials + 1), heuristic.rms_error, label=name)
    axes[1].semilogy(np.arange(1, model_based.n_trials + 1), model_based.rms_error, label=name)
axes[0].set(xlabel="trial", ylabel="RMS error [rad]", title="PD + Q-filter (paper arm's gains)")
axes[1].set(xlabel="trial", title="model-based (model: the paper arm)")
axes[1].legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "swap_parameters.png", dpi=100)

# %%
rho = [rows[name][0].spectral_radius for name in rows]
measured = [np.median(rows[name][1].rms_error[1:] / rows[name][1].rms_error[:-1]) for name in rows]
fig, ax = plt.subplots(figsize=(5, 4))
ax.scatter(rho, measured)
for name, x, y in zip(rows, rho, measured, strict=True):
    ax.annotate(name, (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
ax.set(xlabel="predicted spectral radius", ylabel="measured median RMS ratio per trial")
ax.set_title("prediction vs nonlinear runs", fontsize=10)
fig.tight_layout()

# %% [markdown]
# ## Another robot: `double_pendulum_simple`
#
# A 2-dof planar pendulum from `example-robot-data` (box links, joint axes along x, viscous
# damping in its URDF). Its zero configuration points up, so it hangs at
# $\theta = (\pi, 0)$. It is about 20 times lighter than the paper's arm: its loop and
# learning gains are scaled to its own inertia (and its loop made softer, 6 rad/s, for this
# sample time).

# %%
pendulum = Arm.from_urdf(example_robot_urdf("double_pendulum_simple"))
p0 = np.array([np.pi, 0.0])
print(pendulum, "damping", pendulum.damping, "\nM(p0) =\n", pendulum.mass_matrix(p0))
print("hanging is an equilibrium: G(p0) =", pendulum.gravity(p0))
p_feedback = pd_feedback(pendulum, p0, wn=6.0)
p_law = learning_law(pendulum, p0)
p_reference = quintic_reference(p0, p0 + move, N=N, dt=dt)
p_analysis = ilc.analyze(closed_loop_model(pendulum, p_feedback, p0), p_law)
p_plant = ArmPlant(pendulum, dt, N, feedback=p_feedback, reference=p_reference)
p_r = p_plant.output_reference
p_run = ilc.run(p_plant, p_r, p_law, max_trials=trials_pd, tol=1e-9, stop="rms")
p_plant = ArmPlant(pendulum, dt, N, feedback=p_feedback, reference=p_reference)
p_mb = ilc.run(p_plant, p_r, ModelBasedILC(pendulum), max_trials=trials_mb, tol=1e-9, stop="rms")
e, mb = p_run.rms_error, p_mb.rms_error
rho_p, norm_p = p_analysis.spectral_radius, p_analysis.monotonic_norm
print(f"predicted: rho = {rho_p:.4f}, ||map|| = {norm_p:.4f}")
print(f"PD + Q-filter: {e[0]:.3g} -> {e[-1]:.3g} rad ({e[0] / e[-1]:.1f}x in {p_run.n_trials})")
print(f"model-based:   {mb[0]:.3g} -> {mb[-1]:.3g} rad ({mb[0] / mb[-1]:.0f}x in {p_mb.n_trials})")
