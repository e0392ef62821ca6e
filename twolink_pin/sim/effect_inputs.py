"""The :class:`~twolink_pin.sim.effects.Effects` of a rollout as kernel inputs.

:func:`fill_joint_table` writes the per-joint columns (:mod:`._kernels.inputs`), :func:`flags`
the settings' bit mask, :func:`repeating_load` the load every trial sees and
:func:`draw_trial` one trial's random parts; :func:`measured_positions` is the encoder of
the outputs (the kernels' formula). Checks that need the arm, the sample time or the feedback
mode run here, when a rollout is set up.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError, TwoLinkWarning
from twolink_pin.model.joint_units import linear_joints
from twolink_pin.sim._kernels.inputs import (
    DTAU_MAX,
    E_DAMPING,
    E_INV_INERTIA,
    E_STIFFNESS,
    F_COULOMB,
    F_INV_VEPS,
    F_INV_VS,
    F_STRIBECK,
    F_VISCOUS,
    FX_ELASTIC,
    FX_FRICTION,
    FX_LAG,
    FX_QUANTIZE,
    FX_RATE,
    LAG_RATE,
    Q_STEP,
    TAU_HI,
    TAU_LO,
)
from twolink_pin.sim.effects import Effects, LoadDisturbance, per_joint

#: RK4's stability bound on h |lambda| for a real negative eigenvalue (2.785), with a margin
RK4_STIFF = 2.5


class StiffFrictionWarning(TwoLinkWarning):
    """The friction's smoothing is too sharp for the RK4 step (raise substeps or smoothing)."""


def _prismatic(model: Any) -> FloatArray:
    """``(nv,)``: 1 on the velocities of prismatic (translation) joints, else 0."""
    return linear_joints(model).astype(float)


def fill_joint_table(
    joints: FloatArray, effects: Effects | None, model: Any, dt: float, substeps: int
) -> None:
    """Write the effect columns of ``joints`` ``(B, nv, JOINT_FIELDS)`` in place.

    Raises:
        InputError: a per-joint value not of ``nv`` joints, a lag shorter than the RK4 step,
            or quantization on a model with ``nq != nv``.
    """
    nv = int(model.nv)
    joints[:, :, DTAU_MAX] = np.inf
    if effects is None:
        return
    h = dt / substeps
    if effects.friction is not None:
        cols = effects.friction.columns(nv)
        names = (F_COULOMB, F_STRIBECK, F_INV_VS, F_INV_VEPS, F_VISCOUS)
        for c, col in zip(names, cols, strict=True):
            joints[:, :, c] = col
    if effects.lag is not None:
        ta = per_joint("lag.time_constant", effects.lag.time_constant, nv)
        if np.any((ta > 0) & (ta < h)):
            raise InputError(
                f"lag.time_constant: expected 0 or >= the RK4 step h = dt / substeps = {h:g} s "
                f"(RK4 integrates the lag), got {ta}; raise substeps",
                "lag.time_constant",
            )
        joints[:, :, LAG_RATE] = np.where(ta > 0, 1.0 / np.where(ta > 0, ta, 1.0), 0.0)
    if effects.quantization is not None:
        if model.nq != model.nv:
            raise InputError(
                f"quantization: needs a model with nq == nv (1-DoF joints), got nq = {model.nq}, "
                f"nv = {model.nv}",
                "quantization",
            )
        counts = per_joint("quantization.counts", effects.quantization.counts, nv, positive=True)
        counts = counts.copy()
        counts[counts == np.inf] = 0.0  # not quantized
        per_rev = np.where(_prismatic(model) > 0, 1.0, 2.0 * np.pi)
        joints[:, :, Q_STEP] = np.where(counts > 0, per_rev / np.where(counts > 0, counts, 1), 0)
    if effects.elasticity is not None:
        _fill_elasticity(joints, effects, model)
    if effects.torque_rate is not None:
        rate = per_joint("torque_rate.rate", effects.torque_rate.rate, nv, positive=True, inf=True)
        joints[:, :, DTAU_MAX] = rate * dt


def _fill_elasticity(joints: FloatArray, effects: Effects, model: Any) -> None:
    el = effects.elasticity
    assert el is not None
    nv = int(model.nv)
    if model.nq != nv:
        raise InputError(
            f"elasticity: needs a model with nq == nv (1-DoF joints), got nq = {model.nq}, "
            f"nv = {nv}",
            "elasticity",
        )
    joints[:, :, E_STIFFNESS] = per_joint("elasticity.stiffness", el.stiffness, nv, positive=True)
    joints[:, :, E_DAMPING] = per_joint("elasticity.damping", el.damping, nv)
    inertia = per_joint("elasticity.motor_inertia", el.motor_inertia, nv, positive=True)
    joints[:, :, E_INV_INERTIA] = 1.0 / inertia


def motor_start(
    effects: Effects | None, models: list[Any], q0: FloatArray, joints: FloatArray
) -> FloatArray:
    """The motors' initial positions ``(B, nv)`` [rad]: the spring holds the arm at rest,
    :math:`\theta_0 = q_0 + K^{-1} G(q_0)`; ``(0, 0)`` without elastic joints."""
    if effects is None or effects.elasticity is None:
        return np.empty((0, 0))
    import pinocchio as pin

    out = np.empty((q0.shape[0], joints.shape[1]))
    datas = [m.createData() for m in models]
    for i in range(q0.shape[0]):
        j = i if len(models) > 1 else 0
        gravity = pin.computeGeneralizedGravity(models[j], datas[j], q0[i])
        out[i] = q0[i] + gravity / joints[i, :, E_STIFFNESS]
    return out


