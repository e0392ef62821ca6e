r"""Identify an arm's unknown parameters from its own trials: :func:`identify`.

.. math::

    F[\tau] - \tau_{model} = A(\phi - \phi_0) \;\to\; \hat\beta \text{ (base parameters)}
    \;\to\; \hat\phi \text{ (consistent, with the prior)} \;\to\; \text{the identified arm}

The torque equations are written on low-passed signals
(:mod:`~twolink_pin.identification.signals`), linear in the selected unknowns
(:mod:`~twolink_pin.identification.regressor`); their identifiable combinations come from the
regressor's structural rank (:mod:`~twolink_pin.identification.base_parameters`); the motion's
excitation of those is checked (:mod:`~twolink_pin.identification.excitation`) before they are
estimated (:mod:`~twolink_pin.identification.base_fit`), and the physically consistent
parameters fitted (:mod:`~twolink_pin.identification.consistent`). The energy formulation
(:mod:`~twolink_pin.identification.energy`) replaces the first step on clean data.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import IdentificationWarning, InputError
from twolink_pin.identification import _arm_update, energy, regressor, signals
from twolink_pin.identification.base_fit import fit_base
from twolink_pin.identification.base_parameters import base_parameters
from twolink_pin.identification.consistent import fit_consistent
from twolink_pin.identification.excitation import DEFAULT_THRESHOLD
from twolink_pin.identification.result import Identification
from twolink_pin.identification.trials import as_trials, scalar
from twolink_pin.identification.unknowns import Layout, parse

#: equations per base parameter below which the trials are too short
MIN_ROWS_PER_PARAMETER = 2


def identify(
    model_arm: Any,
    trials: Any,
    parameters: str | Sequence[str] = "links",
    *,
    prior_weight: float = 1.0,
    cutoff: float | Literal["auto"] | None = "auto",
    decimation: int | Literal["auto"] = "auto",
    threshold: float = DEFAULT_THRESHOLD,
    formulation: Literal["torque", "energy"] = "torque",
) -> Identification:
    r"""Identify the unknown ``parameters`` of ``model_arm`` from ``trials``.

    Args:
        model_arm: the :class:`~twolink_pin.Arm` as modelled: it supplies everything not
            selected as unknown, and the prior of what is.
        trials: a :class:`~twolink_pin.identification.TrialData`, a ``SimResult`` (its
            measured positions and applied torque), or a sequence of them.
        parameters: what is unknown (:mod:`~twolink_pin.identification.unknowns`):
            ``"payload@<frame>"``, ``"links"``, ``"links:<a>,<b>"``, ``"friction"``,
            ``"viscous"``, ``"coulomb"``, ``"armature"``, ``"all"``, or a sequence of them.
        prior_weight: weight :math:`\lambda \ge 0` of the prior: its standard deviation is
            the parameter's scale over :math:`\sqrt\lambda` (scales: the model's mean link
            mass ``m`` and mean joint spacing ``l``: ``m``, ``m l``, ``m l^2`` for mass, first
            and second moments; ``m l^2 / 1 s`` viscous, ``m g l`` Coulomb, ``m l^2``
            armature).
        cutoff: low-pass cutoff [Hz]; ``"auto"``: ``min(3, 0.1 / dt)`` for the torque
            formulation, none for the energy one; ``None``: no filter (exact signals, e.g.
            with given accelerations).
        decimation: keep every k-th point after filtering (the energy formulation: samples
            per window); ``"auto"``: about four points per cutoff period (1 unfiltered).
        threshold: relative singular value below which a direction counts as not excited,
            in ``(0, 1)``.
        formulation: ``"torque"`` (the filtered torque equation, for measured data) or
            ``"energy"`` (the power balance over windows: exact on noise-free held-torque
            data, biased by position noise under feedback; :mod:`~twolink_pin.
            identification.energy`).

    Returns:
        The :class:`~twolink_pin.identification.Identification`.

    Raises:
        InputError: a bad argument, named (shapes, NaN, an unknown word or link, too few
            samples for the unknowns, a cutoff at or above Nyquist).
        FrameNotFound: an unknown payload frame.

    Warns:
        IdentificationWarning: the motion hardly excites some base parameter directions;
            the message names them (along them the estimates lean on the prior).
    """
    arm = _check_arm(model_arm)
    data = as_trials(trials, arm.nv)
    layout = parse(parameters, arm)
    weight = scalar("prior_weight", prior_weight)
    thr = scalar("threshold", threshold, strict=True)
    if thr >= 1.0:
        raise InputError(f"threshold: expected a value in (0, 1), got {thr:g}", "threshold")
    if formulation not in ("torque", "energy"):
        raise InputError(
            f"formulation: expected 'torque' or 'energy', got {formulation!r}", "formulation"
        )
    energy_form = formulation == "energy"
    auto = None if energy_form and cutoff == "auto" else cutoff
    cutoffs = [_cutoff(auto, t.dt) for t in data]
    decims = [_decimation(decimation, c, t.dt) for c, t in zip(cutoffs, data, strict=True)]
    n_random = 2 * math.ceil(layout.n / arm.nv) + 20
    base = base_parameters(regressor.random_columns(arm, layout, n_random), layout.names)
    if energy_form:
        for t, c in zip(data, cutoffs, strict=True):
            signals.check_cutoff(c, t)
        eq = energy.energy_equations(arm, layout, data, cutoffs, decims[0])
        lag = 2  # adjacent windows share an end
    else:
        per_trial = list(zip(data, cutoffs, decims, strict=True))
        eq = regressor.equations(arm, layout, [signals.prepare(t, c, d) for t, c, d in per_trial])
        lag = max(signals.correlation_lag(c, t.dt, d) for t, c, d in per_trial)
    n_rows = eq.a.shape[0]
    if n_rows < MIN_ROWS_PER_PARAMETER * max(base.n, 1):
        raise InputError(
            f"trials: too few samples: {n_rows} equations after filtering and trimming "
            f"for {base.n} base parameters (need at least {MIN_ROWS_PER_PARAMETER} per "
            "parameter); record longer trials or more of them",
            "trials",
        )
    ind = list(base.independent)
    beta0 = base.matrix @ layout.prior
    scale = _scales(arm, layout)
    prior_cov = None if weight == 0 else (base.matrix * (scale**2 / weight)) @ base.matrix.T
    fit = fit_base(eq.a[:, ind], eq.b, eq.n_points, beta0, prior_cov, base.names, thr, lag)
    if fit.excitation.unexcited:
        warnings.warn(
            f"the trials hardly excite these base parameter directions (relative singular "
            f"value below threshold = {thr:g}); along them the estimates lean on the prior: "
            + "; ".join(fit.excitation.unexcited),
            IdentificationWarning,
            stacklevel=2,
        )
    cons = fit_consistent(
        fit.precision_root, fit.beta, base.matrix, layout.n_inertial, layout.prior, scale,
        weight,
    )  # fmt: skip
    nv = 1 if energy_form else arm.nv
    rms = _rms(eq.b - eq.a @ cons.phi, nv)
    rms_prior = _rms(eq.b - eq.a @ layout.prior, nv)
    return Identification(
        arm=_arm_update.identified_arm(arm, layout, cons.phi), names=layout.names,
        estimates=cons.phi, standard_errors=cons.standard_errors, prior=layout.prior.copy(),
        covariance=cons.covariance, base=base, base_estimates=fit.beta,
        base_standard_errors=fit.standard_errors, base_identified=fit.identified,
        excitation=fit.excitation, unidentifiable=base.unidentifiable + fit.excitation.unexcited,
        residual_rms=rms, residual_rms_prior=rms_prior, residual_sigma=fit.sigma,
        n_points=eq.n_points, cutoff=tuple(cutoffs),
        decimation=tuple(decims), success=cons.success, message=cons.message,
    )  # fmt: skip


def _check_arm(arm: Any) -> Any:
    if not all(hasattr(arm, name) for name in ("model", "data", "damping", "frame_id")):
        raise InputError(
            f"model_arm: expected a twolink_pin.Arm, got {type(arm).__name__}", "model_arm"
        )
    return arm


def _cutoff(cutoff: Any, dt: float) -> float | None:
    if cutoff is None:
        return None
    if isinstance(cutoff, str):
        if cutoff != "auto":
            raise InputError(
                f"cutoff: expected a frequency [Hz], 'auto' or None, got {cutoff!r}", "cutoff"
            )
        return signals.default_cutoff(dt)
    return scalar("cutoff", cutoff, strict=True)


def _decimation(decimation: Any, cutoff: float | None, dt: float) -> int:
    if isinstance(decimation, str) and decimation == "auto":
        return signals.default_decimation(cutoff, dt)
    if (
        isinstance(decimation, bool)
        or not isinstance(decimation, (int, np.integer))
        or decimation < 1
    ):
        raise InputError(
            f"decimation: expected an integer >= 1 or 'auto', got {decimation!r}", "decimation"
        )
    return int(decimation)


def _scales(arm: Any, layout: Layout) -> FloatArray:
    """Per-unknown scales of the prior (see :func:`identify`'s ``prior_weight``)."""
    model = arm.model
    masses = [model.inertias[j].mass for j in range(1, model.njoints)]
    m = float(np.mean([x for x in masses if x > 0])) if any(x > 0 for x in masses) else 1.0
    length = _length_scale(arm)
    g = arm.gravity_constant if arm.gravity_constant > 0 else 9.81
    body = np.array([m] + [m * length] * 3 + [m * length**2] * 6)
    per_kind = {"viscous": m * length**2, "coulomb": m * g * length, "armature": m * length**2}
    parts = [body for _ in layout.inertial]
    parts += [np.full(arm.nv, per_kind[k]) for k in layout.joint_kinds]
    return np.concatenate([*parts, np.zeros(0)])


def _length_scale(arm: Any) -> float:
    """Mean distance between successive joints [m] (0.1 m if all coincide)."""
    model = arm.model
    spacing = [
        np.linalg.norm(model.jointPlacements[j].translation) for j in range(1, model.njoints)
    ]
    spacing = [x for x in spacing if x > 1e-6]
    return float(np.mean(spacing)) if spacing else 0.1


def _rms(residual: FloatArray, nv: int) -> FloatArray:
    r = residual.reshape(-1, nv)
    return np.asarray(np.sqrt(np.mean(r**2, axis=0)))
