"""``twolink-ilc session run``: a session's trials on the robot itself.

::

    twolink-ilc session run DIR --franka HOST [--trials K] [--retries N]
        [--realtime enforce|ignore]
        [--tracking-bound RAD] [--torque-limit NM,...] [--torque-rate NM_S]
        [--collision-torque NM,... --collision-force N,...]
        [--homing-kp KP,...] [--homing-kd KD,...] [--homing-speed RAD_S]
        [--homing-min-duration S] [--homing-q-tol RAD] [--homing-v-tol RAD_S]
        [--homing-settle S] [--homing-timeout S] [--homing-integral 1/S]

Each trial: the next input, homing to its start, the trial through the robot's client
(:class:`~twolink_pin.robots.franka.FrankaRunner`), recorded; one line per trial (RMS, max
error, missed cycles, clipped samples). A trial that lost samples (more than 50 control cycles in
a row without one) is run again, up to ``--retries`` times, with one line saying so. An aborted
trial prints one line naming the cause and
the sample, is not recorded, and ends the command with status 1; the session stays at its last
committed trial (also after a kill at any instant). Every limit and homing flag left out keeps
the safe default of :class:`~twolink_pin.robots.runner.SafetyLimits` and
:class:`~twolink_pin.robots.runner.HomingOptions`; a bad value is refused, naming the flag,
before the robot is contacted.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from twolink_pin.cli._common import check_number, parse_numbers
from twolink_pin.exceptions import InputError

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.robots.runner import HomingOptions, SafetyLimits

__all__ = ["add_run_parser", "robot_options", "run_run"]

#: ``HomingOptions`` fields set by a scalar flag: (field, flag, strict (> 0, else >= 0))
_HOMING_SCALARS = (
    ("speed", "--homing-speed", True), ("min_duration", "--homing-min-duration", True),
    ("q_tol", "--homing-q-tol", True), ("v_tol", "--homing-v-tol", True),
    ("settle", "--homing-settle", True), ("timeout", "--homing-timeout", True),
    ("integral", "--homing-integral", False),
)  # fmt: skip
#: collision thresholds: lower and upper joint torques, lower and upper Cartesian forces
Thresholds = tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...]]
#: a Franka's ``set_collision_behavior``: joint torques (one per joint), Cartesian force and
#: moment (six)
_CARTESIAN = 6


def add_run_parser(sub: Any) -> None:
    """Register ``session run``."""
    run = sub.add_parser("run", help="run the next trials on the robot itself and record them")
    run.add_argument("dir", type=Path, metavar="DIR")
    run.add_argument("--franka", required=True, metavar="HOST",
                     help="a Franka (FR3, Panda) through libfranka at this address (the FCI's, "
                     "or 127.0.0.1 for franky-sim)")  # fmt: skip
    run.add_argument("--trials", type=int, default=1, help="how many trials (default 1)")
    run.add_argument("--retries", type=int, default=None, metavar="N",
                     help="run a trial that lost samples (more than 50 control cycles in a "
                     "row) again, up to N times (default 1); each is noted in "
                     "robot_aborts.json")  # fmt: skip
    run.add_argument("--realtime", choices=("enforce", "ignore"), default="enforce",
                     help="libfranka's real-time check: enforce (a real robot, a real-time "
                     "kernel; default) or ignore (a simulator)")  # fmt: skip
    safety = run.add_argument_group("safety limits (defaults: the robot's own, see docs/robots.md)")
    safety.add_argument("--tracking-bound", type=float, default=None, metavar="RAD",
                        help="abort a trial whose tracking error passes this [rad] "
                        "(default 0.25)")  # fmt: skip
    safety.add_argument("--torque-limit", type=parse_numbers, default=None, metavar="NM,...",
                        help="clip every command to these torques [N m], one or one per joint "
                        "(default the robot's: 87,87,87,87,12,12,12 on an FR3)")  # fmt: skip
    safety.add_argument("--torque-rate", type=float, default=None, metavar="NM_S",
                        help="clip every command's rate of change to this [N m/s] "
                        "(default 1000)")  # fmt: skip
    safety.add_argument("--collision-torque", type=parse_numbers, default=None, metavar="NM,...",
                        help="the robot's joint-torque reflex thresholds [N m], one or one "
                        "per joint (with --collision-force; default: the robot's "
                        "configuration)")  # fmt: skip
    safety.add_argument("--collision-force", type=parse_numbers, default=None, metavar="N,...",
                        help="the robot's Cartesian force/moment reflex thresholds [N], [N m], "
                        "one or six (with --collision-torque)")  # fmt: skip
    homing = run.add_argument_group("homing (the move to each trial's start, then settling)")
    homing.add_argument("--homing-kp", type=parse_numbers, default=None, metavar="KP,...",
                        help="homing PD gains [N m/rad], one or one per joint (default the "
                        "runner's: 600 on joints 1-4 of an FR3)")  # fmt: skip
    homing.add_argument("--homing-kd", type=parse_numbers, default=None, metavar="KD,...",
                        help="homing PD gains [N m s/rad], one or one per joint")  # fmt: skip
    homing.add_argument("--homing-speed", type=float, default=None, metavar="RAD_S",
                        help="peak joint speed of the move [rad/s] (default 0.5)")  # fmt: skip
    homing.add_argument("--homing-min-duration", type=float, default=None, metavar="S",
                        help="shortest move [s] (default 1)")  # fmt: skip
    homing.add_argument("--homing-q-tol", type=float, default=None, metavar="RAD",
                        help="settled when every joint is this close to the start [rad] "
                        "(default 5e-4) ...")  # fmt: skip
    homing.add_argument("--homing-v-tol", type=float, default=None, metavar="RAD_S",
                        help="... and this slow [rad/s] (default 5e-3) ...")  # fmt: skip
    homing.add_argument("--homing-settle", type=float, default=None, metavar="S",
                        help="... for this long [s] (default 0.2)")  # fmt: skip
    homing.add_argument("--homing-timeout", type=float, default=None, metavar="S",
                        help="give up when not settled this long after the move [s] "
                        "(default 10)")  # fmt: skip
    homing.add_argument("--homing-integral", type=float, default=None, metavar="1/S",
                        help="integral action while settling [1/s] (default 0: none)")  # fmt: skip
    run.set_defaults(func=run_run)


def _per_joint(flag: str, values: tuple[float, ...] | None, n: int) -> tuple[float, ...] | None:
    """``values`` as ``n`` finite numbers > 0 (one value is repeated), or ``None``."""
    if values is None:
        return None
    if len(values) not in (1, n):
        raise InputError(f"{flag}: expected 1 or {n} values, got {len(values)}", flag)
    for v in values:
        check_number(flag, v, strict=True)
    return values * n if len(values) == 1 else values


def robot_options(
    args: argparse.Namespace, n_joints: int
) -> tuple[SafetyLimits, HomingOptions, Thresholds | None]:
    """The runner's limits, homing options and collision thresholds from ``session run``'s
    flags, for a robot of ``n_joints`` joints; a flag left out keeps the default.

    Returns:
        ``(limits, homing, collision_thresholds)``; the thresholds are ``(lower_torque,
        upper_torque, lower_force, upper_force)`` (the lower ones equal to the upper), or
        ``None`` (the robot's own).

    Raises:
        InputError: a bad value, naming its flag.
    """
    from twolink_pin.robots.runner import HomingOptions, SafetyLimits

    check_number("--tracking-bound", args.tracking_bound, strict=True)
    check_number("--torque-rate", args.torque_rate, strict=True)
    limits: dict[str, Any] = {"torque": _per_joint("--torque-limit", args.torque_limit, n_joints)}
    if args.tracking_bound is not None:
        limits["tracking_error"] = args.tracking_bound
    if args.torque_rate is not None:
        limits["torque_rate"] = args.torque_rate
    homing: dict[str, Any] = {
        "kp": _per_joint("--homing-kp", args.homing_kp, n_joints),
        "kd": _per_joint("--homing-kd", args.homing_kd, n_joints),
    }
    for name, flag, strict in _HOMING_SCALARS:
        value = getattr(args, f"homing_{name}")
        check_number(flag, value, strict=strict)
        if value is not None:
            homing[name] = value
    torque, force = args.collision_torque, args.collision_force
    collision: Thresholds | None = None
    if (torque is None) != (force is None):
        given, missing = (
            ("--collision-torque", "--collision-force")
            if force is None
            else ("--collision-force", "--collision-torque")
        )
        raise InputError(
            f"{given}: expected {missing} too (the robot takes both thresholds at once)", given
        )
    if torque is not None:
        t = _per_joint("--collision-torque", torque, n_joints)
        f = _per_joint("--collision-force", force, _CARTESIAN)
        assert t is not None and f is not None
        collision = (t, t, f, f)
    return SafetyLimits(**limits), HomingOptions(**homing), collision


def run_run(args: argparse.Namespace) -> int:
    """``session run``: ``--trials`` trials on the robot."""
    from twolink_pin.cli._session_open import open_session
    from twolink_pin.robots.franka import FrankaRunner
    from twolink_pin.robots.session_run import RETRIES, run_session_trials

    retries = RETRIES if args.retries is None else args.retries
    if retries < 0:
        raise InputError(f"--retries: expected an integer >= 0, got {retries}", "--retries")
    with open_session(args.dir, writable=True) as session:
        limits, homing, collision = robot_options(args, len(session.joint_names))
        kp, kd = session.plan.gains
        runner = FrankaRunner(
            args.franka, realtime=args.realtime, kp=kp, kd=kd,
            joint_names=session.joint_names, limits=limits, homing=homing,
            collision_thresholds=collision,
        )  # fmt: skip
        try:
            run_session_trials(
                session, runner, args.trials, lambda line: print(line, flush=True),
                retries=retries,
            )  # fmt: skip
        finally:
            runner.close()
    return 0
