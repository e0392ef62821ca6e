"""The torque loop's per-cycle arithmetic, compiled: :func:`torque_step`.

One call per control cycle does what :class:`~twolink_pin.robots.torque_loop.TorqueLoop`
would otherwise do in some twenty NumPy calls (each a few µs on a busy machine): the error,
the PD law with the feedforward, optional integral action, the torque and rate clipping, the
clip flags, and the largest error. It reads and writes only the arrays it is given (no
allocation, no reference counting).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from twolink_pin.sim._kernels.numba_flags import REPRODUCIBLE_NO_ALLOC

__all__ = ["torque_step"]


@numba.njit(**REPRODUCIBLE_NO_ALLOC)
def torque_step(
    k: int,
    q: NDArray[np.float64],
    dq: NDArray[np.float64],
    q_ref: NDArray[np.float64],
    v_ref: NDArray[np.float64],
    tau_ff: NDArray[np.float64],
    kp: NDArray[np.float64],
    kd: NDArray[np.float64],
    limit: NDArray[np.float64],
    rate_step: float,
    integral: NDArray[np.float64],
    integral_step: float,
    tau: NDArray[np.float64],
    e: NDArray[np.float64],
    clipped: NDArray[np.bool_],
) -> float:
    """One cycle: ``tau`` (in: the previous command, out: this one), ``e`` and ``clipped``.

    Args:
        k: the grid sample.
        q: joint angles [rad] ``(n,)``.
        dq: joint velocities [rad/s] ``(n,)``.
        q_ref: reference angles [rad] ``(N, n)``.
        v_ref: reference velocities [rad/s] ``(N, n)``.
        tau_ff: feedforward [N m] ``(N, n)``.
        kp: PD gains [N m/rad] ``(n,)``.
        kd: PD gains [N m s/rad] ``(n,)``.
        limit: torque limits [N m] ``(n,)``.
        rate_step: the largest change of the command this cycle [N m].
        integral: the integral of the error [rad s] ``(n,)``, updated when ``integral_step``.
        integral_step: ``integral rate * cycle time`` [s/s]; 0: no integral action.
        tau: the command [N m] ``(n,)``.
        e: out: the error ``q_ref[k] - q`` [rad] ``(n,)``.
        clipped: out: whether each joint's command was clipped ``(n,)``.

    Returns:
        ``max |e|`` [rad].
    """
    worst = 0.0
    for j in range(q.shape[0]):
        ej = q_ref[k, j] - q[j]
        e[j] = ej
        raw = tau_ff[k, j] + kp[j] * ej + kd[j] * (v_ref[k, j] - dq[j])
        if integral_step != 0.0:
            integral[j] += ej * integral_step
            raw += kp[j] * integral[j]
        c = min(max(raw, -limit[j]), limit[j])
        c = min(max(c, tau[j] - rate_step), tau[j] + rate_step)
        clipped[j] = c != raw
        tau[j] = c
        worst = max(worst, abs(ej))
    return worst
