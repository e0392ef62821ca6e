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

A trial that ran to its end but lost samples (a stretch of more than :data:`ROBOT_MAX_GAP`
control cycles the robot reports as missed: a client kept off the CPU, a congested link) cannot
be learned from; it is noted in ``robot_aborts.json`` with the cause ``"lost-samples"`` and, up
to ``retries`` times, the same input is homed and run again (nothing was learned, so the next
input is still the same one). A trial that still loses samples after that is refused by
``record`` with its one-line error (the gap, where), the session's trials unchanged.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from twolink_pin._validation import as_int
from twolink_pin.exceptions import TrialAborted
from twolink_pin.session.robot_aborts import append_abort

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.robots.runner import RobotLog, TrialRunner
    from twolink_pin.session.history import TrialOutcome
    from twolink_pin.session.learning_session import LearningSession

__all__ = [
    "LOST_SAMPLES",
    "RETRIES",
    "ROBOT_LOG",
    "ROBOT_MAX_GAP",
    "RobotTrial",
    "longest_gap",
    "run_session_trials",
]

#: The file of a trial that holds its robot log.
ROBOT_LOG = "robot_log.npz"
#: the longest stretch of missed control cycles a robot trial may hold, in sample periods, before
#: it is refused: the robot holds its last command through them, the runner logs each one
#: (``RobotLog.missed``), and the session's resampling interpolates over them; an external log's
#: limit is 5 (a busy client against franky-sim misses a few in a row)
ROBOT_MAX_GAP = 50.0
#: how many times a trial that lost samples is run again, by default
RETRIES = 1
#: the cause noted in ``robot_aborts.json`` for a trial that lost samples
LOST_SAMPLES = "lost-samples"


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
    *,
    retries: int = RETRIES,
) -> list[RobotTrial]:
    """Run ``trials`` trials of ``session`` on ``runner``: next -> home -> run -> record.

    Args:
        session: a writable session.
        runner: the robot.
        trials: how many, >= 1.
        progress: called with one line per recorded trial (:meth:`RobotTrial.line`), and one
            per trial run again for lost samples.
        retries: how many times a trial that lost samples (see the module) is run again,
            >= 0.

    Returns:
        The recorded trials.

    Raises:
        TrialAborted: a trial stopped on the robot; it is not recorded (its abort is noted in
            the session's ``robot_aborts.json``).
        RobotError: homing failed, or the robot cannot be driven.
        TrialLogError: a trial lost samples ``retries + 1`` times running; the last is not
            recorded.
    """
    count = as_int("trials", trials, minimum=1)
    again = as_int("retries", retries, minimum=0)
    done: list[RobotTrial] = []
    for _ in range(count):
        ff = session.next_input()
        for attempt in range(again + 1):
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
            gap = longest_gap(log)
            if gap <= ROBOT_MAX_GAP:
                break
            last = attempt == again
            message = (
                f"trial {session.n_trials + 1}: a gap of {gap:.3g} sample periods in its log "
                f"(more than {ROBOT_MAX_GAP:g}: samples were lost): not recorded"
                + ("" if last else f", run again ({attempt + 1} of {again})")
            )
            append_abort(session.directory, {
                "before_trial": session.n_trials + 1, "stage": "trial", "cause": LOST_SAMPLES,
                "sample": int(np.argmax(np.diff(log.t))) + 1, "message": message,
                "robot": log.summary(),
            })  # fmt: skip
            if last:
                break  # record refuses it with the gap and where
            if progress is not None:
                progress(message)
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


def longest_gap(log: RobotLog) -> float:
    """The longest step between two of the log's time stamps, in median sample periods (1: no
    sample lost; the rule ``record``'s ``max_gap`` applies)."""
    if log.t.shape[0] < 3:
        return 1.0
    steps = np.diff(log.t)
    period = float(np.median(steps))
    return float(steps.max() / period) if period > 0 else 1.0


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
