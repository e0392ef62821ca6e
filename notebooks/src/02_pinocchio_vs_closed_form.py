# ruff: noqa: E402
# %% [markdown]
# # 2. Pinocchio against the closed form, and the linearisation against eq. 8
#
# `twolink_pin.Arm` computes every dynamics term with Pinocchio's algorithms on the URDF
# (`urdf/two_link.urdf`, or the same template with other parameters). This notebook holds it
# against the paper's hand-derived eq. 3 (`twolink_pin.model.closed_form`) at random states, checks
# two structural properties, compares the analytic linearisation (`computeABADerivatives`)
# with finite differences, and puts eq. 8 beside Pinocchio's linearisation at the operating
# point that matches it best.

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
# ## M, C and G at random states, for several arms
#
# Relative error $\lVert X_{pin} - X_{eq. 3} \rVert / \lVert X_{eq. 3} \rVert$, worst case
# over the states, for five parameter sets (masses, lengths, g and a tip payload).

# %%
from twolink_pin import Arm, closed_form, paper

rng = np.random.default_rng(0)
param_sets = [
    closed_form.Params(),
    closed_form.Params(m1=2.0, m2=0.5),
    closed_form.Params(l1=0.5, l2=0.2),
    closed_form.Params(m1=1.3, m2=1.3, payload=0.2),
    closed_form.Params(m1=0.7, m2=3.0, l1=0.25, l2=0.45, g=9.81, payload=1.0),
]


def relative(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


n_states = 50 if FAST else 500
errors = []
for p in param_sets:
    arm = Arm.from_params(m1=p.m1, m2=p.m2, l1=p.l1, l2=p.l2, g=p.g, payload=p.payload)
    worst = {"M": 0.0, "C": 0.0, "G": 0.0}
    for _ in range(n_states):
        q, v = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5.0, 5.0, 2)
        pairs = {
            "M": (arm.mass_matrix(q), closed_form.mass_matrix(q, p)),
            "C": (arm.coriolis(q, v), closed_form.coriolis(q, v, p)),
            "G": (arm.gravity(q), closed_form.gravity(q, p)),
        }
        for key, (ours, theirs) in pairs.items():
            worst[key] = max(worst[key], relative(ours, theirs))
    errors.append(worst)
    print(f"{p}\n    worst relative error: " + ", ".join(f"{k} {e:.1e}" for k, e in worst.items()))
print("largest over all:", max(max(w.values()) for w in errors))

# %% [markdown]
# ## Structure: M is symmetric positive definite, $\dot M - 2C$ is skew-symmetric

# %%
arm = Arm.paper()
q, v = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3.0, 3.0, 2)
mass = arm.mass_matrix(q)
print("M =\n", mass, "\neigenvalues:", np.linalg.eigvalsh(mass))
h = 1e-6
mass_dot = (arm.mass_matrix(q + h * v) - arm.mass_matrix(q - h * v)) / (2 * h)
skew = mass_dot - 2 * arm.coriolis_matrix(q, v)
print("max |(Mdot - 2C) + (Mdot - 2C)^T| =", np.abs(skew + skew.T).max())

# %% [markdown]
# ## The analytic linearisation against central finite differences
#
# At a state away from equilibrium (moving, with a torque other than the holding torque),
# with state $x = [\theta, \dot\theta]$.

# %%
q, v = np.array([0.4, -0.9]), np.array([0.5, -1.2])
tau = arm.gravity(q) + np.array([0.3, -0.1])
A, B = arm.linearize(q, v, tau)
x = np.concatenate([q, v])


def f(x, tau):
    return np.concatenate([x[2:], arm.forward_dynamics(x[:2], x[2:], tau)])


eps = 1e-6
A_fd = np.column_stack([(f(x + eps * e, tau) - f(x - eps * e, tau)) / (2 * eps) for e in np.eye(4)])
B_fd = np.column_stack([(f(x, tau + eps * e) - f(x, tau - eps * e)) / (2 * eps) for e in np.eye(2)])
print("A =\n", A)
print("max |A - A_fd| =", np.abs(A - A_fd).max(), "  max |B - B_fd| =", np.abs(B - B_fd).max())

# %% [markdown]
# ## Eq. 8 beside Pinocchio's linearisation
#
# Eq. 8 matches best hanging straight down, $\theta = (-\pi/2, 0)$, at rest with the holding
# torque. `twolink_pin.paper.model_report` computes the comparison of `docs/paper-model.md`.

# %%
from twolink_pin.paper.model_report import Q_BEST, compare

comparison = compare()
print("operating point theta =", Q_BEST)
print("eq. 8 A:\n", paper.A)
print("Pinocchio A:\n", comparison.a_pin)
print("eq. 8 B:\n", paper.B)
print("Pinocchio B:\n", comparison.b_pin)

# %%
diff = comparison.a_pin - paper.A
print("entries of A that differ by more than 0.01:")
for i, j in zip(*np.nonzero(np.abs(diff) > 0.01), strict=True):
    print(f"  A[{i},{j}]: eq. 8 {paper.A[i, j]:9.3f}   Pinocchio {comparison.a_pin[i, j]:9.3f}")
b_rel = np.abs(comparison.b_pin - paper.B).max() / np.abs(comparison.b_pin).max()
print(f"B: largest difference {b_rel:.1e} of its largest entry")
print(f"g that reproduces eq. 8's A[2,0] without the coupling terms: {comparison.g_fit:.3f}")
print("damping matrix that eq. 8's velocity block implies [N m s/rad]:\n", comparison.damping_fit)
print("eigenvalues, eq. 8:    ", np.round(comparison.eig_paper, 3))
print("eigenvalues, Pinocchio:", np.round(comparison.eig_pin, 3))

# %% [markdown]
# The same linearisation as a python-control `StateSpace` ($C = [I\; 0]$), and the
# open-loop response to a unit step on $\tau_1$ of both models: eq. 8 has damping that eq. 3
# does not, so Pinocchio's linear model oscillates without decay.

# %%
import control

linear = arm.state_space(Q_BEST)
print("inputs", linear.input_labels, "outputs", linear.output_labels)
t = np.linspace(0.0, 10.0, 1001)
fig, axes = plt.subplots(1, 2, figsize=(10, 3.5), sharex=True)
for name, system in (("eq. 8", control.ss(*paper.state_space())), ("Pinocchio", linear)):
    response = control.step_response(system, t, input=0)
    for j, ax in enumerate(axes):
        ax.plot(response.time, np.squeeze(response.outputs[j]), label=name)
for j, ax in enumerate(axes):
    ax.set(xlabel="t [s]", ylabel=f"theta{j + 1} [rad]", title=f"step on tau1: link {j + 1}")
axes[0].legend()
fig.tight_layout()
