"""The reference rollout: a Python RK4 loop over ``pin.aba`` (``method="pinocchio"``).

Same algorithm, same order of floating-point operations and same divergence rule as the compiled
kernel (:mod:`._rk4_numba`, whose docstring defines them). The two differ by rounding in each
step; the tests hold whole rollouts equal to 1e-12 where the motion is stable (feedback or
damping: a full 8 s trial at 1 ms under the default PD loop), not for chaotic open-loop swings,
where the rounding differences grow (about 3e-9 after 8000 steps).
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


def _command(
    u: FloatArray, kp: FloatArray, kd: FloatArray, dq: FloatArray, dv: FloatArray,
    lo: FloatArray, hi: FloatArray,
) -> FloatArray:  # fmt: skip
    """``clip(u + kp dq + kd dv, lo, hi)`` in the kernel's operation order."""
    return np.minimum(np.maximum(u + kp * dq + kd * dv, lo), hi)


def rollout(
    model: Any, damping: FloatArray, u: FloatArray, dt: float, substeps: int, q0: FloatArray,
    v0: FloatArray, mode: int, kp: FloatArray, kd: FloatArray, qref: FloatArray,
    vref: FloatArray, lo: FloatArray, hi: FloatArray, w: FloatArray, noise_q: FloatArray,
    noise_v: FloatArray, max_speed: float, q_out: FloatArray, v_out: FloatArray,
    tau_out: FloatArray,
) -> int:  # fmt: skip
    """One rollout into ``q_out`` (N+1, nq), ``v_out`` (N+1, nv), ``tau_out`` (N, nv).

    Arguments as :func:`twolink_pin.sim._kernels.rk4_numba.rollout`; ``model`` a ``pin.Model`` and
    ``damping`` its ``(nv,)`` viscous damping.

    Returns:
        -1 if the rollout stayed valid, else the index of the first invalid sample.
    """
    data = model.createData()
    euclidean = model.nq == model.nv
    h = dt / substeps

    def add(q: FloatArray, dq: FloatArray) -> FloatArray:
        return q + dq if euclidean else pin.integrate(model, q, dq)

    def error(qs: FloatArray, k: int) -> FloatArray:  # r_k - (q + n_q), in the tangent space
        if euclidean:
            return qref[k] - qs - noise_q[k]
        return pin.difference(model, pin.integrate(model, qs, noise_q[k]), qref[k])

    def accel(qs: FloatArray, vs: FloatArray, tau: FloatArray) -> FloatArray:
        return np.asarray(pin.aba(model, data, qs, vs, tau - damping * vs))

    with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is the status, not a warning
        q, v = q0.copy(), v0.copy()
        q_out[0], v_out[0] = q, v
        for k in range(u.shape[0]):
            tau = _command(u[k], kp, kd, error(q, k), vref[k] - v - noise_v[k], lo, hi)
            tau_out[k] = tau
            tau_w = tau + w[k]
            for _ in range(substeps):
                kv: list[FloatArray] = []
                ka: list[FloatArray] = []
                for s in range(4):
                    c = 0.5 * h if s < 3 else h
                    qs = q if s == 0 else add(q, c * kv[-1])
                    vs = v if s == 0 else v + c * ka[-1]
                    if mode == 2:
                        tau = _command(
                            u[k], kp, kd, error(qs, k), vref[k] - vs - noise_v[k], lo, hi
                        )
                        tau_w = tau + w[k]
                    kv.append(vs)
                    ka.append(accel(qs, vs, tau_w))
                q = add(q, h / 6.0 * (kv[0] + 2.0 * kv[1] + 2.0 * kv[2] + kv[3]))
                v = v + h / 6.0 * (ka[0] + 2.0 * ka[1] + 2.0 * ka[2] + ka[3])
                if not (
                    np.all(np.isfinite(q))
                    and np.all(np.isfinite(v))
                    and np.all(np.abs(v) <= max_speed)
                ):
                    q_out[k + 1 :] = q_out[k]
                    v_out[k + 1 :] = v_out[k]
                    tau_out[k + 1 :] = 0.0
                    return k + 1
            q_out[k + 1], v_out[k + 1] = q, v
        return -1
