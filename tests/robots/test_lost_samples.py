"""A robot trial that lost samples (a stretch of control cycles without one, as a client kept off
the CPU against franky-sim shows) is noted in ``robot_aborts.json``, not recorded, and run
again up to ``retries`` times; one that still loses them is refused by ``record`` with the gap
and where, the session's trials unchanged. A SimulatedRunner whose logs lose samples on demand
stands in for the robot: no server."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from twolink_pin import ILCSetup
from twolink_pin.exceptions import InputError, TrialLogError
from twolink_pin.robots import SimulatedRunner
from twolink_pin.robots.runner import RobotLog
from twolink_pin.robots.session_run import LOST_SAMPLES, longest_gap, run_session_trials
from twolink_pin.session.learning_session import LearningSession
from twolink_pin.session.robot_aborts import read_aborts

SETUP = ILCSetup(horizon=0.3, dt=0.002, u0="model")
LOST = slice(40, 100)  # 60 cycles of the 1 ms loop: more than ROBOT_MAX_GAP = 50


class LossyRunner:
    """A SimulatedRunner whose first ``lose`` trials each lose the cycles ``LOST``."""

    def __init__(self, inner: SimulatedRunner, lose: int) -> None:
        self.inner, self.lose, self.runs = inner, lose, 0
        self._log: RobotLog | None = None

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.inner.joint_names

    @property
    def last_log(self) -> RobotLog | None:
        return self._log

    def home(self, q_start: Any) -> tuple[float, float]:
        return self.inner.home(q_start)

    def run(self, feedforward: Any) -> Any:
        self.runs += 1
        measured = self.inner.run(feedforward)
        log = self.inner.last_log
        assert log is not None
        if self.runs > self.lose:
            self._log = log
            return measured
        keep = np.ones(log.n_cycles, dtype=bool)
        keep[LOST] = False
        missed = log.missed.copy()
        missed[LOST.stop] += LOST.stop - LOST.start
        cut = {k: getattr(log, k)[keep] for k in ("t", "q", "dq", "tau_cmd", "tau_measured",
                                                  "clipped")}  # fmt: skip
        self._log = dataclasses.replace(log, missed=missed[keep], **cut)
        return self._log.measured_trial("LossyRunner")

    def close(self) -> None:
        self.inner.close()


def lossy(session: LearningSession, lose: int) -> LossyRunner:
    arm = session.setup.arms()[0]
    kp, kd = session.plan.gains
    return LossyRunner(SimulatedRunner(arm, kp, kd, gravity_compensated=False), lose)


def test_a_trial_that_lost_samples_is_noted_and_run_again(tmp_path: Path) -> None:
    lines: list[str] = []
    with LearningSession.create(tmp_path / "s", SETUP) as session:
        robot = lossy(session, lose=2)
        done = run_session_trials(session, robot, 2, lines.append, retries=2)
        assert robot.runs == 4 and session.n_trials == 2
        assert longest_gap(done[0].log) < 1.5  # the one recorded lost nothing
        aborts = read_aborts(session.directory)
    assert [a["cause"] for a in aborts] == [LOST_SAMPLES, LOST_SAMPLES]
    assert [a["before_trial"] for a in aborts] == [1, 1]
    assert all(a["sample"] == LOST.start for a in aborts)
    assert re.fullmatch(
        r"trial 1: a gap of 61 sample periods in its log \(more than 50: samples were lost\): "
        r"not recorded, run again \(1 of 2\)",
        lines[0],
    ), lines[0]
    assert lines[1].endswith("run again (2 of 2)")
    assert [line.split(":")[0] for line in lines[2:]] == ["trial 1", "trial 2"]


def test_one_that_loses_them_every_time_is_refused(tmp_path: Path) -> None:
    d = tmp_path / "s"
    with LearningSession.create(d, SETUP) as session:
        run_session_trials(session, lossy(session, lose=0), 1)
        manifest = (d / "manifest.json").read_bytes()
        robot = lossy(session, lose=5)
        with pytest.raises(TrialLogError, match=r"more than max_gap=50 sample periods .* "
                                                r"samples were lost"):  # fmt: skip
            run_session_trials(session, robot, 1, retries=1)
        assert robot.runs == 2 and session.n_trials == 1
        aborts = read_aborts(d)
    assert (d / "manifest.json").read_bytes() == manifest
    assert [a["message"].endswith("not recorded") for a in aborts] == [False, True]
    assert [a["before_trial"] for a in aborts] == [2, 2]


def test_no_retries_refuses_at_once_and_a_bad_count_is_named(tmp_path: Path) -> None:
    with LearningSession.create(tmp_path / "s", SETUP) as session:
        robot = lossy(session, lose=1)
        with pytest.raises(TrialLogError, match=r"samples were lost"):
            run_session_trials(session, robot, 1, retries=0)
        assert robot.runs == 1
        with pytest.raises(InputError, match=r"retries: expected an integer >= 0, got -1"):
            run_session_trials(session, robot, 1, retries=-1)
