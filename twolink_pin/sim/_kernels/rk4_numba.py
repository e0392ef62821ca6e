"""Compiled fixed-step RK4 rollouts (numba): one trial, and the trials of a batch.

Imported lazily by :mod:`twolink_pin.sim.rollout` and :mod:`twolink_pin.sim.batch`; importing
:mod:`twolink_pin` never imports numba. The kernels are compiled on first use and cached on
disk (``cache=True``): the first call on a machine (or after this file changes) pays a compile
of a few seconds, later processes load the cached machine code.

One sample ``k`` (length ``dt``, split into ``substeps`` RK4 steps of ``h = dt / substeps``):

.. math::
    \\tau_k = \\operatorname{clip}\\big(u_k + K_p (r_k - \\tilde q_k) + K_d (\\dot r_k -
    \\tilde v_k),\\ \\tau_{lo}, \\tau_{hi}\\big) + w_k

with measured state :math:`\\tilde q_k = q_k + n^q_k`, :math:`\\tilde v_k = v_k + n^v_k` and
process noise :math:`w_k`. In ``sampled`` feedback mode :math:`\\tau_k` is held over the sample;
in ``continuous`` mode the same law is evaluated at every RK4 stage on the stage state (plus the
sample's measurement noise). The returned torque of sample ``k`` is the clipped command at the
start of the sample, without :math:`w_k`.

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
from twolink_pin.sim._kernels.inputs import FB_CONTINUOUS, KD, KP, TAU_HI, TAU_LO


@njit(cache=True)
def _command(
    u: Any, joints: Any, rq: Any, rv: Any, q: Any, v: Any, nq: Any, nv: Any, out: Any
) -> None:
    """``out = clip(u + kp (rq - q - nq) + kd (rv - v - nv), lo, hi)``, gains from ``joints``."""
    for i in range(u.shape[0]):
        t = u[i] + joints[i, KP] * (rq[i] - q[i] - nq[i]) + joints[i, KD] * (rv[i] - v[i] - nv[i])
        out[i] = min(max(t, joints[i, TAU_LO]), joints[i, TAU_HI])


@njit(cache=True)
def rollout(ints: Any, params: Any, inputs: Any, settings: Any, outputs: Any, b: int) -> int:
    """Trial ``b`` of ``inputs`` (a :class:`~.inputs.KernelInputs`) into row ``b`` of ``outputs``.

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
    u, joints, q_ref, v_ref = inputs.u[b], inputs.joints[b], inputs.q_ref[b], inputs.v_ref[b]
    w, noise_q, noise_v = inputs.w[b], inputs.noise_q[b], inputs.noise_v[b]
    q_out, v_out, tau_out = outputs.q[b], outputs.v[b], outputs.tau[b]
    n_samples, nv = u.shape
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
        _command(u[k], joints, q_ref[k], v_ref[k], q, v, noise_q[k], noise_v[k], tau)
        tau_out[k] = tau
        for i in range(nv):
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
                    _command(u[k], joints, q_ref[k], v_ref[k], qs, vs, noise_q[k], noise_v[k], tau)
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
                return k + 1
        q_out[k + 1] = q
        v_out[k + 1] = v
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
