"""``twolink-ilc session run``: a session's trials on the robot itself.

::

    twolink-ilc session run DIR --franka HOST [--trials K] [--realtime enforce|ignore]

Each trial: the next input, homing to its start, the trial through the robot's client
(:class:`~twolink_pin.robots.franka.FrankaRunner`), recorded; one line per trial (RMS, max
error, missed cycles, clipped samples). An aborted trial prints one line naming the cause and
the sample, is not recorded, and ends the command with status 1; the session stays at its last
committed trial (also after a kill at any instant).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["add_run_parser", "run_run"]


def add_run_parser(sub: Any) -> None:
    """Register ``session run``."""
    run = sub.add_parser("run", help="run the next trials on the robot itself and record them")
    run.add_argument("dir", type=Path, metavar="DIR")
    run.add_argument("--franka", required=True, metavar="HOST",
                     help="a Franka (FR3, Panda) through libfranka at this address (the FCI's, "
                     "or 127.0.0.1 for franky-sim)")  # fmt: skip
    run.add_argument("--trials", type=int, default=1, help="how many trials (default 1)")
    run.add_argument("--realtime", choices=("enforce", "ignore"), default="enforce",
                     help="libfranka's real-time check: enforce (a real robot, a real-time "
                     "kernel; default) or ignore (a simulator)")  # fmt: skip
    run.add_argument("--tracking-bound", type=float, default=None, metavar="RAD",
                     help="abort a trial whose tracking error passes this [rad] "
                     "(default 0.25)")  # fmt: skip
    run.set_defaults(func=run_run)


def run_run(args: argparse.Namespace) -> int:
    """``session run``: ``--trials`` trials on the robot."""
    from twolink_pin.cli._session_open import open_session
    from twolink_pin.robots.franka import FrankaRunner
    from twolink_pin.robots.runner import SafetyLimits
    from twolink_pin.robots.session_run import run_session_trials

    limits = SafetyLimits() if args.tracking_bound is None else SafetyLimits(args.tracking_bound)
    with open_session(args.dir, writable=True) as session:
        kp, kd = session.plan.gains
        runner = FrankaRunner(
            args.franka, realtime=args.realtime, kp=kp, kd=kd,
            joint_names=session.joint_names, limits=limits,
        )  # fmt: skip
        try:
            run_session_trials(session, runner, args.trials, lambda line: print(line, flush=True))
        finally:
            runner.close()
    return 0
