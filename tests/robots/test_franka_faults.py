"""Faults on the robot's side, each with its own franky-sim server: the server killed in
mid-trial (a typed error, the session unchanged), and a collision reflex from low thresholds
followed by the recovery (``reflex_sim.py`` emulates the FR3's reflex, which franky-sim does
not simulate)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import HOST, in_motion, start_server, stop_server
from test_franka_runner import KD, KP, fr3_setup

from twolink_pin.exceptions import TrialAborted
from twolink_pin.robots import HomingOptions
from twolink_pin.robots.franka import FrankaRunner
from twolink_pin.robots.session_run import run_session_trials
from twolink_pin.session.learning_session import LearningSession

#: the URDF's joint friction is ignored by the model (a ModelWarning on every load)
pytestmark = pytest.mark.filterwarnings("ignore::twolink_pin.exceptions.ModelWarning")


LOW = ([1.0] * 7, [2.0] * 7, [5.0] * 6, [10.0] * 6)
HIGH = ([80.0] * 7, [100.0] * 7, [80.0] * 6, [100.0] * 6)


def test_the_server_killed_mid_trial_is_a_network_abort_and_the_session_is_unchanged(
    tmp_path,
) -> None:
    proc = start_server()
    try:
        fast_home = HomingOptions(min_duration=0.05, settle=0.01, q_tol=5e-3, v_tol=5e-2)
        runner = FrankaRunner(HOST, realtime="ignore", kp=KP, kd=KD, homing=fast_home)
        with LearningSession.create(tmp_path / "s", fr3_setup(horizon=3.0)) as session:
            run_session_trials(session, runner, 1)
            manifest = (session.directory / "manifest.json").read_bytes()
            runner.home(session.next_input().q_ref[0])
            killer = in_motion(proc.kill, 1.5)  # into the trial: >= 3 s of robot time
            try:
                with pytest.raises(
                    TrialAborted, match=r"^trial aborted: network error at cycle \d+: "
                ) as info:
                    runner.run(session.next_input())
            finally:
                killer.join()
            assert info.value.cause == "network" and info.value.sample is not None
            assert 0 < info.value.sample < session.plan.n_samples
            assert session.n_trials == 1
        assert (tmp_path / "s" / "manifest.json").read_bytes() == manifest
        with LearningSession.open(tmp_path / "s", writable=False) as again:
            assert again.n_trials == 1
        runner.close()
    finally:
        stop_server(proc)


def test_a_reflex_from_low_collision_thresholds_aborts_then_the_robot_recovers(tmp_path) -> None:
    proc = start_server(reflex=True)
    try:
        runner = FrankaRunner(HOST, realtime="ignore", kp=KP, kd=KD, collision_thresholds=LOW)
        with LearningSession.create(tmp_path / "s", fr3_setup(move=0.2)) as session:
            with pytest.raises(
                TrialAborted,
                match=r"^(homing|trial) aborted: the robot stopped \(reflex\) at cycle \d+: "
                r".*reflex",
            ) as info:
                run_session_trials(session, runner, 1)
            assert info.value.cause == "reflex"
            assert session.n_trials == 0
            runner.set_collision_behavior(*HIGH)
            (done,) = run_session_trials(session, runner, 1)  # recovered, then homed and run
            assert session.n_trials == 1
            assert np.isfinite(done.outcome.rms_error)
        runner.close()
    finally:
        stop_server(proc)
