"""twolink_pin.LearningSession: files-only trials learn as ilc.run does, a reopened session gives
the same inputs, the torque is rebuilt when not logged, history and rollback."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from twolink_pin import ILCSetup, LearningSession
from twolink_pin.exceptions import InputError, SessionLockedError, SessionStoreError
from twolink_pin.session.feedforward_io import read_feedforward, write_feedforward
from twolink_pin.session.stand_in import StandInRobot, simulate_next

#: a short trial on the paper arm learning with the unedited model while the true arm is heavier
SETUP = ILCSetup(
    horizon=0.5, dt=2e-3, trials=10, tol=1e-12, true_params={"m1": 1.3, "m2": 1.2, "payload": 0.2}
)


def _robot(session: LearningSession, **kwargs: object) -> StandInRobot:
    return StandInRobot.for_session(session, **kwargs)  # type: ignore[arg-type]


def test_ten_trials_through_files_only_learn_as_ilc_run(tmp_path: Path) -> None:
    expected = SETUP.run()
    session = LearningSession.create(tmp_path / "s", SETUP)
    robot = _robot(session)
    rms = []
    for k in range(1, 11):
        u_file = write_feedforward(tmp_path / f"u_{k}.csv", session.next_input())
        log = robot.run_file(u_file, tmp_path / f"measured_{k}.csv", trial=k)
        outcome = session.record(log)
        assert outcome.index == k and not outcome.resampled and outcome.tau_from_log
        rms.append(outcome.rms_error)
    np.testing.assert_allclose(rms, expected.rms_error, rtol=0, atol=1e-9)
    assert rms[-1] < 1e-3 * rms[0]
    history = session.history
    assert history.n_trials == 10 and history.inputs.shape == (11, 250, 2)
    np.testing.assert_allclose(history.inputs[:10], expected.u, rtol=0, atol=1e-9)
    np.testing.assert_allclose(history.outputs, expected.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(history.errors, expected.e, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(history.rms_error, rms)
    assert history.sources[0].endswith("measured_1.csv")
    session.close()


def test_reopened_after_every_trial_gives_the_same_inputs(tmp_path: Path) -> None:
    kept = LearningSession.create(tmp_path / "kept", SETUP)
    robot = _robot(kept)
    LearningSession.create(tmp_path / "reopened", SETUP).close()
    for _ in range(3):
        simulate_next(kept, robot)
        with LearningSession.open(tmp_path / "reopened") as session:
            simulate_next(session, robot)
    with LearningSession.open(tmp_path / "reopened", writable=False) as session:
        np.testing.assert_array_equal(session.history.inputs, kept.history.inputs)
        assert session.n_trials == 3
    kept.close()


def test_torque_rebuilt_from_the_pd_loop_when_not_logged(tmp_path: Path) -> None:
    """Noise on the measurements, no tau column: the rebuilt torque is what the loop applied."""
    from twolink_pin import Noise

    noise = Noise(position=1e-4, velocity=1e-3)
    logged = LearningSession.create(tmp_path / "a", SETUP)
    rebuilt = LearningSession.create(tmp_path / "b", SETUP)
    for _ in range(2):
        a = simulate_next(logged, _robot(logged, noise=noise, seed=7))
        b = simulate_next(rebuilt, _robot(rebuilt, noise=noise, seed=7, log_torque=False))
        assert a.tau_from_log and not b.tau_from_log
        np.testing.assert_allclose(b.next_input.tau_ff, a.next_input.tau_ff, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rebuilt.history.torques, logged.history.torques, rtol=0, atol=1e-10)
    logged.close()
    rebuilt.close()


def test_velocity_from_the_angles_when_not_logged(tmp_path: Path) -> None:
    session = LearningSession.create(tmp_path / "s", SETUP)
    outcome = simulate_next(session, _robot(session, log_velocity=False, log_torque=False))
    assert not outcome.v_from_log and not outcome.tau_from_log
    reference = LearningSession.create(tmp_path / "r", SETUP)
    exact = simulate_next(reference, _robot(reference))
    assert outcome.rms_error == pytest.approx(exact.rms_error, rel=1e-12)
    scale = np.abs(exact.next_input.tau_ff).max()
    assert np.abs(outcome.next_input.tau_ff - exact.next_input.tau_ff).max() < 1e-2 * scale
    session.close()
    reference.close()


def test_next_input_is_the_controller_file(tmp_path: Path) -> None:
    session = LearningSession.create(tmp_path / "s", SETUP)
    ff = session.next_input()
    assert ff.joint_names == ("joint1", "joint2") and ff.tau_ff.shape == (250, 2)
    np.testing.assert_array_equal(ff.tau_ff, 0.0)
    np.testing.assert_array_equal(ff.t, np.arange(250) * 2e-3)
    ref = SETUP.make_reference()
    np.testing.assert_array_equal(ff.q_ref, ref.q[:250])
    np.testing.assert_array_equal(ff.v_ref, ref.v[:250])
    stored = read_feedforward(tmp_path / "s" / "trial_0000" / "next_input.csv")
    np.testing.assert_array_equal(stored.q_ref, ff.q_ref)
    model = LearningSession.create(tmp_path / "m", dataclasses.replace(SETUP, u0="model"))
    np.testing.assert_allclose(
        model.next_input().tau_ff, SETUP.inverse_dynamics(SETUP.arms()[1]), rtol=0, atol=1e-12
    )
    session.close()
    model.close()


def test_history_and_rollback(tmp_path: Path) -> None:
    session = LearningSession.create(tmp_path / "s", SETUP)
    robot = _robot(session)
    outcomes = [simulate_next(session, robot) for _ in range(3)]
    assert session.history.rms_error.tolist() == [o.rms_error for o in outcomes]
    session.rollback(1)
    assert session.n_trials == 1
    np.testing.assert_array_equal(session.next_input().tau_ff, outcomes[0].next_input.tau_ff)
    again = simulate_next(session, robot)  # trial 2 again: the same input, the same result
    assert again.index == 2 and again.rms_error == outcomes[1].rms_error
    assert sorted(p.name for p in (tmp_path / "s").iterdir()) == [
        ".lock", "config.json", "manifest.json", "trial_0000", "trial_0001", "trial_0002",
    ]  # fmt: skip
    with pytest.raises(InputError, match="index: expected a trial number from 0 to 2"):
        session.rollback(5)
    session.close()


def test_a_second_writer_is_refused_and_readers_change_nothing(tmp_path: Path) -> None:
    session = LearningSession.create(tmp_path / "s", SETUP)
    with pytest.raises(SessionLockedError, match="is locked by process"):
        LearningSession.open(tmp_path / "s")
    reader = LearningSession.open(tmp_path / "s", writable=False)
    log = _robot(session).run_file(
        write_feedforward(tmp_path / "u.csv", reader.next_input()), tmp_path / "m.csv"
    )
    with pytest.raises(SessionStoreError, match="opened read-only"):
        reader.record(log)
    session.record(log)
    assert reader.n_trials == 0  # a reader sees the state it opened at
    assert LearningSession.open(tmp_path / "s", writable=False).n_trials == 1
    session.close()
    LearningSession.open(tmp_path / "s").close()  # the lock is free again


def test_create_refuses_what_a_session_cannot_learn_on(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="expected plant 'nonlinear'"):
        LearningSession.create(
            tmp_path / "a", dataclasses.replace(SETUP, plant="linear", law=_law("norm-optimal"))
        )
    with pytest.raises(InputError, match="feedback_mode: expected 'sampled' or 'continuous'"):
        LearningSession.create(tmp_path / "b", SETUP, feedback_mode="fast")
    with pytest.raises(InputError, match=r"u0: expected shape \(250, 2\)"):
        LearningSession.create(tmp_path / "c", SETUP, u0=np.zeros((10, 2)))
    with pytest.raises(InputError, match="dt, kd: the sampled PD feedback"):
        LearningSession.create(tmp_path / "d", dataclasses.replace(SETUP, dt=0.05, horizon=2.0))
    assert not any((tmp_path / name).exists() for name in "abcd")  # nothing written
    LearningSession.create(tmp_path / "e", SETUP).close()
    with pytest.raises(SessionStoreError, match="already holds a session"):
        LearningSession.create(tmp_path / "e", SETUP)


def test_open_refuses_a_configuration_it_would_read_differently(tmp_path: Path) -> None:
    LearningSession.create(tmp_path / "s", SETUP).close()
    with pytest.raises(SessionStoreError, match="not a session directory"):
        LearningSession.open(tmp_path)
    config = json.loads((tmp_path / "s" / "config.json").read_text())
    assert config["setup"]["horizon"] == 0.5 and config["joint_names"] == ["joint1", "joint2"]
    from twolink_pin.session.setup_config import setup_from_dict

    config["setup"]["colour"] = "red"
    with pytest.raises(SessionStoreError, match="keys this version of twolink-ilc does not know"):
        setup_from_dict(config["setup"])


def test_every_law_runs_in_a_session(tmp_path: Path) -> None:
    for name in ("p", "pd", "norm-optimal"):
        setup = dataclasses.replace(SETUP, law=_law(name))
        expected = setup.run()
        with LearningSession.create(tmp_path / name, setup) as session:
            robot = _robot(session)
            rms = [simulate_next(session, robot).rms_error for _ in range(3)]
        np.testing.assert_allclose(rms, expected.rms_error[:3], rtol=0, atol=1e-9)


def _law(name: str) -> object:
    from twolink_pin import LawSpec

    return LawSpec(name=name)


def test_a_continuous_pd_loop_learns_as_ilc_run_on_that_loop(tmp_path: Path) -> None:
    import ilc
    from twolink_pin import ArmPlant, PDFeedback

    session = LearningSession.create(tmp_path / "s", SETUP, feedback_mode="continuous")
    assert session.plan.feedback.mode == "continuous"
    true, model = SETUP.arms()
    ref = SETUP.make_reference()
    kp, kd = session.plan.gains
    feedback = PDFeedback(kp=kp, kd=kd, mode="continuous")
    plant = ArmPlant(true, SETUP.dt, 250, q0=ref.q[0], feedback=feedback, reference=ref)
    expected = ilc.run(plant, ref.outputs(0), SETUP.law.build(SETUP, model), max_trials=3,
                       tol=1e-12, stop="rms")  # fmt: skip
    robot = _robot(session, log_torque=False)  # tau rebuilt at each sample's start
    rms = [simulate_next(session, robot).rms_error for _ in range(3)]
    session.close()
    np.testing.assert_allclose(rms, expected.rms_error, rtol=0, atol=1e-9)
    with LearningSession.open(tmp_path / "s", writable=False) as session:
        assert session.plan.feedback_mode == "continuous"


def test_logs_as_npz_files_and_records_are_kept(tmp_path: Path) -> None:
    from twolink_pin.session.trial_io import read_trial, write_trial

    session = LearningSession.create(tmp_path / "s", SETUP)
    robot = _robot(session)
    log = robot.run(session.next_input(), 1)
    npz = write_trial(tmp_path / "log.npz", log)
    first = session.record(npz)
    assert session.store.read_bytes(1, "measured.npz") == npz.read_bytes()  # kept as given
    log2 = robot.run(first.next_input, 2)
    session.record(log2)  # a MeasuredTrial: kept as .npz, bit for bit
    kept = read_trial(session.store.trial(2).file("measured.npz"))
    np.testing.assert_array_equal(kept.q, log2.q)
    assert session.store.trial(2).meta["source"] == "stand-in"
    session.close()
