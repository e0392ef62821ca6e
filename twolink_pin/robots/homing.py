r"""Homing: a smooth joint move to a trial's start, then settling there.

The move is a quintic in time from the robot's angles :math:`q_0` (at rest) to :math:`q_s`,
:math:`q(s) = q_0 + (q_s - q_0)(10 s^3 - 15 s^4 + 6 s^5)`, :math:`s = t / T`, over
:math:`T = \max(T_{min}, 1.875 \max_i |q_{s,i} - q_{0,i}| / \dot q_{max})` (the quintic's peak
speed is :math:`1.875\,|\Delta q| / T`), sampled at the robot's cycle. A
:class:`~twolink_pin.robots.torque_loop.TorqueLoop` tracks it with the homing gains and zero
feedforward, and holds its end until :class:`~twolink_pin.robots.runner.HomingOptions`'
bounds hold (or times out).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray
from twolink_pin.robots.runner import HomingOptions, SafetyLimits
from twolink_pin.robots.torque_loop import SettleRule, TorqueLoop

__all__ = ["homing_loop", "quintic_move"]


def quintic_move(
    q0: ArrayLike, q1: ArrayLike, speed: float, min_duration: float, cycle: float
) -> tuple[FloatArray, FloatArray]:
    """``(q, v)`` ``(M, n)`` of the quintic move from ``q0`` to ``q1`` [rad], sampled every
    ``cycle`` [s], peak speed ``speed`` [rad/s] or slower, at least ``min_duration`` [s]."""
    a, b = np.asarray(q0, dtype=np.float64), np.asarray(q1, dtype=np.float64)
    d = b - a
    T = max(float(min_duration), 1.875 * float(np.max(np.abs(d))) / float(speed))
    m = int(np.ceil(T / cycle)) + 1
    s = np.minimum(np.arange(m) * cycle / T, 1.0)[:, None]
    shape = s**3 * (10 - 15 * s + 6 * s**2)
    dshape = 30 * s**2 * (1 - s) ** 2 / T
    return a + d * shape, d * dshape


def homing_loop(
    q_now: ArrayLike,
    q_start: ArrayLike,
    kp: ArrayLike,
    kd: ArrayLike,
    torque_limit: ArrayLike,
    limits: SafetyLimits,
    options: HomingOptions,
    cycle: float = 1e-3,
) -> TorqueLoop:
    """The :class:`~twolink_pin.robots.torque_loop.TorqueLoop` that homes from ``q_now`` to
    ``q_start``: the quintic move, zero feedforward, then settle (``options``)."""
    q, v = quintic_move(q_now, q_start, options.speed, options.min_duration, cycle)
    rule = SettleRule(
        options.q_tol, options.v_tol, max(round(options.settle / cycle), 1), options.timeout,
        options.integral,
    )  # fmt: skip
    return TorqueLoop(
        cycle, np.zeros_like(q), q, v, kp, kd, torque_limit, limits.torque_rate,
        limits.tracking_error, cycle=cycle, settle=rule,
    )  # fmt: skip
