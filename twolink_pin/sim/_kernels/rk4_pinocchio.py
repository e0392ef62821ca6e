"""The reference rollout: a Python RK4 loop over ``pin.aba`` (``method="pinocchio"``).

Same algorithm, same order of floating-point operations and same divergence rule as the compiled
kernel (:mod:`.rk4_numba`, whose docstring defines them), on the same packed inputs
(:mod:`.inputs`). The two differ by rounding in each step; the tests hold whole rollouts equal
to 1e-12 where the motion is stable (feedback or damping: a full 8 s trial at 1 ms under the
default PD loop), not for chaotic open-loop swings, where the rounding differences grow (about
3e-9 after 8000 steps).
It is also the fallback for models the kernel does not take. For models with ``nq != nv``
(continuous joints stored as cos/sin) positions are advanced with ``pin.integrate`` and position
errors taken with ``pin.difference`` (RK4 on the Lie group in the usual "frozen base point"
form); for ``nq == nv`` that is plain addition, as in the kernel.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from twolink_pin._validation import FloatArray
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
    FB_CONTINUOUS,
    FX_ELASTIC,
    FX_FRICTION,
    FX_LAG,
    FX_QUANTIZE,
    FX_RATE,
    KD,
    KP,
    LAG_RATE,
    Q_STEP,
    TAU_HI,
    TAU_LO,
)


def _command(
    u: FloatArray, kp: FloatArray, kd: FloatArray, dq: FloatArray, dv: FloatArray,
    lo: FloatArray, hi: FloatArray,
) -> FloatArray:  # fmt: skip
    """``clip(u + kp dq + kd dv, lo, hi)`` in the kernel's operation order."""
    return np.minimum(np.maximum(u + kp * dq + kd * dv, lo), hi)


