"""Compiled fixed-step RK4 rollouts (numba): one trial, and the trials of a batch.

Imported lazily by :mod:`twolink_pin.sim.rollout` and :mod:`twolink_pin.sim.batch`; importing
:mod:`twolink_pin` never imports numba. The kernels are compiled on first use and cached on
disk (``cache=True``): the first call on a machine (or after this file changes) pays a compile
of a few seconds, later processes load the cached machine code.

One sample ``k`` (length ``dt``, split into ``substeps`` RK4 steps of ``h = dt / substeps``):

.. math::
    c_k = \\operatorname{rate}\\Big(\\operatorname{clip}\\big(u_k + K_p (r_k - \\tilde q_k) +
    K_d (\\dot r_k - \\tilde v_k),\\ \\tau_{lo}, \\tau_{hi}\\big)\\Big), \\qquad
    \\tau = \\tau_a + w_k + \\tau_f(\\dot q)

with measured state :math:`\\tilde q_k = Q(q_k + n^q_k)` (:math:`Q` the encoder, identity
without quantization), :math:`\\tilde v_k = v_k + n^v_k`, the rate limit
:math:`|c_k - c_{k-1}| \\le r\\,\\Delta t`, and process noise plus load :math:`w_k`. The actuator
gets the command of ``delay`` samples before, :math:`c_{k-d}` (:math:`c_{j<0} = \\tau_0`, the
torque before the trial, also where the rate limit of :math:`c_0` counts from); with a lag its
torque :math:`\\tau_a` is an RK4 state, :math:`\\dot\\tau_a = (c_{k-d} - \\tau_a) / T_a`,
starting at :math:`\\tau_0`; without one :math:`\\tau_a = c_{k-d}`. Friction
:math:`\\tau_f` is evaluated at every RK4 stage on the stage velocity. Effects that are off
(:attr:`~.inputs.KernelSettings.effects`) cost nothing: without friction, lag and continuous
feedback the torque is formed once per sample. In ``sampled`` feedback mode :math:`c_k` is held
over the sample; in ``continuous`` mode the same law is evaluated at every RK4 stage on the stage
state (plus the sample's measurement noise; no delay or rate limit then). The returned torques
of sample ``k`` are the command :math:`c_k` (``tau_cmd``) and the actuator's torque at the
sample's start (``tau``), both without :math:`w_k`.

The inputs come packed (:mod:`.inputs`): per-joint parameters in one table, the per-sample
signals and initial states in :class:`~.inputs.KernelInputs`, the scalars in
:class:`~.inputs.KernelSettings`. The entry point :func:`rollout_trials` releases the GIL
(``nogil``), so rollouts in Python threads run in parallel.

Divergence: after every step the state must be finite with :math:`|v_i| \\le` ``max_speed``. If
it is not, the rollout stops at that sample ``k + 1``; all later samples hold the last valid
state (``q_k``, ``v_k``), later torques are zero, and the kernel returns ``k + 1`` (else -1).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from twolink_pin.sim._kernels.dynamics_numba import forward_dynamics, make_work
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


@njit(cache=True)
def _command(
    u: Any, joints: Any, rq: Any, rv: Any, q: Any, v: Any, nq: Any, nv: Any, quantize: bool,
    out: Any,
) -> None:  # fmt: skip
    """``out = clip(u + kp (rq - q~) + kd (rv - v - nv), lo, hi)``, gains from ``joints``.

    ``q~ = q + nq``, quantized to the encoder step ``joints[:, Q_STEP]`` with ``quantize``.
    """
    for i in range(u.shape[0]):
        e = rq[i] - q[i] - nq[i]
        if quantize:
            step = joints[i, Q_STEP]
            if step > 0.0:
                e = rq[i] - step * math.floor((q[i] + nq[i]) / step + 0.5)
        t = u[i] + joints[i, KP] * e + joints[i, KD] * (rv[i] - v[i] - nv[i])
        out[i] = min(max(t, joints[i, TAU_LO]), joints[i, TAU_HI])


@njit(cache=True)
def _friction(v: float, joints: Any, i: int) -> float:
    """The smooth Coulomb-Stribeck-viscous friction torque of joint ``i`` at velocity ``v``."""
    x = v * joints[i, F_INV_VS]
    level = joints[i, F_COULOMB] + joints[i, F_STRIBECK] * math.exp(-(x * x))
    return -level * math.tanh(v * joints[i, F_INV_VEPS]) - joints[i, F_VISCOUS] * v


@njit(cache=True)
def _rollout_plain(ints: Any, params: Any, inputs: Any, settings: Any, outputs: Any, b: int) -> int:
    """:func:`rollout` without effects: the torque is the command, formed once per sample."""
    u, joints, q_ref, v_ref = inputs.u[b], inputs.joints[b], inputs.q_ref[b], inputs.v_ref[b]
    w, noise_q, noise_v = inputs.w[b], inputs.noise_q[b], inputs.noise_v[b]
    q_out, v_out, tau_out = outputs.q[b], outputs.v[b], outputs.tau[b]
    n_samples, nv = u.shape
    has_cmd = outputs.tau_cmd.shape[0] > b
    work = make_work(ints.shape[0], nv)
    h = settings.dt / settings.substeps
    max_speed = settings.max_speed
    q = inputs.q0[b].copy()
    v = inputs.v0[b].copy()
    qs = np.empty(nv)
    vs = np.empty(nv)
    tau = np.empty(nv)  # command
    tau_w = np.empty(nv)  # command + process noise
    ka = np.empty((4, nv))  # stage accelerations
    kv = np.empty((4, nv))  # stage velocities
    q_out[0] = q
    v_out[0] = v
    for k in range(n_samples):
        _command(u[k], joints, q_ref[k], v_ref[k], q, v, noise_q[k], noise_v[k], False, tau)
        for i in range(nv):
            tau_out[k, i] = tau[i]
            if has_cmd:
                outputs.tau_cmd[b, k, i] = tau[i]
            tau_w[i] = tau[i] + w[k, i]
        for _ in range(settings.substeps):
            for s in range(4):
                c = 0.5 * h if s < 3 else h
                for i in range(nv):
                    if s == 0:
                        qs[i] = q[i]
                        vs[i] = v[i]
                    else:
                        qs[i] = q[i] + c * kv[s - 1, i]
                        vs[i] = v[i] + c * ka[s - 1, i]
                    kv[s, i] = vs[i]
                if settings.feedback == FB_CONTINUOUS:
                    _command(
                        u[k], joints, q_ref[k], v_ref[k], qs, vs, noise_q[k], noise_v[k], False,
                        tau,
                    )  # fmt: skip
                    for i in range(nv):
                        tau_w[i] = tau[i] + w[k, i]
                forward_dynamics(ints, params, qs, vs, tau_w, work, ka[s])
            valid = True
            for i in range(nv):
                q[i] += h / 6.0 * (kv[0, i] + 2.0 * kv[1, i] + 2.0 * kv[2, i] + kv[3, i])
                v[i] += h / 6.0 * (ka[0, i] + 2.0 * ka[1, i] + 2.0 * ka[2, i] + ka[3, i])
                if not (math.isfinite(q[i]) and math.isfinite(v[i]) and abs(v[i]) <= max_speed):
                    valid = False
            if not valid:
                for j in range(k + 1, n_samples + 1):
                    q_out[j] = q_out[k]
                    v_out[j] = v_out[k]
                for j in range(k + 1, n_samples):
                    tau_out[j] = 0.0
                    if has_cmd:
                        outputs.tau_cmd[b, j] = 0.0
                return k + 1
        q_out[k + 1] = q
        v_out[k + 1] = v
    return -1


@njit(cache=True)
def rollout(ints: Any, params: Any, inputs: Any, settings: Any, outputs: Any, b: int) -> int:
    """Trial ``b`` of ``inputs`` (a :class:`~.inputs.KernelInputs`) into row ``b`` of ``outputs``.

    Without effects (``settings.effects == 0`` and no delay) the plain loop runs, with them the
    loop that has them; both follow the module's algorithm.

    Args:
        ints: the packed model's integer table ``(nj, 4)``.
        params: the packed model's float vector of this trial.
        inputs: the :class:`~.inputs.KernelInputs` of the call.
        settings: its :class:`~.inputs.KernelSettings`.
        outputs: its :class:`~.inputs.KernelOutputs` (``status`` is not written here).
        b: the trial.

    Returns:
        -1 if the rollout stayed valid, else the index of the first invalid sample.
    """
    if settings.effects == 0 and settings.delay == 0:
        return _rollout_plain(ints, params, inputs, settings, outputs, b)
    return _rollout_effects(ints, params, inputs, settings, outputs, b)


@njit(cache=True)
def _rollout_effects(
    ints: Any, params: Any, inputs: Any, settings: Any, outputs: Any, b: int
) -> int:
    """:func:`rollout` with effects (friction, lag, delay, quantization, rate limit, elastic
    joints) on.

    With elastic joints the motor positions and velocities (``th``, ``om``) are RK4 states
    beside the link's: the PD loop and the encoders see the motor, the applied torque and the
    friction act on it, and the gear's spring torque drives the link.
    """
    u, joints, q_ref, v_ref = inputs.u[b], inputs.joints[b], inputs.q_ref[b], inputs.v_ref[b]
    w, noise_q, noise_v = inputs.w[b], inputs.noise_q[b], inputs.noise_v[b]
    q_out, v_out, tau_out = outputs.q[b], outputs.v[b], outputs.tau[b]
    n_samples, nv = u.shape
    hist = outputs.tau_cmd[b] if outputs.tau_cmd.shape[0] > b else np.empty((n_samples, nv))
    work = make_work(ints.shape[0], nv)
    h = settings.dt / settings.substeps
    max_speed = settings.max_speed
    continuous = settings.feedback == FB_CONTINUOUS
    friction = (settings.effects & FX_FRICTION) != 0
    lag = (settings.effects & FX_LAG) != 0
    quantize = (settings.effects & FX_QUANTIZE) != 0
    rate = (settings.effects & FX_RATE) != 0
    elastic = (settings.effects & FX_ELASTIC) != 0
    delay = settings.delay
    per_stage = continuous or friction or lag or elastic
    q = inputs.q0[b].copy()
    v = inputs.v0[b].copy()
    th = inputs.theta0[b].copy() if elastic else np.zeros(nv)  # motor position
    om = inputs.v0[b].copy() if elastic else np.zeros(nv)  # motor velocity
    if elastic:
        qm_out, vm_out = outputs.q_motor[b], outputs.v_motor[b]
    else:
        qm_out, vm_out = np.empty((n_samples + 1, nv)), np.empty((n_samples + 1, nv))
    pq = th if elastic else q  # what the encoders and the PD loop see
    pv = om if elastic else v
    qs = np.empty(nv)
    vs = np.empty(nv)
    ths = np.empty(nv)
    oms = np.empty(nv)
    tau = np.empty(nv)  # command
    src = np.empty(nv)  # the command the actuator gets (delayed)
    tau_w = np.empty(nv)  # torque on the link: applied (or spring) + process noise (+ friction)
    tau0 = inputs.tau0[b]  # the actuator's torque before the trial
    ta = tau0.copy()  # the lag's state: applied torque
    ka = np.empty((4, nv))  # stage accelerations
    kv = np.empty((4, nv))  # stage velocities
    kt = np.zeros((4, nv))  # stage torque rates of the lag
    kth = np.empty((4, nv))  # stage motor velocities
    kom = np.empty((4, nv))  # stage motor accelerations
    q_out[0] = q
    v_out[0] = v
    qm_out[0] = th
    vm_out[0] = om
    for k in range(n_samples):
        _command(u[k], joints, q_ref[k], v_ref[k], pq, pv, noise_q[k], noise_v[k], quantize, tau)
        for i in range(nv):  # explicit loops: no array slices in the time loop
            t = tau[i]
            if rate:
                prev = hist[k - 1, i] if k > 0 else tau0[i]
                t = min(max(t, prev - joints[i, DTAU_MAX]), prev + joints[i, DTAU_MAX])
            hist[k, i] = t
        for i in range(nv):
            cmd = hist[k - delay, i] if k >= delay else tau0[i]  # what the actuator gets
            src[i] = cmd
            if lag:
                if joints[i, LAG_RATE] == 0.0:  # no lag on this joint
                    ta[i] = cmd
                tau_out[k, i] = ta[i]
            else:
                tau_out[k, i] = cmd
            tau_w[i] = cmd + w[k, i]
        for _ in range(settings.substeps):
            for s in range(4):
                c = 0.5 * h if s < 3 else h
                for i in range(nv):
                    if s == 0:
                        qs[i] = q[i]
                        vs[i] = v[i]
                        ths[i] = th[i]
                        oms[i] = om[i]
                    else:
                        qs[i] = q[i] + c * kv[s - 1, i]
                        vs[i] = v[i] + c * ka[s - 1, i]
                        if elastic:
                            ths[i] = th[i] + c * kth[s - 1, i]
                            oms[i] = om[i] + c * kom[s - 1, i]
                    kv[s, i] = vs[i]
                    kth[s, i] = oms[i]
                if per_stage:
                    if continuous:  # no delay or rate limit here: the command is applied
                        if elastic:
                            _command(
                                u[k], joints, q_ref[k], v_ref[k], ths, oms, noise_q[k],
                                noise_v[k], quantize, src,
                            )  # fmt: skip
                        else:
                            _command(
                                u[k], joints, q_ref[k], v_ref[k], qs, vs, noise_q[k],
                                noise_v[k], quantize, src,
                            )  # fmt: skip
                    for i in range(nv):
                        applied = src[i]
                        if lag and joints[i, LAG_RATE] > 0.0:
                            applied = ta[i] if s == 0 else ta[i] + c * kt[s - 1, i]
                            kt[s, i] = (src[i] - applied) * joints[i, LAG_RATE]
                        if elastic:
                            spring = joints[i, E_STIFFNESS] * (ths[i] - qs[i]) + joints[
                                i, E_DAMPING
                            ] * (oms[i] - vs[i])
                            motor = applied - spring
                            if friction:
                                motor += _friction(oms[i], joints, i)
                            kom[s, i] = motor * joints[i, E_INV_INERTIA]
                            tau_w[i] = spring + w[k, i]
                        else:
                            tau_w[i] = applied + w[k, i]
                            if friction:
                                tau_w[i] += _friction(vs[i], joints, i)
                forward_dynamics(ints, params, qs, vs, tau_w, work, ka[s])
            if lag:
                for i in range(nv):
                    ta[i] += h / 6.0 * (kt[0, i] + 2.0 * kt[1, i] + 2.0 * kt[2, i] + kt[3, i])
            valid = True
            for i in range(nv):
                q[i] += h / 6.0 * (kv[0, i] + 2.0 * kv[1, i] + 2.0 * kv[2, i] + kv[3, i])
                v[i] += h / 6.0 * (ka[0, i] + 2.0 * ka[1, i] + 2.0 * ka[2, i] + ka[3, i])
                if not (math.isfinite(q[i]) and math.isfinite(v[i]) and abs(v[i]) <= max_speed):
                    valid = False
                if elastic:
                    th[i] += h / 6.0 * (kth[0, i] + 2.0 * kth[1, i] + 2.0 * kth[2, i] + kth[3, i])
                    om[i] += h / 6.0 * (kom[0, i] + 2.0 * kom[1, i] + 2.0 * kom[2, i] + kom[3, i])
                    if not (math.isfinite(th[i]) and abs(om[i]) <= max_speed):
                        valid = False
            if not valid:
                for j in range(k + 1, n_samples + 1):
                    q_out[j] = q_out[k]
                    v_out[j] = v_out[k]
                    qm_out[j] = qm_out[k]
                    vm_out[j] = vm_out[k]
                for j in range(k + 1, n_samples):
                    tau_out[j] = 0.0
                    hist[j] = 0.0
                return k + 1
        q_out[k + 1] = q
        v_out[k + 1] = v
        qm_out[k + 1] = th
        vm_out[k + 1] = om
    return -1


@njit(cache=True, nogil=True)
def rollout_trials(ints: Any, params: Any, inputs: Any, settings: Any, outputs: Any) -> None:
    """:func:`rollout` of every trial ``b``, its status into ``outputs.status[b]``.

    Args:
        ints: the packed model's integer table ``(nj, 4)``, shared by the trials.
        params: the packed model's float vectors, ``(B, n_params)``.
        inputs: a :class:`~.inputs.KernelInputs` of B trials.
        settings: a :class:`~.inputs.KernelSettings`.
        outputs: a :class:`~.inputs.KernelOutputs` of B trials, written in place.

    It releases the GIL: :func:`twolink_pin.sim.prepare.run` runs chunks of a batch in parallel
    Python threads.
    """
    for b in range(inputs.u.shape[0]):
        outputs.status[b] = rollout(ints, params[b], inputs, settings, outputs, b)
