r"""The 1 kHz torque law every runner executes, robot-agnostic and allocation-free per cycle.

At each control cycle, with the robot's time :math:`t` since the trial's first cycle and the
sample :math:`k = \lfloor t / \Delta t \rfloor` of the ILC grid:

.. math::
    \tau = \tau_{ff}[k] + K_p (q_{ref}[k] - q) + K_d (v_{ref}[k] - \dot q),

then clipped to the torque limit :math:`|\tau_i| \le \bar\tau_i` and to the rate limit
:math:`|\tau - \tau_{prev}| \le \dot{\bar\tau}\,(t - t_{prev})` (the first cycle counts one
nominal cycle from the previous command). Whether a joint was clipped is logged per cycle. The
loop stops when the grid's last sample is past (a trial), or when the robot has settled at the
reference's end (homing: :class:`SettleRule`). A tracking error past the bound ends it with
:data:`ABORT`, the sample and a message kept for the caller, which stops the robot and raises.

Every buffer (the command, the error, the log of ``capacity`` cycles) is allocated when the
loop is built; :meth:`TorqueLoop.step` copies the robot's state into its log row and does the
arithmetic in one compiled call (:func:`~twolink_pin.robots.step_numba.torque_step`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError, RobotError
from twolink_pin.robots.runner import RobotLog
from twolink_pin.robots.step_numba import torque_step

__all__ = ["ABORT", "CONTINUE", "DONE", "SettleRule", "TorqueLoop"]

#: :meth:`TorqueLoop.step`'s answers: send the command and go on; the loop is over (the
#: command is the last); the tracking bound was passed (stop the robot).
CONTINUE, DONE, ABORT = 0, 1, 2


@dataclass(frozen=True)
class SettleRule:
    """Hold the reference's last sample until settled (homing).

    Attributes:
        q_tol: every ``|q_ref[-1] - q|`` below it [rad] ...
        v_tol: ... and every ``|dq|`` below it [rad/s] ...
        cycles: ... for this many consecutive cycles.
        timeout: the most time past the reference's end [s] before ``RobotError``.
        integral: integral action while holding the end, ``kp * integral * integral(e dt)``
            [1/s] (0: none), which pulls the last of the error out against friction.
    """

    q_tol: float
    v_tol: float
    cycles: int
    timeout: float
    integral: float = 0.0


def _rows(name: str, x: ArrayLike, shape: tuple[int, int]) -> FloatArray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite values of shape {shape}, got {a.shape}", name)
    return a


class TorqueLoop:
    """One trial's (or homing's) control law, limits and log.

    Args:
        dt: the ILC grid's sample time [s] (a multiple of the robot's cycle).
        tau_ff: feedforward [N m] ``(N, n)``.
        q_ref: reference angles [rad] ``(N, n)``.
        v_ref: reference velocities [rad/s] ``(N, n)``.
        kp: PD gains [N m/rad] ``(n,)``.
        kd: PD gains [N m s/rad] ``(n,)``.
        torque_limit: [N m] ``(n,)``.
        torque_rate: [N m/s].
        tracking_error: the abort bound on ``max |q_ref - q|`` [rad].
        cycle: the robot's nominal control period [s].
        settle: hold the end until settled (homing), or ``None`` (a trial: stop at the end).
    """

    def __init__(
        self,
        dt: float,
        tau_ff: ArrayLike,
        q_ref: ArrayLike,
        v_ref: ArrayLike,
        kp: ArrayLike,
        kd: ArrayLike,
        torque_limit: ArrayLike,
        torque_rate: float,
        tracking_error: float,
        *,
        cycle: float = 1e-3,
        settle: SettleRule | None = None,
    ) -> None:
        q_ref = np.ascontiguousarray(q_ref, dtype=np.float64)
        if q_ref.ndim != 2 or q_ref.shape[0] < 1:
            raise InputError(f"q_ref: expected shape (N, n), got {q_ref.shape}", "q_ref")
        self.N, self.n = q_ref.shape
        shape = (self.N, self.n)
        self.q_ref = _rows("q_ref", q_ref, shape)
        self.v_ref = _rows("v_ref", v_ref, shape)
        self.tau_ff = _rows("tau_ff", tau_ff, shape)
        vec = (1, self.n)
        self.kp = _rows("kp", np.broadcast_to(np.asarray(kp, dtype=np.float64), self.n)[None], vec)[
            0
        ]
        self.kd = _rows("kd", np.broadcast_to(np.asarray(kd, dtype=np.float64), self.n)[None], vec)[
            0
        ]
        self.limit = _rows("torque_limit", np.asarray(torque_limit, dtype=np.float64)[None], vec)[0]
        self.dt, self.cycle = float(dt), float(cycle)
        self.rate, self.bound = float(torque_rate), float(tracking_error)
        self.settle = settle
        end = (self.N - 1) * self.dt
        extra = settle.timeout if settle is not None else 0.0
        capacity = int(np.ceil((end + self.dt + extra) / self.cycle)) + 2
        n = self.n
        self.t = np.zeros(capacity)
        self.q, self.dq = np.zeros((capacity, n)), np.zeros((capacity, n))
        self.tau_cmd, self.tau_measured = np.zeros((capacity, n)), np.zeros((capacity, n))
        self.clipped = np.zeros((capacity, n), dtype=bool)
        self.missed = np.zeros(capacity, dtype=np.int64)
        self.tau = np.zeros(n)  # the command to send
        self._e, self._integral = np.zeros(n), np.zeros(n)
        self._integral_rate = settle.integral if settle is not None else 0.0
        self._end, self._settled = end, 0
        self.i = 0
        self.t_prev = 0.0
        self.abort_sample: int | None = None
        self.abort_message = ""

    @property
    def capacity(self) -> int:
        """Cycles the log holds."""
        return int(self.t.shape[0])

    def step(
        self, t: float, q: ArrayLike, dq: ArrayLike, tau_measured: ArrayLike, missed: int
    ) -> int:
        """One control cycle: the command into :attr:`tau`, the cycle into the log.

        Args:
            t: the robot's time since the loop's first cycle [s].
            q: joint angles [rad] ``(n,)`` (any sequence of floats).
            dq: joint velocities [rad/s] ``(n,)``.
            tau_measured: the robot's measured torque [N m] ``(n,)``.
            missed: control cycles missed before this one.

        Returns:
            :data:`CONTINUE`, :data:`DONE` (nothing logged; :attr:`tau` is the previous
            command) or :data:`ABORT` (:attr:`abort_sample`, :attr:`abort_message`).

        Raises:
            RobotError: homing did not settle within its timeout.
        """
        i = self.i
        k = int(t / self.dt + 1e-6)
        settle = self.settle
        holding = False
        if k >= self.N:
            if settle is None:
                return DONE
            if t > self._end + settle.timeout:
                raise RobotError(
                    f"homing: not settled {settle.timeout:g} s after the move (max |q error| "
                    f"{np.max(np.abs(self._e)):.3g} rad, max |dq| "
                    f"{np.max(np.abs(self.dq[i - 1])):.3g} rad/s; bounds {settle.q_tol:g} rad, "
                    f"{settle.v_tol:g} rad/s)",
                    "homing",
                )
            k, holding = self.N - 1, True
        if i >= self.capacity:  # pragma: no cover - capacity covers the trial and the timeout
            return DONE
        qi, dqi = self.q[i], self.dq[i]
        qi[:] = q
        dqi[:] = dq
        self.tau_measured[i] = tau_measured
        self.t[i], self.missed[i] = t, missed
        elapsed = t - self.t_prev if i else self.cycle
        integral_step = self._integral_rate * elapsed if holding else 0.0
        tau = self.tau
        worst = torque_step(
            k, qi, dqi, self.q_ref, self.v_ref, self.tau_ff, self.kp, self.kd, self.limit,
            self.rate * elapsed, self._integral, integral_step, tau, self._e, self.clipped[i],
        )  # fmt: skip
        self.tau_cmd[i] = tau
        self.t_prev = t
        self.i = i + 1
        if worst > self.bound:
            j = int(np.argmax(np.abs(self._e)))
            self.abort_sample = k
            self.abort_message = (
                f"tracking error {worst:.3g} rad > {self.bound:g} rad on joint {j} at sample "
                f"{k} (t = {t:.3f} s)"
            )
            return ABORT
        if settle is not None and k == self.N - 1 and t >= self._end:
            if worst < settle.q_tol and float(np.max(np.abs(dqi))) < settle.v_tol:
                self._settled += 1
                if self._settled >= settle.cycles:
                    return DONE
            else:
                self._settled = 0
        return CONTINUE

    def log(
        self,
        joint_names: tuple[str, ...],
        home_residual: tuple[float, float] | None = None,
        aborted: str = "",
    ) -> RobotLog:
        """The cycles so far as a :class:`~twolink_pin.robots.runner.RobotLog` (copies)."""
        i = self.i
        return RobotLog(
            self.t[:i].copy(), self.q[:i].copy(), self.dq[:i].copy(), self.tau_cmd[:i].copy(),
            self.tau_measured[:i].copy(), self.clipped[:i].copy(), self.missed[:i].copy(),
            tuple(joint_names), home_residual, aborted,
        )  # fmt: skip

    def residual(self) -> tuple[float, float]:
        """``(max |q_ref[-1] - q|, max |dq|)`` at the last logged cycle [rad], [rad/s]."""
        i = max(self.i - 1, 0)
        return (
            float(np.max(np.abs(self.q_ref[-1] - self.q[i]))),
            float(np.max(np.abs(self.dq[i]))),
        )
