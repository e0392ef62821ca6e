# ruff: noqa: E402
# %% [markdown]
# # 1. The paper's experiment, reproduced
#
# The seed paper (*Iterative learning control of a two link robot arm*) linearises the
# two-link arm of its eq. 3 into the state-space model of eq. 8, applies Arimoto's D-type
# ILC, $u_{k+1}(t) = u_k(t) + L\,\dot e_k(t)$, over 8 s at 0.1 s, stops when
# $\max|e| < 0.05$, and claims "full tracking of the desired input for 8 s with zero
# steady-state error" and "very fast convergence", against an integral-only PID.
#
# This notebook runs the whole experiment as `twolink-ilc paper` does, then takes the ILC
# part apart by hand with the `ilc` engine: the plant, the law, the analysis that predicts the
# outcome before the first trial, and the run. `docs/reproduction.md` explains every
# difference from the paper's numbers.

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
# ## Eq. 8, as printed

# %%
from twolink_pin import paper

print("A =\n", paper.A)
print("B =\n", paper.B)
print(f"t = 0 .. {paper.HORIZON_S} s at {paper.DT_S} s: N = {paper.N_SAMPLES} samples")
print(f"stop rule: max |e| < {paper.TOL} rad")

# %% [markdown]
# ## The whole experiment in one call
#
# Open loop, integral-only PID, the D-type ILC of the pseudocode and the laws that do reach
# the paper's claim, on eq. 8 and, side by side, on the Pinocchio linearisation of the bundled
# URDF. The table is the one `twolink-ilc paper` prints.

# %%
from twolink_pin.paper.experiment import run_paper, to_results
from twolink_pin.paper.report import format_table, table_rows

run = run_paper()
results = to_results(run)
print(format_table(table_rows(results)))
print("wall time [s]:", {stage: round(seconds, 2) for stage, seconds in run.seconds.items()})

# %%
from IPython.display import Image, display

from twolink_pin.paper.figures import write_figures

for figure in write_figures(run, OUT / "paper"):
    display(Image(filename=str(figure), width=760))

# %% [markdown]
# ## The ILC part by hand
#
# The paper's plant is eq. 8 sampled at 0.1 s (zero-order hold), its reference a unit step
# on both joints and its first input a unit step on both torques. The state starts at rest,
# so $y(0) = 0$ whatever the input: the error at $t = 0$ cannot be learned away, and the stop
# rule looks at the samples the input can influence (the run warns about $r(0) \ne y(0)$
# unless told not to).

# %%
import ilc

N = paper.N_SAMPLES
plant = ilc.LinearPlant(paper.A, paper.B, paper.C, paper.DT_S, N)
reference = np.ones((N, 2))
u0 = np.ones((N, 2))
print(plant.n_samples, "samples,", plant.n_inputs, "inputs,", plant.n_outputs, "outputs")

# %% [markdown]
# `ilc.analyze` gives, on the lifted model, the spectral radius of the trial-to-trial error
# map (< 1: converges), its 2-norm (< 1: monotonic) and the number of trials to the tolerance
# by iterating that map, before any trial is run. Then `ilc.run` runs the trials.

# %%
laws = {
    "D-type, L = 0.1 (Arimoto)": ilc.DType(0.1, derivative="backward", lead=1),
    "norm-optimal": ilc.NormOptimal(q=1.0, r=1e-6),
    "model inverse": ilc.ModelInverse(beta=1.0),
}
max_trials = 30 if FAST else 200
runs = {}
for name, law in laws.items():
    analysis = ilc.analyze(plant, law, reference, tol=paper.TOL, max_trials=10_000)
    result = ilc.run(
        plant, reference, law, u0=u0, max_trials=max_trials, warn_initial=False, stop="max"
    )
    runs[name] = result
    print(
        f"{name:26s} predicted: rho = {analysis.spectral_radius:.5f}, "
        f"||map|| = {analysis.monotonic_norm:.4f}, trials = {analysis.predicted_trials}"
    )
    print(
        f"{'':26s} measured: {result.status} after {result.n_trials} trials, "
        f"max |e| = {result.max_error[-1]:.3g} rad"
    )

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
for name, result in runs.items():
    trials = np.arange(1, result.n_trials + 1)
    ax.semilogy(trials, result.max_error, marker="o", ms=3, label=name)
ax.axhline(paper.TOL, color="k", ls="--", lw=1, label="stop rule")
ax.set(xlabel="trial", ylabel="max |e| [rad]", title="eq. 8: error per trial")
ax.legend()
fig.tight_layout()

# %% [markdown]
# The paper's Fig. 3, for the law that does converge in a handful of trials: each link's
# output over the trials, against the step reference.

# %%
best = runs["norm-optimal"]
t = np.arange(N) * paper.DT_S
fig, axes = plt.subplots(1, 2, figsize=(10, 3.5), sharey=True)
for j, ax in enumerate(axes):
    for k in range(best.n_trials):
        ax.plot(t, best.y[k, :, j], lw=1, label=f"trial {k + 1}")
    ax.plot(t, reference[:, j], "k--", lw=1.5, label="reference")
    ax.set(xlabel="t [s]", title=f"link {j + 1}")
axes[0].set_ylabel("theta [rad]")
axes[1].legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "fig3_norm_optimal.png", dpi=100)
