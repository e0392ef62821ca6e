"""``session status`` shows what the robot reported of each trial run through a runner (the
homing residual, missed cycles, clipped samples) and the trials it aborted (stage, cause,
sample, message), which are never recorded. A SimulatedRunner on the paper arm: no server."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from twolink_pin import ILCSetup
from twolink_pin.cli import main
from twolink_pin.exceptions import SessionStoreError, TrialAborted
from twolink_pin.robots import SafetyLimits, SimulatedRunner
from twolink_pin.robots.session_run import run_session_trials
from twolink_pin.session.learning_session import LearningSession
from twolink_pin.session.report import status
from twolink_pin.session.robot_aborts import ROBOT_ABORTS, read_aborts

SETUP = ILCSetup(horizon=0.3, dt=0.002, u0="model")


def runner(session: LearningSession, bound: float = 0.25) -> SimulatedRunner:
    arm = session.setup.arms()[0]
    q0 = session.next_input().q_ref[0] + 0.02  # homing has something to do
    kp, kd = session.plan.gains
    return SimulatedRunner(
        arm, kp, kd, gravity_compensated=False, q0=q0, limits=SafetyLimits(bound)
    )


def test_status_shows_each_robot_trial_and_each_abort(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = tmp_path / "s"
    with LearningSession.create(d, SETUP) as session:
        done = run_session_trials(session, runner(session), 2)
        manifest = (d / "manifest.json").read_bytes()
        # a tracking bound the zero-error start passes and the trial does not (homing from
        # the trial's start itself is exact)
        tight = runner(session, bound=1e-9)
        tight.q = session.next_input().q_ref[0].copy()
        with pytest.raises(TrialAborted, match=r"^trial aborted: tracking error .* at sample"):
            run_session_trials(session, tight, 1)
        # a homing move that passes its bound at once
        with pytest.raises(TrialAborted, match=r"^homing aborted: tracking error"):
            run_session_trials(session, runner(session, bound=1e-3), 1)
        assert session.n_trials == 2
    assert (d / "manifest.json").read_bytes() == manifest  # nothing recorded

    with LearningSession.open(d, writable=False) as session:
        info = status(session)
    robot = [t["robot"] for t in info["trials"]]
    assert [r["missed_cycles"] for r in robot] == [0, 0]
    for r, trial in zip(robot, done, strict=True):
        assert r["clipped_samples"] == trial.log.clipped_samples
        assert r["home_q_residual"] < 5e-4 and r["home_v_residual"] < 5e-3
        assert r["cycles"] == trial.log.n_cycles
    aborts = info["robot_aborts"]
    assert [(a["before_trial"], a["stage"], a["cause"]) for a in aborts] == [
        (3, "trial", "tracking"), (3, "homing", "tracking"),
    ]  # fmt: skip
    assert aborts[0]["robot"]["cycles"] >= 1 and "robot" not in aborts[1]
    assert aborts[0]["message"].startswith("trial aborted: tracking error")
    assert read_aborts(d) == aborts

    assert main(["session", "status", str(d)]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    # the existing lines stay as they were; the robot's figures follow each trial
    i = next(k for k, ln in enumerate(lines) if ln.startswith("trial 1: rms "))
    assert re.fullmatch(
        r"  on the robot: home residual \S+ rad, \S+ rad/s; missed cycles 0, clipped "
        r"samples \d+; ran to its end",
        lines[i + 1],
    ), out
    assert lines[i + 2].startswith("trial 2: rms ")
    assert re.search(
        r"^aborted before trial 3, trial: tracking at sample \d+: trial aborted: tracking error "
        r".*\(home residual \S+ rad, \S+ rad/s; missed cycles 0, clipped samples \d+\)$",
        out, re.M,
    ), out  # fmt: skip
    assert re.search(r"^aborted before trial 3, homing: tracking at sample \d+: homing aborted",
                     out, re.M), out  # fmt: skip
    assert main(["session", "status", str(d), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["robot_aborts"] == aborts


def test_a_session_never_run_on_a_robot_shows_no_robot_lines(tmp_path: Path) -> None:
    with LearningSession.create(tmp_path / "s", SETUP) as session:
        ff = session.next_input()
        robot = runner(session)
        robot.home(ff.q_ref[0])
        session.record(robot.run(ff))  # recorded as a log, not through run_session_trials
        info = status(session)
    assert info["robot_aborts"] == [] and "robot" not in info["trials"][0]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{", r"robot_aborts\.json: not JSON"),
        ('{"aborts": 3}', r"expected \{'aborts': \[\.\.\.\]\}"),
    ],
)
def test_a_broken_abort_file_is_named(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / ROBOT_ABORTS).write_text(text)
    with pytest.raises(SessionStoreError, match=message):
        read_aborts(tmp_path)
