"""A learning session's trials on a robot: :func:`run_session_trials`.

Each trial is the session's next input, a homing move to its start, the trial on the robot
through a :class:`~twolink_pin.robots.runner.TrialRunner`, and
:meth:`LearningSession.record <twolink_pin.session.learning_session.LearningSession.record>` of
the measured trial (its whole :class:`~twolink_pin.robots.runner.RobotLog` committed with it as
``robot_log.npz``, the log's figures in the manifest meta under ``"robot"``). The store commits
each trial atomically, so a kill at any instant leaves the session at its last committed trial;
an aborted trial (:class:`~twolink_pin.exceptions.TrialAborted`) is not recorded and the
exception goes to the caller, the session's trials unchanged; the abort (its stage, cause,
sample, message and robot figures) is added to the session's ``robot_aborts.json``
(:mod:`~twolink_pin.session.robot_aborts`), which ``session status`` lists.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from twolink_pin._validation import as_int
from twolink_pin.exceptions import TrialAborted
from twolink_pin.session.robot_aborts import append_abort

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.robots.runner import RobotLog, TrialRunner
    from twolink_pin.session.history import TrialOutcome
    from twolink_pin.session.learning_session import LearningSession

__all__ = ["ROBOT_LOG", "RobotTrial", "run_session_trials"]

#: The file of a trial that holds its robot log.
ROBOT_LOG = "robot_log.npz"
#: the longest stretch of missed control cycles a robot trial may hold, in sample periods, before
#: it is refused: the robot holds its last command through them, the runner logs each one
#: (``RobotLog.missed``), and the session's resampling interpolates over them; an external log's
#: limit is 5 (a busy client against franky-sim misses a few in a row)
ROBOT_MAX_GAP = 50.0


@dataclass(frozen=True)
class RobotTrial:
    """One trial run on the robot and recorded.

    Attributes:
        outcome: the session's :class:`~twolink_pin.session.history.TrialOutcome`.
        log: the runner's :class:`~twolink_pin.robots.runner.RobotLog` of it.
    """

    outcome: TrialOutcome
    log: RobotLog

    def line(self) -> str:
        """``trial k: rms ... rad, max ... rad, missed cycles m, clipped samples c`` (the
        joints' unit: :attr:`TrialOutcome.unit <twolink_pin.session.history.TrialOutcome>`)."""
        o, log = self.outcome, self.log
        return (
            f"trial {o.index}: rms {o.rms_error:.4g} {o.unit}, max {o.max_error:.4g} {o.unit}, "
            f"missed cycles {log.missed_cycles}, clipped samples {log.clipped_samples}"
        )


def run_session_trials(
    session: LearningSession,
    runner: TrialRunner,
    trials: int,
    progress: Callable[[str], None] | None = None,
) -> list[RobotTrial]:
    """Run ``trials`` trials of ``session`` on ``runner``: next -> home -> run -> record.

    Args:
        session: a writable session.
        runner: the robot.
        trials: how many, >= 1.
        progress: called with one line per recorded trial (:meth:`RobotTrial.line`).

    Returns:
        The recorded trials.

    Raises:
        TrialAborted: a trial stopped on the robot; it is not recorded (its abort is noted in
            the session's ``robot_aborts.json``).
        RobotError: homing failed, or the robot cannot be driven.
    """
    count = as_int("trials", trials, minimum=1)
    done: list[RobotTrial] = []
    for _ in range(count):
        ff = session.next_input()
        stage = "homing"
        try:
            runner.home(ff.q_ref[0])
            stage = "trial"
            measured = runner.run(ff)
        except TrialAborted as exc:
            _note_abort(session, runner, stage, exc)
            raise
        log = runner.last_log
        assert log is not None
        outcome = session.record(
            measured,
            attachments={ROBOT_LOG: log.to_npz_bytes()},
            extra_meta={"robot": log.summary()},
            max_gap=ROBOT_MAX_GAP,
        )
        result = RobotTrial(outcome, log)
        done.append(result)
        if progress is not None:
            progress(result.line())
    return done


def _note_abort(
    session: LearningSession, runner: TrialRunner, stage: str, exc: TrialAborted
) -> None:
    """Add the abort to the session's ``robot_aborts.json``."""
    entry: dict[str, object] = {
        "before_trial": session.n_trials + 1, "stage": stage, "cause": exc.cause,
        "sample": exc.sample, "message": str(exc),
    }  # fmt: skip
    log = runner.last_log
    if stage == "trial" and log is not None:
        entry["robot"] = log.summary()
    append_abort(session.directory, entry)