def rollout(
    model: Any, damping: FloatArray, inputs: Any, settings: Any, outputs: Any, b: int
) -> int:
    """Trial ``b`` of ``inputs`` into row ``b`` of ``outputs``: ``q`` (N+1, nq), ``v``, ``tau``.

    Arguments as :func:`twolink_pin.sim._kernels.rk4_numba.rollout`, the packed model replaced
    by ``model`` (a ``pin.Model``) and ``damping``, its ``(nv,)`` viscous damping.

    Returns:
        -1 if the rollout stayed valid, else the index of the first invalid sample.
    """
    u, qref, vref = inputs.u[b], inputs.q_ref[b], inputs.v_ref[b]
    table = inputs.joints[b]
    kp, kd, lo, hi = (table[:, c].copy() for c in (KP, KD, TAU_LO, TAU_HI))
    fc, dfs, inv_vs, inv_eps, fv = (
        table[:, c].copy() for c in (F_COULOMB, F_STRIBECK, F_INV_VS, F_INV_VEPS, F_VISCOUS)
    )
    lag_rate, step, dtau = table[:, LAG_RATE].copy(), table[:, Q_STEP], table[:, DTAU_MAX]
    stiff, gear_damping, inv_b = (
        table[:, c].copy() for c in (E_STIFFNESS, E_DAMPING, E_INV_INERTIA)
    )
    w, noise_q, noise_v = inputs.w[b], inputs.noise_q[b], inputs.noise_v[b]
    q_out, v_out, tau_out = outputs.q[b], outputs.v[b], outputs.tau[b]
    n_samples = u.shape[0]
    hist = outputs.tau_cmd[b] if outputs.tau_cmd.shape[0] > b else np.empty((n_samples, model.nv))
    data = model.createData()
    euclidean = model.nq == model.nv
    substeps, max_speed = settings.substeps, settings.max_speed
    h = settings.dt / substeps
    continuous = settings.feedback == FB_CONTINUOUS
    friction = (settings.effects & FX_FRICTION) != 0
    lag = (settings.effects & FX_LAG) != 0
    rate = (settings.effects & FX_RATE) != 0
    quantized = np.nonzero(step > 0.0)[0] if settings.effects & FX_QUANTIZE else None
    lagged = lag_rate > 0.0
    delay = settings.delay
    elastic = (settings.effects & FX_ELASTIC) != 0
    per_stage = continuous or friction or lag or elastic

    def add(q: FloatArray, dq: FloatArray) -> FloatArray:
        return q + dq if euclidean else pin.integrate(model, q, dq)

    def error(qs: FloatArray, k: int) -> FloatArray:  # r_k - q~, in the tangent space
        if not euclidean:
            return pin.difference(model, pin.integrate(model, qs, noise_q[k]), qref[k])
        e = qref[k] - qs - noise_q[k]
        if quantized is not None:  # the encoder: q~ = step floor((q + n) / step + 1/2)
            j = quantized
            e[j] = qref[k][j] - step[j] * np.floor((qs[j] + noise_q[k][j]) / step[j] + 0.5)
        return e

    def friction_torque(vs: FloatArray) -> FloatArray:
        x = vs * inv_vs
        return np.asarray(-(fc + dfs * np.exp(-(x * x))) * np.tanh(vs * inv_eps) - fv * vs)

    def accel(qs: FloatArray, vs: FloatArray, tau: FloatArray) -> FloatArray:
        return np.asarray(pin.aba(model, data, qs, vs, tau - damping * vs))

    with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is the status, not a warning
        q, v = inputs.q0[b].copy(), inputs.v0[b].copy()
        tau0 = inputs.tau0[b]  # the actuator's torque before the trial
        ta = tau0.copy()  # the lag's state: applied torque
        th = inputs.theta0[b].copy() if elastic else q  # the motor (the link when rigid)
        om = inputs.v0[b].copy() if elastic else v
        q_out[0], v_out[0] = q, v
        if elastic:
            qm_out, vm_out = outputs.q_motor[b], outputs.v_motor[b]
            qm_out[0], vm_out[0] = th, om
        for k in range(n_samples):
            pq, pv = (th, om) if elastic else (q, v)  # what the encoders and PD loop see
            tau = _command(u[k], kp, kd, error(pq, k), vref[k] - pv - noise_v[k], lo, hi)
            if rate:
                prev = hist[k - 1] if k > 0 else tau0
                tau = np.minimum(np.maximum(tau, prev - dtau), prev + dtau)
            hist[k] = tau
            src = hist[k - delay] if k >= delay else tau0  # a view: hist[k] stays as is
            if lag:
                ta = np.where(lagged, ta, src)
                tau_out[k] = ta
            else:
                tau_out[k] = src
            tau_w = src + w[k]
            for _ in range(substeps):
                kv: list[FloatArray] = []
                ka: list[FloatArray] = []
                kt: list[FloatArray] = []
                kth: list[FloatArray] = []  # motor velocities and accelerations (elastic)
                kom: list[FloatArray] = []
                for s in range(4):
                    c = 0.5 * h if s < 3 else h
                    qs = q if s == 0 else add(q, c * kv[-1])
                    vs = v if s == 0 else v + c * ka[-1]
                    ths = th if s == 0 or not elastic else th + c * kth[-1]
                    oms = om if s == 0 or not elastic else om + c * kom[-1]
                    if per_stage:
                        if continuous:
                            ps, pw = (ths, oms) if elastic else (qs, vs)
                            src = _command(
                                u[k], kp, kd, error(ps, k), vref[k] - pw - noise_v[k], lo, hi
                            )
                        applied = src
                        if lag:
                            applied = np.where(lagged, ta if s == 0 else ta + c * kt[-1], src)
                            kt.append(np.where(lagged, (src - applied) * lag_rate, 0.0))
                        if elastic:
                            spring = stiff * (ths - qs) + gear_damping * (oms - vs)
                            motor = applied - spring
                            if friction:
                                motor = motor + friction_torque(oms)
                            kth.append(oms)
                            kom.append(motor * inv_b)
                            tau_w = spring + w[k]
                        else:
                            tau_w = applied + w[k]
                            if friction:
                                tau_w = tau_w + friction_torque(vs)
                    kv.append(vs)
                    ka.append(accel(qs, vs, tau_w))
                q = add(q, h / 6.0 * (kv[0] + 2.0 * kv[1] + 2.0 * kv[2] + kv[3]))
                v = v + h / 6.0 * (ka[0] + 2.0 * ka[1] + 2.0 * ka[2] + ka[3])
                if lag:
                    ta = ta + h / 6.0 * (kt[0] + 2.0 * kt[1] + 2.0 * kt[2] + kt[3])
                if elastic:
                    th = th + h / 6.0 * (kth[0] + 2.0 * kth[1] + 2.0 * kth[2] + kth[3])
                    om = om + h / 6.0 * (kom[0] + 2.0 * kom[1] + 2.0 * kom[2] + kom[3])
                if not (
                    np.all(np.isfinite(q))
                    and np.all(np.isfinite(v))
                    and np.all(np.abs(v) <= max_speed)
                    and np.all(np.isfinite(th))
                    and np.all(np.abs(om) <= max_speed)
                ):
                    q_out[k + 1 :] = q_out[k]
                    v_out[k + 1 :] = v_out[k]
                    if elastic:
                        qm_out[k + 1 :] = qm_out[k]
                        vm_out[k + 1 :] = vm_out[k]
                    tau_out[k + 1 :] = 0.0
                    hist[k + 1 :] = 0.0
                    return k + 1
            q_out[k + 1], v_out[k + 1] = q, v
            if elastic:
                qm_out[k + 1], vm_out[k + 1] = th, om
        return -1


def rollout_trials(
    models: list[Any], dampings: list[FloatArray], inputs: Any, settings: Any, outputs: Any
) -> None:
    """:func:`rollout` of every trial ``b``, its status into ``outputs.status[b]``.

    Args:
        models: one ``pin.Model`` for every trial, or one per trial.
        dampings: their ``(nv,)`` viscous dampings.
        inputs: a :class:`~.inputs.KernelInputs` of B trials.
        settings: a :class:`~.inputs.KernelSettings`.
        outputs: a :class:`~.inputs.KernelOutputs` of B trials, written in place.
    """
    for b in range(inputs.u.shape[0]):
        j = b if len(models) > 1 else 0
        outputs.status[b] = rollout(models[j], dampings[j], inputs, settings, outputs, b)
