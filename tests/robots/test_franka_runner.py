"""FrankaRunner against franky-sim (one server for the module), and the TrialRunner contract
on every implementation: homing, a trial's log, torque clipping, the tracking abort."""

from __future__ import annotations

import io
import os
import re
import signal
import sys

import numpy as np
import pytest
from conftest import FINGERS, fr3_urdf, in_motion

from twolink_pin import Arm, ILCSetup, LawSpec
from twolink_pin.exceptions import RobotError, TrialAborted
from twolink_pin.robots import SafetyLimits, SimulatedRunner, TrialRunner
from twolink_pin.robots.franka import FrankaRunner
from twolink_pin.robots.session_run import ROBOT_LOG, run_session_trials
from twolink_pin.session.learning_session import LearningSession

#: the URDF's joint friction is ignored by the model (a ModelWarning on every load)
pytestmark = pytest.mark.filterwarnings("ignore::twolink_pin.exceptions.ModelWarning")


Q_START = (0.0, 0.0, 0.0, -1.57, 0.0, 1.57, 0.785)
KP = (300.0, 300.0, 300.0, 300.0, 100.0, 60.0, 30.0)
#: franky-sim's fr3.xml: armature [kg m^2] of joints 1-4 and 5-7
ARMATURE = (0.195,) * 4 + (0.074,) * 3
KD = (30.0, 30.0, 30.0, 20.0, 6.0, 4.0, 2.0)


def fr3_setup(horizon: float = 0.6, move: float = 0.1) -> ILCSetup:
    """The FR3 (fingers locked), gravity compensated, all seven joints moving."""
    goal = tuple(q + move for q in Q_START)
    return ILCSetup(
        law=LawSpec("model-based"), robot=fr3_urdf(), locked_joints=FINGERS, q_start=Q_START,
        q_goal=goal, horizon=horizon, dt=1e-3, kp=KP, kd=KD, gravity_compensated=True,
    )  # fmt: skip


