"""Trials on the robot itself, through the robot's own client.

- :mod:`~twolink_pin.robots.runner`: the :class:`TrialRunner` protocol (``home``, ``run``,
  ``close``), :class:`SafetyLimits`, :class:`HomingOptions`, :class:`RobotLog`;
- :mod:`~twolink_pin.robots.torque_loop`: the 1 kHz torque law, its clipping and its log;
- :mod:`~twolink_pin.robots.homing`: the homing move and settling;
- :mod:`~twolink_pin.robots.loop_runner`: what every runner shares (:class:`LoopRunner`);
- :mod:`~twolink_pin.robots.franka`: :class:`~twolink_pin.robots.franka.FrankaRunner`
  (libfranka; the optional extra ``franka``, imported only when used);
- :mod:`~twolink_pin.robots.simulated`: :class:`SimulatedRunner`, the library's arm as a robot;
- :mod:`~twolink_pin.robots.session_run`: :func:`run_session_trials`, a session's trials
  through a runner (``twolink-ilc session run``).

docs/robots.md: running on a real FR3, and against franky-sim.
"""

from twolink_pin.robots.loop_runner import LoopRunner
from twolink_pin.robots.runner import HomingOptions, RobotLog, SafetyLimits, TrialRunner
from twolink_pin.robots.simulated import SimulatedRunner

__all__ = [
    "HomingOptions",
    "LoopRunner",
    "RobotLog",
    "SafetyLimits",
    "SimulatedRunner",
    "TrialRunner",
]