def flags(effects: Effects | None) -> int:
    """The kernels' bit mask of the per-joint effects that are on."""
    if effects is None:
        return 0
    out = FX_FRICTION if effects.friction is not None else 0
    out |= FX_LAG if effects.lag is not None else 0
    out |= FX_QUANTIZE if effects.quantization is not None else 0
    out |= FX_ELASTIC if effects.elasticity is not None else 0
    return out | (FX_RATE if effects.torque_rate is not None else 0)


def check_feedback_mode(effects: Effects | None, continuous: bool) -> None:
    """Delay and rate limit act on sampled commands: refuse them with continuous feedback."""
    if effects is None or not continuous:
        return
    for name, on in (("delay", effects.delay > 0), ("torque_rate", effects.torque_rate)):
        if on:
            raise InputError(
                f"{name}: acts on the sampled command; use PDFeedback(mode='sampled') (or no "
                "feedback) with it, not mode='continuous'",
                name,
            )


def warn_stiff_friction(effects: Effects | None, model: Any, q0: FloatArray, h: float) -> None:
    """Warn when ``h F_s / (v_eps lambda_min(M(q0)))`` passes RK4's stability bound."""
    if effects is None or effects.friction is None:
        return
    import pinocchio as pin

    fc, dfs, _, inv_eps, fv = effects.friction.columns(int(model.nv))
    slope = float(np.max((fc + dfs) * inv_eps + fv))
    if slope == 0.0:
        return
    mass = pin.crba(model, model.createData(), q0)
    mass = np.triu(mass) + np.triu(mass, 1).T
    smallest = float(np.min(np.linalg.eigvalsh(mass + np.diag(model.armature))))
    if h * slope / smallest > RK4_STIFF:
        warnings.warn(
            f"friction: the smoothing makes the friction stiff for RK4 (h * F_s / v_eps / "
            f"lambda_min(M) = {h * slope / smallest:.3g} > {RK4_STIFF}, h = {h:g} s); raise "
            "substeps or friction.smoothing",
            StiffFrictionWarning,
            stacklevel=5,
        )


def torque_before(
    effects: Effects | None, models: list[Any], q0: FloatArray, joints: FloatArray
) -> FloatArray:
    """The actuator's torque before each trial ``(B, nv)`` [N m]: what holds the arm at rest.

    The gravity torque :math:`G(q_0)` of each trial's start (clipped to the torque limit),
    where the delay buffer and the lag start and the first rate-limited step counts from; it
    does not depend on the trial's input, so an LTV model of input changes starts from zero.
    Zeros when no delay, lag or rate limit is on (nothing reads it then).
    """
    import pinocchio as pin

    b, nv = q0.shape[0], joints.shape[1]
    out = np.zeros((b, nv))
    if effects is None or not (effects.delay or effects.lag or effects.torque_rate):
        return out
    datas = [m.createData() for m in models]
    for i in range(b):
        j = i if len(models) > 1 else 0
        out[i] = pin.computeGeneralizedGravity(models[j], datas[j], q0[i])
    return np.minimum(np.maximum(out, joints[:, :, TAU_LO]), joints[:, :, TAU_HI])


def repeating_load(load: LoadDisturbance | None, n: int, nv: int, dt: float) -> FloatArray:
    """The repeating load ``P_k + A sin(2 pi f t_k + phi)``, ``(N, nv)`` [N m]."""
    out = np.zeros((n, nv))
    if load is None:
        return out
    if load.profile is not None:
        prof = np.asarray(load.profile, dtype=float)
        if prof.shape not in ((n, nv), (nv,), ()):
            raise InputError(
                f"load.profile: expected shape ({n}, {nv}), ({nv},) or (), got {prof.shape}",
                "load.profile",
            )
        out += prof
    amp = per_joint("load.amplitude", load.amplitude, nv)
    freq = per_joint("load.frequency", load.frequency, nv)
    phase = np.broadcast_to(np.asarray(load.phase, dtype=float), (nv,))
    if np.any(amp):
        t = (np.arange(n) * dt)[:, None]
        out += amp * np.sin(2.0 * np.pi * freq * t + phase)
    return out


def draw_trial(
    effects: Effects, rng: np.random.Generator, n: int, nv: int, dt: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """One trial's random parts ``(dq0 (nv,), dv0 (nv,), eta (N, nv))``, drawn from ``rng``."""
    dq0, dv0, eta = np.zeros(nv), np.zeros(nv), np.zeros((n, nv))
    spread = effects.initial_state
    if spread is not None:
        dq0 = rng.standard_normal(nv) * per_joint("initial_state.q_sigma", spread.q_sigma, nv)
        dv0 = rng.standard_normal(nv) * per_joint("initial_state.v_sigma", spread.v_sigma, nv)
    load = effects.load
    if load is not None:
        from scipy.signal import lfilter

        sigma = per_joint("load.sigma", load.sigma, nv)
        xi = rng.standard_normal((n, nv))
        a = float(np.exp(-dt / load.correlation_time)) if load.correlation_time > 0 else 0.0
        xi[1:] *= np.sqrt(1.0 - a * a)
        eta = lfilter([1.0], [1.0, -a], xi, axis=0) * sigma
    return dq0, dv0, eta


def measured_positions(q: FloatArray, noise_q: FloatArray, step: FloatArray) -> FloatArray:
    """``q + n_q``, quantized per joint where ``step > 0`` (the kernels' encoder)."""
    out = q + noise_q
    for j in np.nonzero(step > 0.0)[0]:
        out[..., j] = step[j] * np.floor((q[..., j] + noise_q[..., j]) / step[j] + 0.5)
    return out