def franka(host: str, **kwargs: object) -> FrankaRunner:
    return FrankaRunner(host, realtime="ignore", kp=KP, kd=KD, **kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize("kind", ["simulated", "franka"])
def test_every_runner_keeps_the_contract(
    kind: str, request: pytest.FixtureRequest, tmp_path
) -> None:
    setup = fr3_setup()
    if kind == "franka":
        runner: TrialRunner = franka(request.getfixturevalue("franky_server"))
    else:
        # with gravity, and the rotor inertia franky-sim's MuJoCo model gives the joints
        arm = Arm.from_urdf(fr3_urdf(), locked_joints=list(FINGERS)).with_armature(ARMATURE)
        runner = SimulatedRunner(arm, KP, KD, q0=np.array(Q_START) + 0.05)
    assert isinstance(runner, TrialRunner)
    try:
        with LearningSession.create(tmp_path / "s", setup) as session:
            ff = session.next_input()
            q_err, v_err = runner.home(ff.q_ref[0])
            assert q_err < runner.homing.q_tol and v_err < runner.homing.v_tol  # type: ignore[attr-defined]
            trial = runner.run(ff)
            n = ff.t.shape[0]
            log = runner.last_log
            assert log is not None and log.home_residual == (q_err, v_err)
            assert log.n_cycles >= n - log.missed_cycles
            assert trial.t[0] == 0.0 and np.all(np.diff(trial.t) > 0)
            assert trial.t[-1] >= ff.t[-1] - 1e-9  # the log covers the grid
            assert trial.q.shape == (log.n_cycles, 7) and trial.joint_names == ff.joint_names
            # the move happened: the end is near the reference's end, not the start
            assert np.max(np.abs(trial.q[-1] - ff.q_ref[-1])) < 0.02
            outcome = session.record(trial)
            assert outcome.rms_error < 0.02
    finally:
        runner.close()
        runner.close()


def test_torque_clipping_is_logged_per_sample(franky_server: str, tmp_path) -> None:
    limits = SafetyLimits(torque=(4.0,) * 7, torque_rate=300.0)
    runner = franka(franky_server, limits=limits)
    lines: list[str] = []
    try:
        with LearningSession.create(tmp_path / "s", fr3_setup(move=0.2)) as session:
            (done,) = run_session_trials(session, runner, 1, lines.append)
            meta = session.store.trial(1).meta
            saved = np.load(io.BytesIO(session.store.read_bytes(1, ROBOT_LOG)))
    finally:
        runner.close()
    log = done.log
    assert re.fullmatch(
        r"trial 1: rms \S+ rad, max \S+ rad, missed cycles \d+, clipped samples [1-9]\d*",
        lines[0],
    )
    assert np.all(np.abs(log.tau_cmd) <= 4.0 + 1e-12)
    assert log.clipped.any(axis=0).sum() >= 2  # the limit binds on several joints
    # the rate limit: no command moves more than 300 N m/s times the time since the last
    step = np.abs(np.diff(log.tau_cmd, axis=0))
    assert np.all(step <= 300.0 * np.diff(log.t)[:, None] + 1e-9)
    # where a command sits at the limit it was clipped
    at_limit = np.isclose(np.abs(log.tau_cmd), 4.0)
    assert np.all(log.clipped[at_limit])
    assert meta["robot"]["clipped_samples"] == log.clipped_samples > 0
    assert np.array_equal(saved["clipped"], log.clipped)
    assert np.allclose(saved["tau_measured"], log.tau_measured)


def test_a_tracking_error_past_the_bound_aborts_and_nothing_is_learned(
    franky_server: str, tmp_path
) -> None:
    runner = franka(franky_server)
    try:
        with LearningSession.create(tmp_path / "s", fr3_setup(move=0.2)) as session:
            ff = session.next_input()
            runner.home(ff.q_ref[0])
            runner.limits = SafetyLimits(tracking_error=1e-3)  # the trial errs by more
            with pytest.raises(
                TrialAborted,
                match=r"^trial aborted: tracking error \S+ rad > 0\.001 rad on joint \d at "
                r"sample \d+ \(t = \S+ s\)$",
            ) as info:
                runner.run(ff)
            assert info.value.cause == "tracking" and info.value.sample is not None
            assert session.n_trials == 0
            log = runner.last_log
            assert log is not None and log.aborted == "tracking"
            assert log.n_cycles < session.plan.n_samples  # it stopped at once
            # the robot is recovered: the next trial (a sane bound) runs and is recorded
            runner.limits = SafetyLimits()
            run_session_trials(session, runner, 1)
            assert session.n_trials == 1
    finally:
        runner.close()


def test_a_missing_pylibfranka_is_one_error_naming_the_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "pylibfranka", None)
    with pytest.raises(RobotError, match=r"pip install 'twolink-ilc\[franka\]'"):
        FrankaRunner("127.0.0.1", realtime="ignore")


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="realtime: expected 'enforce' or 'ignore'"):
        FrankaRunner("127.0.0.1", realtime="sometimes")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="tracking_error: expected a finite number > 0"):
        SafetyLimits(tracking_error=0.0)


@pytest.mark.parametrize("kind", ["simulated", "franka"])
def test_sigterm_in_mid_trial_stops_the_robot_and_aborts(
    kind: str, request: pytest.FixtureRequest, tmp_path
) -> None:
    setup = fr3_setup(horizon=3.0)
    if kind == "franka":
        runner: TrialRunner = franka(request.getfixturevalue("franky_server"))
    else:
        arm = Arm.from_urdf(fr3_urdf(), locked_joints=list(FINGERS)).with_armature(ARMATURE)
        runner = SimulatedRunner(arm, KP, KD, q0=Q_START)
    stray: list[int] = []  # a SIGTERM outside the motion is recorded, never the run's end
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: stray.append(signum))
    before = signal.getsignal(signal.SIGTERM)
    try:
        with LearningSession.create(tmp_path / "s", setup) as session:
            ff = session.next_input()
            runner.home(ff.q_ref[0])
            # into the motion: the trial lasts >= 3 s (franky-sim), >= 0.15 s (simulated)
            delay = 1.5 if kind == "franka" else 0.05
            sender = in_motion(lambda: os.kill(os.getpid(), signal.SIGTERM), delay)
            try:
                with pytest.raises(
                    TrialAborted, match=r"^trial aborted: interrupted by SIGTERM at sample \d+$"
                ) as info:
                    runner.run(ff)
            finally:
                sender.join()
            assert info.value.cause == "interrupted"
            log = runner.last_log
            assert log is not None and log.aborted == "interrupted"
            assert log.n_cycles < session.plan.n_samples
            assert session.n_trials == 0
        assert signal.getsignal(signal.SIGTERM) is before  # the handler is given back
        assert not stray
    finally:
        signal.signal(signal.SIGTERM, previous)
        runner.close()
