"""What drives a trial on a robot: the :class:`TrialRunner` protocol, its limits and its log.

A runner is the library's hand on one robot through the robot's own client (libfranka for a
Franka: :class:`~twolink_pin.robots.franka.FrankaRunner`; a simulated arm:
:class:`~twolink_pin.robots.simulated.SimulatedRunner`). A learning session asks it for two
things per trial: :meth:`TrialRunner.home` (a smooth joint move to the reference's start, then
settle) and :meth:`TrialRunner.run` (one trial of a
:class:`~twolink_pin.session.feedforward_io.Feedforward` under the session's PD loop, logged).
Another robot's client (ur_rtde, a ROS 2 controller) is one more module implementing the same
three methods; :mod:`~twolink_pin.robots.torque_loop` holds the control law they share.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.session.feedforward_io import Feedforward
    from twolink_pin.session.measured import MeasuredTrial

__all__ = ["HomingOptions", "RobotLog", "SafetyLimits", "TrialRunner"]


def _positive(name: str, value: float) -> float:
    x = float(value)
    if not (np.isfinite(x) and x > 0):
        raise InputError(f"{name}: expected a finite number > 0, got {value!r}", name)
    return x


@dataclass(frozen=True)
class SafetyLimits:
    """When a trial stops, and what every command is clipped to.

    Attributes:
        tracking_error: abort when any joint's ``|q_ref - q|`` passes it [rad].
        torque: per-joint torque limit [N m] ``(n,)``; ``None``: the robot's own.
        torque_rate: largest change of a command from one cycle to the next, per second
            [N m/s] (the FR3 allows 1000).
    """

    tracking_error: float = 0.25
    torque: tuple[float, ...] | None = None
    torque_rate: float = 1000.0

    def __post_init__(self) -> None:
        _positive("tracking_error", self.tracking_error)
        _positive("torque_rate", self.torque_rate)
        if self.torque is not None:
            t = np.asarray(self.torque, dtype=np.float64)
            if t.ndim != 1 or not np.all(np.isfinite(t)) or np.any(t <= 0):
                raise InputError(
                    f"torque: expected per-joint limits > 0 [N m], got {self.torque!r}", "torque"
                )
            object.__setattr__(self, "torque", tuple(float(x) for x in t))


@dataclass(frozen=True)
class HomingOptions:
    """The move to a trial's start and the settling there.

    Attributes:
        speed: peak joint speed of the move [rad/s].
        min_duration: shortest move [s].
        q_tol: settled when every ``|q - q_start|`` is below it [rad] ...
        v_tol: ... and every ``|dq|`` below it [rad/s] ...
        settle: ... for this long [s].
        timeout: give up (``RobotError``) when not settled this long after the move [s].
        integral: integral action while settling [1/s] (``kp * integral * integral(e dt)``; 0:
            none): it pulls the last of the error out against joint friction.
        kp: homing PD gains [N m/rad] ``(n,)``; ``None``: the runner's default.
        kd: homing PD gains [N m s/rad] ``(n,)``; ``None``: the runner's default.
    """

    speed: float = 0.5
    min_duration: float = 1.0
    q_tol: float = 5e-4
    v_tol: float = 5e-3
    settle: float = 0.2
    timeout: float = 10.0
    integral: float = 0.0
    kp: tuple[float, ...] | None = None
    kd: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("speed", "min_duration", "q_tol", "v_tol", "settle", "timeout"):
            _positive(name, getattr(self, name))
        if not (np.isfinite(self.integral) and self.integral >= 0):
            raise InputError(
                f"integral: expected a number >= 0 [1/s], got {self.integral!r}", "integral"
            )


@dataclass(frozen=True, eq=False)
class RobotLog:
    """Every control cycle of one trial (or homing), as the robot reported it.

    Attributes:
        t: the robot's own time stamps, from the trial's first cycle [s] ``(K,)``.
        q: joint angles [rad] ``(K, n)``.
        dq: joint velocities [rad/s] ``(K, n)``.
        tau_cmd: the commanded torque, after clipping [N m] ``(K, n)`` (for a robot that
            compensates gravity, without the gravity torque it adds).
        tau_measured: the torque the robot measured [N m] ``(K, n)`` (a Franka's ``tau_J``,
            gravity included).
        clipped: ``(K, n)`` bool: the command was clipped to the torque or rate limit.
        missed: ``(K,)`` control cycles the robot reports as missed before each cycle.
        joint_names: the ``n`` joints.
        home_residual: ``(q_error, v_error)`` max-abs at the start [rad], [rad/s], if homed.
        aborted: the abort's cause, or ``""`` for a trial that ran to its end.
    """

    t: FloatArray
    q: FloatArray
    dq: FloatArray
    tau_cmd: FloatArray
    tau_measured: FloatArray
    clipped: NDArray[np.bool_]
    missed: NDArray[np.int64]
    joint_names: tuple[str, ...]
    home_residual: tuple[float, float] | None = None
    aborted: str = ""
    extra: dict[str, float] = field(default_factory=dict)

    @property
    def n_cycles(self) -> int:
        """Logged control cycles ``K``."""
        return int(self.t.shape[0])

    @property
    def missed_cycles(self) -> int:
        """Control cycles the robot reports as missed, in all."""
        return int(self.missed.sum())

    @property
    def clipped_samples(self) -> int:
        """Cycles whose command was clipped on at least one joint."""
        return int(self.clipped.any(axis=1).sum())

    def measured_trial(self, source: str = "robot") -> MeasuredTrial:
        """The log as a :class:`~twolink_pin.session.measured.MeasuredTrial`: ``t``, ``q``,
        ``v = dq`` and ``tau = tau_cmd`` (the torque the session's model sees)."""
        from twolink_pin.session.measured import MeasuredTrial

        return MeasuredTrial(self.t, self.q, self.joint_names, self.dq, self.tau_cmd, source)

    def to_npz_bytes(self) -> bytes:
        """The whole log as ``.npz`` bytes (keys as the attributes; ``joint_names`` strings)."""
        buf = io.BytesIO()
        home = np.array(self.home_residual if self.home_residual else (np.nan, np.nan))
        np.savez(
            buf, t=self.t, q=self.q, dq=self.dq, tau_cmd=self.tau_cmd,
            tau_measured=self.tau_measured, clipped=self.clipped, missed=self.missed,
            joint_names=np.array(self.joint_names), home_residual=home,
            aborted=np.array(self.aborted),
        )  # fmt: skip
        return buf.getvalue()

    def summary(self) -> dict[str, float | int | str]:
        """JSON-ready figures: cycles, missed cycles, clipped samples, home residual."""
        out: dict[str, float | int | str] = {
            "cycles": self.n_cycles,
            "missed_cycles": self.missed_cycles,
            "clipped_samples": self.clipped_samples,
        }
        if self.home_residual is not None:
            out["home_q_residual"], out["home_v_residual"] = map(float, self.home_residual)
        if self.aborted:
            out["aborted"] = self.aborted
        out.update(self.extra)
        return out


@runtime_checkable
class TrialRunner(Protocol):
    """A robot that runs trials: home, run, close.

    Implementations: :class:`~twolink_pin.robots.franka.FrankaRunner`,
    :class:`~twolink_pin.robots.simulated.SimulatedRunner`.
    """

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The robot's joints, the columns of every array it takes and gives."""
        ...

    @property
    def last_log(self) -> RobotLog | None:
        """The log of the last :meth:`run` (also of an aborted one), or ``None``."""
        ...

    def home(self, q_start: ArrayLike) -> tuple[float, float]:
        """Move to ``q_start`` [rad] ``(n,)`` smoothly and settle there.

        Returns:
            The residual ``(max |q - q_start|, max |dq|)`` [rad], [rad/s] once settled.

        Raises:
            RobotError: it did not settle within the timeout.
            TrialAborted: a fault on the way (reflex, network, tracking, interrupt).
        """
        ...

    def run(self, feedforward: Feedforward) -> MeasuredTrial:
        """Run one trial of ``feedforward`` from where the robot is (home it first).

        Returns:
            The measured trial (``t`` from the first cycle, ``q``, ``v``, ``tau``).

        Raises:
            TrialAborted: the trial stopped (the cause and the sample in the exception); the
                robot is stopped and will be recovered before the next motion.
        """
        ...

    def close(self) -> None:
        """Stop and disconnect; safe to call twice."""
        ...
