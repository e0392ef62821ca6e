"""A Franka (FR3 or Panda) through libfranka's Python bindings: :class:`FrankaRunner`.

Every trial and every homing move is one torque-control motion
(``Robot.start_torque_control``), driven cycle by cycle with ``readOnce`` / ``writeOnce``: the
robot's state (its own time stamp, ``q``, ``dq``, the measured ``tau_J``, and the time since
the previous read, from which missed cycles are counted) goes into the
:class:`~twolink_pin.robots.torque_loop.TorqueLoop`, its clipped command goes out as
``Torques``. The robot adds its gravity compensation to every command itself (the session then
uses the arm without gravity: ``--gravity-compensated``).

Faults: a tracking error past the bound, Ctrl-C or SIGTERM end the motion at once (a last
zero command with ``motion_finished``); a libfranka ``ControlException`` (a reflex, a
violated limit) or ``NetworkException`` (the connection broke) ends it on the robot's side.
Each raises :class:`~twolink_pin.exceptions.TrialAborted` naming the cause and the sample; the
robot's error state is cleared (``automatic_error_recovery``) before its next motion.

``pylibfranka`` is the optional extra ``franka`` (``pip install 'twolink-ilc[franka]'``),
imported when a runner is made. docs/robots.md: running on a real FR3, and against franky-sim.
"""

from __future__ import annotations

import contextlib
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError, RobotError, TrialAborted
from twolink_pin.robots.loop_runner import Interrupts, LoopRunner
from twolink_pin.robots.runner import HomingOptions, SafetyLimits
from twolink_pin.robots.torque_loop import ABORT, CONTINUE, TorqueLoop

__all__ = [
    "FR3_JOINTS",
    "FR3_TORQUE_LIMIT",
    "FR3_TORQUE_RATE",
    "FrankaRunner",
    "import_pylibfranka",
]

#: The FR3's joints as its URDF names them.
FR3_JOINTS = tuple(f"fr3_joint{i}" for i in range(1, 8))
#: The FR3's joint torque limits [N m] and torque-rate limit [N m/s] (Franka's datasheet).
FR3_TORQUE_LIMIT = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
FR3_TORQUE_RATE = 1000.0
#: Default homing gains [N m/rad], [N m s/rad]: libfranka's joint-impedance example's
#: stiffness on joints 1-5, stiffer wrist joints 6-7 (against their friction), damping chosen
#: on franky-sim's model (docs/robots.md).
HOMING_KP = (600.0, 600.0, 600.0, 600.0, 250.0, 200.0, 200.0)
HOMING_KD = (40.0, 40.0, 40.0, 30.0, 10.0, 8.0, 6.0)
REALTIME = ("enforce", "ignore")


def import_pylibfranka() -> Any:
    """``pylibfranka``, or ``RobotError`` naming the ``franka`` extra."""
    try:
        import pylibfranka
    except ImportError as exc:
        raise RobotError(
            f"FrankaRunner needs pylibfranka (libfranka's Python bindings): pip install "
            f"'twolink-ilc[franka]' ({exc})",
            "pylibfranka",
        ) from None
    return pylibfranka


