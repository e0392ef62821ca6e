"""The part of a :class:`~twolink_pin.robots.runner.TrialRunner` every robot shares.

:class:`LoopRunner` turns ``home`` and ``run`` into :class:`~twolink_pin.robots.torque_loop.
TorqueLoop` s (the homing move, the trial) and leaves one thing to a robot's module:
:meth:`LoopRunner._execute`, which feeds the robot's state into the loop at every control
cycle and sends the loop's command, until the loop says it is done. Ctrl-C and SIGTERM during a
motion set a flag (:class:`Interrupts`) that ``_execute`` checks every cycle: the robot is
stopped, then :class:`~twolink_pin.exceptions.TrialAborted` (cause ``"interrupted"``).
"""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError, TrialAborted
from twolink_pin.robots.homing import homing_loop
from twolink_pin.robots.runner import HomingOptions, RobotLog, SafetyLimits
from twolink_pin.robots.torque_loop import TorqueLoop

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.session.feedforward_io import Feedforward
    from twolink_pin.session.measured import MeasuredTrial

__all__ = ["Interrupts", "LoopRunner"]


class Interrupts:
    """While entered (in the main thread), SIGINT and SIGTERM set :attr:`hit` instead of
    killing; the previous handlers come back on exit."""

    def __init__(self) -> None:
        self.hit = ""
        self._old: dict[int, Any] = {}

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        self.hit = signal.Signals(signum).name

    def __enter__(self) -> Interrupts:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(
        self, tp: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()


class LoopRunner:
    """Home and run through :class:`~twolink_pin.robots.torque_loop.TorqueLoop` s.

    Args:
        joint_names: the robot's joints, in its order.
        kp: the trial's PD gains [N m/rad] ``(n,)`` (the session's).
        kd: the trial's PD gains [N m s/rad] ``(n,)``.
        torque_limit: the robot's torque limits [N m] ``(n,)`` (``limits.torque`` wins).
        limits: the safety limits.
        homing: the homing options (its ``kp``/``kd``, else ``homing_gains``).
        homing_gains: the default homing gains ``(kp, kd)``.
        cycle: the robot's control period [s].
    """

    def __init__(
        self,
        joint_names: tuple[str, ...],
        kp: ArrayLike,
        kd: ArrayLike,
        torque_limit: ArrayLike,
        limits: SafetyLimits | None,
        homing: HomingOptions | None,
        homing_gains: tuple[ArrayLike, ArrayLike],
        cycle: float = 1e-3,
    ) -> None:
        self._names = tuple(joint_names)
        n = len(self._names)
        self.limits = limits or SafetyLimits()
        self.homing = homing or HomingOptions()
        self.kp = self._vector("kp", kp)
        self.kd = self._vector("kd", kd)
        lim = self.limits.torque if self.limits.torque is not None else torque_limit
        self.torque_limit = self._vector("limits.torque", lim)
        hk = self.homing.kp if self.homing.kp is not None else homing_gains[0]
        hd = self.homing.kd if self.homing.kd is not None else homing_gains[1]
        self.homing_kp, self.homing_kd = (
            self._vector("homing.kp", hk),
            self._vector("homing.kd", hd),
        )
        self.cycle = float(cycle)
        self._last_log: RobotLog | None = None
        self._home_residual: tuple[float, float] | None = None
        assert n == self.kp.shape[0]

    def _vector(self, name: str, x: ArrayLike) -> FloatArray:
        n = len(self._names)
        a = np.asarray(x, dtype=np.float64)
        if a.ndim == 0:
            a = np.full(n, float(a))
        if a.shape != (n,) or not np.all(np.isfinite(a)) or np.any(a < 0):
            raise InputError(f"{name}: expected {n} finite values >= 0, got {x!r}", name)
        return a

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The robot's joints."""
        return self._names

    @property
    def last_log(self) -> RobotLog | None:
        """The log of the last :meth:`run` (also of an aborted one)."""
        return self._last_log

    # -- what a robot's module provides ----------------------------------------------------
    def _read_q(self) -> FloatArray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _recover(self) -> None:
        """Clear the robot's error state before a motion (after a reflex); default nothing."""

    def _execute(
        self, loop: TorqueLoop, what: str, interrupts: Interrupts
    ) -> None:  # pragma: no cover
        raise NotImplementedError

    # -- the protocol ------------------------------------------------------------------------
    def _drive(self, loop: TorqueLoop, what: str) -> None:
        self._recover()
        with Interrupts() as interrupts:
            self._execute(loop, what, interrupts)

    def home(self, q_start: ArrayLike) -> tuple[float, float]:
        """Move to ``q_start`` [rad] and settle (see :mod:`~twolink_pin.robots.homing`).

        Returns:
            ``(max |q - q_start|, max |dq|)`` once settled [rad], [rad/s].
        """
        target = np.asarray(q_start, dtype=np.float64)
        if target.shape != (len(self._names),) or not np.all(np.isfinite(target)):
            raise InputError(
                f"q_start: expected {len(self._names)} finite angles [rad], got {q_start!r}",
                "q_start",
            )
        loop = homing_loop(
            self._read_q(), target, self.homing_kp, self.homing_kd, self.torque_limit,
            self.limits, self.homing, self.cycle,
        )  # fmt: skip
        self._home_residual = None
        self._drive(loop, "homing")
        self._home_residual = loop.residual()
        return self._home_residual

    def run(self, feedforward: Feedforward) -> MeasuredTrial:
        """Run one trial of ``feedforward`` (:class:`~twolink_pin.robots.runner.TrialRunner`)."""
        ff = feedforward
        names = tuple(ff.joint_names)
        if sorted(names) != sorted(self._names):
            raise InputError(
                f"feedforward: its joints {list(names)} are not the robot's {list(self._names)}",
                "feedforward",
            )
        order = [names.index(j) for j in self._names]
        ratio = ff.dt / self.cycle
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise InputError(
                f"feedforward: its sample time {ff.dt:g} s is not a multiple of the robot's "
                f"control cycle {self.cycle:g} s",
                "feedforward",
            )
        loop = TorqueLoop(
            ff.dt, ff.tau_ff[:, order], ff.q_ref[:, order], ff.v_ref[:, order], self.kp, self.kd,
            self.torque_limit, self.limits.torque_rate, self.limits.tracking_error,
            cycle=self.cycle,
        )  # fmt: skip
        residual, self._home_residual = self._home_residual, None
        try:
            self._drive(loop, "trial")
        except TrialAborted as exc:
            self._last_log = loop.log(self._names, residual, exc.cause)
            raise
        self._last_log = loop.log(self._names, residual)
        return self._last_log.measured_trial(type(self).__name__)

    @staticmethod
    def tracking_abort(loop: TorqueLoop, what: str) -> TrialAborted:
        """The :class:`~twolink_pin.exceptions.TrialAborted` of a loop that passed its bound."""
        return TrialAborted(f"{what} aborted: {loop.abort_message}", "tracking", loop.abort_sample)

    @staticmethod
    def interrupt_abort(loop: TorqueLoop, what: str, signame: str) -> TrialAborted:
        """The :class:`~twolink_pin.exceptions.TrialAborted` of a Ctrl-C or SIGTERM."""
        k = int(loop.t[max(loop.i - 1, 0)] / loop.dt)
        return TrialAborted(
            f"{what} aborted: interrupted by {signame} at sample {k}", "interrupted", k
        )
