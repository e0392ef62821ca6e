r"""The adaptive model-based law's step on the identified arm's *predicted* error:
:func:`predicted_update`.

With measurement noise :math:`n_k` (fresh every trial) the plain norm-optimal step
:math:`\Delta u = S e_k` puts :math:`S n_k` into the next input, and the next trial's true
error carries its image :math:`G S n_k`: on the UR5 of ``docs/identification.md`` with
:math:`\sigma = 10^{-4}` rad both the fixed and the adaptive law stall there, at about
:math:`5 \cdot 10^{-5}` rad true RMS. Once the arm is identified, the law need not take its
error from the noisy measurement: the identified arm, simulated noise-free with the plant's PD
loop (its *twin*), predicts the error of any input, and only what it does not explain, the
residual, is taken from the trials, averaged over all of them and low-passed:

.. math::

    d_i = \hat y_i - y_i, \qquad
    \bar d_k = \frac1k \sum_{i \le k} F[d_i], \qquad
    \hat e_k(u) = r - \hat y(u) + \bar d_k,

with :math:`\hat y(u)` the twin's outputs for input :math:`u` (:math:`\hat y_i` for the input
of trial :math:`i`) and :math:`F` the zero-phase low-pass of the identification
(:mod:`twolink_pin.identification.signals`; noise is white, an unmodelled effect smooth). The
next input is then found by ``iterations`` Gauss-Newton steps *on the twin* from :math:`u_k`,
each the norm-optimal step on the twin's linearisation along its own trajectory:

.. math::

    u^{(0)} = u_k, \qquad u^{(j+1)} = u^{(j)} + \gamma\,(G_j^\top Q G_j + R)^{-1} G_j^\top Q\,
    \hat e_k(u^{(j)}), \qquad u_{k+1} = u^{(\text{iterations})}.

The noise reaches the input only through the estimates and :math:`\bar d_k` (averaged over the
trials and band-limited), and the inner steps settle the twin's nonlinearity, so after one
trial the input is already the identified arm's (near) inverse. A twin rollout that diverges
ends the inner steps at the last good input.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError


def twin_plant(arm: Any, plant: Any, lag: Any = None, delay: int = 0) -> Any:
    """A noise-free :class:`~twolink_pin.ArmPlant` of ``arm`` with ``plant``'s grid, start,
    PD loop, reference, torque limit and RK4 sub-steps: what the law knows of the plant. The
    true arm's effects (friction, lag, ...: ``plant.options.effects``) are the plant's, not
    the model's; the twin has only the actuator ``lag`` [s] and ``delay`` [samples] the law
    assumes.

    Raises:
        InputError: a plant with feedback but no reference to close it on.
    """
    from twolink_pin.learning.arm_plant import ArmPlant
    from twolink_pin.sim.effects import ActuatorLag, Effects
    from twolink_pin.sim.options import RolloutOptions

    feedback = getattr(plant, "feedback", None)
    reference = getattr(plant, "reference", None)
    if feedback is not None and reference is None:
        raise InputError(
            "plant: the adaptive law's predicted error needs the plant's PD reference "
            "(.reference); use adapt_options={'error': 'measured'}",
            "plant",
        )
    given = getattr(plant, "options", None)
    effects = None
    if lag is not None or delay:
        effects = Effects(lag=None if lag is None else ActuatorLag(lag), delay=int(delay))
    options = RolloutOptions(
        torque_limit=getattr(given, "torque_limit", None),
        substeps=int(getattr(given, "substeps", 1)),
        effects=effects,
    )
    return ArmPlant(
        arm, float(plant.dt), int(plant.n_samples), q0=plant.q0,
        v0=getattr(plant, "v0", None), feedback=feedback, reference=reference, options=options,
    )  # fmt: skip


def mean_residual(
    twin: Any, inputs: list[FloatArray], outputs: list[FloatArray], mask: FloatArray,
    cutoff: float | None,
) -> FloatArray:  # fmt: skip
    """:math:`\\bar d` ``(N, ny)``: the mean over the trials of the low-passed ``twin outputs -
    measured outputs`` for the same input (zero on the samples ``mask`` leaves out)."""
    from scipy.signal import butter, sosfiltfilt

    sos = None if cutoff is None else butter(4, cutoff, fs=1.0 / twin.dt, output="sos")
    total = np.zeros(mask.shape)
    count = 0
    for u, y in zip(inputs, outputs, strict=True):
        d = twin.simulate(u) - y
        if not np.all(np.isfinite(d)):
            continue
        total += d if sos is None else sosfiltfilt(sos, d, axis=0)
        count += 1
    return np.asarray(total / max(count, 1) * mask)


def predicted_update(
    law: Any, u: FloatArray, trial: Any, linearize: Callable[..., Any],
    norm_optimal_step: Callable[..., FloatArray],
) -> FloatArray | None:  # fmt: skip
    """The next input of an adaptive :class:`~twolink_pin.learning.model_based.ModelBasedILC`
    whose :attr:`adaptive` has observed ``trial`` (see the module docstring); ``None`` when
    the twin diverges on ``u`` itself (then the law takes the measured error's step).

    Args:
        law: the law (its weights, method, step factor, reference and mask).
        u: the input of ``trial`` ``(N, nu)`` [N m].
        trial: the :class:`ilc.Trial` just run.
        linearize: ``linearize(arm, plant)``, the LTV model along the plant's last trial
            (:func:`~twolink_pin.learning.model_based.trial_ltv`).
        norm_optimal_step: ``(ltv, e, q_weight, r_weight, mask=, method=)`` -> the input change
            (:func:`~twolink_pin.learning.model_based.ltv_norm_optimal_step`).
    """
    adaptive = law.adaptive
    twin = twin_plant(adaptive.arm, trial.plant, law.lag, law.delay)
    n = int(law.n_samples)
    outputs = [t.q[:n] for t in adaptive.trials]
    residual = mean_residual(twin, adaptive.inputs, outputs, law.mask, adaptive.residual_cutoff)
    u_next = np.array(u, dtype=float)
    y = twin.simulate(u_next)  # last, so that the twin's last trial is u's
    if not np.all(np.isfinite(y)):
        return None
    adaptive.note_residual(residual)
    for j in range(adaptive.iterations):
        ltv = linearize(adaptive.arm, twin)  # along the twin's last rollout (u_next's)
        law.last_model = ltv
        du = norm_optimal_step(
            ltv, law.reference - y + residual, law.q_weight, law.r_weight, mask=law.mask,
            method=law.method,
        )  # fmt: skip
        u_next = u_next + law.step * du
        if j + 1 < adaptive.iterations:
            y = twin.simulate(u_next)
            if not np.all(np.isfinite(y)):  # the twin cannot refine this step further
                break
    return u_next