class FrankaRunner(LoopRunner):
    """A Franka arm as a :class:`~twolink_pin.robots.runner.TrialRunner`.

    Args:
        host: the robot's (the FCI's) address, e.g. ``"172.16.0.2"``, or a simulator's.
        realtime: ``"enforce"`` (libfranka refuses to run without a real-time kernel: the
            setting for a real robot) or ``"ignore"`` (a simulator, a test bench).
        kp: the trial's PD gains [N m/rad] ``(7,)`` (a session's).
        kd: the trial's PD gains [N m s/rad] ``(7,)``.
        joint_names: the joints' names in the robot's order (default the FR3 URDF's).
        limits: safety limits (default: abort past 0.25 rad; the FR3's 87/12 N m and
            1000 N m/s).
        homing: homing options (gains default to :data:`HOMING_KP`, :data:`HOMING_KD`).
        collision_thresholds: ``(lower_torque (7,), upper_torque (7,), lower_force (6,),
            upper_force (6,))`` for ``set_collision_behavior`` [N m], [N]; ``None``: the
            robot's own.

    Raises:
        RobotError: pylibfranka is missing, or the robot cannot be reached.
        InputError: a bad argument.
    """

    def __init__(
        self,
        host: str,
        *,
        realtime: Literal["enforce", "ignore"] = "enforce",
        kp: ArrayLike = (100.0, 100.0, 100.0, 100.0, 40.0, 30.0, 10.0),
        kd: ArrayLike = (10.0, 10.0, 10.0, 10.0, 4.0, 3.0, 1.0),
        joint_names: tuple[str, ...] = FR3_JOINTS,
        limits: SafetyLimits | None = None,
        homing: HomingOptions | None = None,
        collision_thresholds: tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike] | None = None,
    ) -> None:
        if realtime not in REALTIME:
            raise InputError(
                f"realtime: expected 'enforce' or 'ignore', got {realtime!r}", "realtime"
            )
        if len(tuple(joint_names)) != 7:
            raise InputError(
                f"joint_names: a Franka has 7 joints, got {list(joint_names)}", "joint_names"
            )
        limits = limits or SafetyLimits()
        super().__init__(
            tuple(joint_names), kp, kd, FR3_TORQUE_LIMIT, limits, homing,
            (HOMING_KP, HOMING_KD), 1e-3,
        )  # fmt: skip
        self.host = str(host)
        self._pf = pf = import_pylibfranka()
        config = pf.RealtimeConfig.kEnforce if realtime == "enforce" else pf.RealtimeConfig.kIgnore
        try:
            self.robot: Any = pf.Robot(self.host, config)
        except Exception as exc:  # NetworkException, RealtimeException, IncompatibleVersion
            raise RobotError(
                f"host: cannot connect to the Franka at {self.host}: {exc}", "host"
            ) from None
        self._needs_recovery = True
        self._closed = False
        if collision_thresholds is not None:
            self.set_collision_behavior(*collision_thresholds)

    def set_collision_behavior(
        self, lower_torque: ArrayLike, upper_torque: ArrayLike, lower_force: ArrayLike,
        upper_force: ArrayLike,
    ) -> None:  # fmt: skip
        """The robot's collision (reflex) thresholds: joint torques [N m] ``(7,)``, Cartesian
        forces and moments [N], [N m] ``(6,)``."""
        args = []
        named = (("lower_torque", lower_torque, 7), ("upper_torque", upper_torque, 7),
                 ("lower_force", lower_force, 6), ("upper_force", upper_force, 6))  # fmt: skip
        for name, x, n in named:
            a = np.asarray(x, dtype=np.float64).reshape(-1)
            if a.shape != (n,) or not np.all(np.isfinite(a)) or np.any(a <= 0):
                raise InputError(
                    f"collision_thresholds: {name}: expected {n} values > 0, got {x!r}",
                    "collision_thresholds",
                )
            args.append(a.tolist())
        self._call("set_collision_behavior", lambda: self.robot.set_collision_behavior(*args))

    def _call(self, what: str, fn: Any) -> Any:
        try:
            return fn()
        except self._pf.NetworkException as exc:
            raise RobotError(
                f"{what}: the connection to {self.host} broke: {exc}", "host"
            ) from None
        except (self._pf.CommandException, self._pf.ControlException) as exc:
            raise RobotError(f"{what}: the robot refused: {exc}", "host") from None

    def _recover(self) -> None:
        if self._closed:
            raise RobotError(f"FrankaRunner({self.host!r}) is closed", "host")
        if self._needs_recovery:
            self._call("automatic_error_recovery", self.robot.automatic_error_recovery)
            self._needs_recovery = False

    def _read_q(self) -> FloatArray:
        self._recover()
        state = self._call("read_once", self.robot.read_once)
        return np.array(state.q, dtype=np.float64)

    def _execute(self, loop: TorqueLoop, what: str, interrupts: Interrupts) -> None:
        pf = self._pf
        cycle = self.cycle
        cmd = pf.Torques([0.0] * 7)
        k = 0
        ctl: Any = None
        try:
            ctl = self.robot.start_torque_control()
            state, _ = ctl.readOnce()
            t0 = state.time.to_sec()
            missed = 0
            while True:
                t = state.time.to_sec() - t0
                status = loop.step(t, state.q, state.dq, state.tau_J, missed)
                k = loop.i
                if status == CONTINUE and not interrupts.hit:
                    cmd.tau_J = loop.tau
                    ctl.writeOnce(cmd)
                    state, period = ctl.readOnce()
                    missed = max(int(period.to_sec() / cycle + 0.5) - 1, 0)
                    continue
                if status != CONTINUE:  # the end, or the bound passed: stop at once
                    cmd.tau_J = loop.tau if status != ABORT else [0.0] * 7
                else:
                    cmd.tau_J = [0.0] * 7
                cmd.motion_finished = True
                ctl.writeOnce(cmd)
                break
        except pf.NetworkException as exc:
            self._needs_recovery = True
            raise TrialAborted(
                f"{what} aborted: network error at cycle {k}: {exc}", "network", k
            ) from None
        except (pf.ControlException, pf.CommandException) as exc:
            self._needs_recovery = True
            text = str(exc)
            cause = "reflex" if "reflex" in text.lower() else "control"
            raise TrialAborted(
                f"{what} aborted: the robot stopped ({cause}) at cycle {k}: {text}", cause, k
            ) from None
        finally:
            ctl = None  # ends the motion's hold on the robot, also while the exception lives
        if status == ABORT:
            self._needs_recovery = True
            raise self.tracking_abort(loop, what)
        if interrupts.hit:
            self._needs_recovery = True
            raise self.interrupt_abort(loop, what, interrupts.hit)

    def close(self) -> None:
        """Stop any motion and drop the connection (safe to call twice)."""
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(Exception):  # closing: the robot may already be gone
            self.robot.stop()
        del self.robot
