"""FeedforwardModel: recovers a known residual, cross-validates, reproduces, saves; bad input."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from twolink_pin import Arm, quintic_reference
from twolink_pin.exceptions import InputError
from twolink_pin.transfer import FeedforwardModel, TransferTrial, save_trial
from twolink_pin.transfer.basis import inverse_dynamics
from twolink_pin.transfer.ridge_cv import DEFAULT_GRID
from twolink_pin.transfer.trial_record import read_trial

DT, N = 4e-3, 500
COULOMB, LAG, EPS = 0.3, 0.01, 0.05
START = np.array([-np.pi / 2, 0.0])


def needed(arm: Arm, ref: object) -> np.ndarray:
    """The feedforward the synthetic 'true' arm needs: rigid + friction, through a lag."""
    q, v, a = ref.q, ref.v, ref.a  # type: ignore[attr-defined]
    tau = inverse_dynamics(arm, q, v, a) + COULOMB * np.tanh(v / EPS)
    return (tau + LAG * np.gradient(tau, DT, axis=0))[:-1]


def make_trial(arm: Arm, goal: np.ndarray, robot: str = "paper", dt: float = DT) -> TransferTrial:
    ref = quintic_reference(START, goal, N=N, dt=dt, duration=N * dt * 0.8)
    return TransferTrial(robot=robot, joint_names=tuple(arm.joint_names), dt=dt, q_ref=ref.q,
                         v_ref=ref.v, a_ref=ref.a, u=needed(arm, ref),
                         q_meas=ref.q[:-1])  # fmt: skip


@pytest.fixture(scope="module")
def arm() -> Arm:
    return Arm.paper()


@pytest.fixture(scope="module")
def trials(arm: Arm) -> list[TransferTrial]:
    rng = np.random.default_rng(0)
    return [make_trial(arm, START + rng.uniform(-1.2, 1.2, 2)) for _ in range(4)]


@pytest.fixture(scope="module")
def fitted(arm: Arm, trials: list[TransferTrial]) -> FeedforwardModel:
    return FeedforwardModel.fit(arm, trials, ())


def test_fit_recovers_a_known_friction_and_lag(fitted: FeedforwardModel) -> None:
    coef = fitted.coefficients
    assert np.allclose(coef[:, 0], COULOMB, rtol=0.05)  # the Coulomb level [N m]
    assert np.allclose(coef[:, 2], LAG, rtol=0.1, atol=5e-4)  # the lag's d tau/dt weight [s]


def test_cross_validation_picks_a_finite_regularization(fitted: FeedforwardModel) -> None:
    lam = np.array(fitted.report.regularization)
    assert np.all(np.isfinite(lam)) and np.all(np.isin(lam, DEFAULT_GRID))
    assert fitted.report.folds == "leave-one-trial-out"
    # held out, the residual explains most of what the rigid arm misses
    assert np.all(np.array(fitted.report.held_out) < 0.1 * np.array(fitted.report.rigid))


def test_predict_reproduces_training_and_new_moves(
    arm: Arm, fitted: FeedforwardModel, trials: list[TransferTrial]
) -> None:
    for t in trials[:2]:
        ref = quintic_reference(START, t.q_ref[-1], N=N, dt=DT, duration=N * DT * 0.8)
        err = fitted.predict(ref) - t.u
        assert np.sqrt(np.mean(err**2)) < 1e-2 * np.sqrt(np.mean(t.u**2))
    new = quintic_reference(START, START + np.array([0.7, -0.9]), N=300, dt=DT, duration=1.0)
    err = fitted.predict(new) - needed(arm, new)
    assert np.sqrt(np.mean(err**2)) < 0.05 * COULOMB


def test_identified_rigid_part_with_a_payload(arm: Arm, trials: list[TransferTrial]) -> None:
    true = arm.with_payload(0.4, "tip")
    data = [replace(t, u=needed(true, _ref(t))) for t in trials]
    model = FeedforwardModel.fit(arm, data, "payload@tip")
    mass = dict(zip(model.names, model.estimates, strict=True))["payload@tip.m"]
    assert mass == pytest.approx(0.4, rel=0.05)
    assert max(model.report.held_out) < 0.1 * max(model.report.nominal)


def _ref(t: TransferTrial) -> object:
    return quintic_reference(START, t.q_ref[-1], N=N, dt=DT, duration=N * DT * 0.8)


def test_save_and_load_round_trip(tmp_path: Path, arm: Arm, fitted: FeedforwardModel) -> None:
    fitted.save(tmp_path / "m")
    back = FeedforwardModel.load(tmp_path / "m", arm)
    ref = _ref(make_trial(arm, START + 0.5))
    assert np.allclose(back.predict(ref), fitted.predict(ref), rtol=1e-12, atol=1e-12)
    assert back.report == fitted.report
    (tmp_path / "m" / "feedforward_model.npz").write_bytes(b"torn")
    with pytest.raises(InputError, match="no complete feedforward model") as exc:
        FeedforwardModel.load(tmp_path / "m", arm)
    assert exc.value.argument == "directory"


def test_trial_file_round_trip(tmp_path: Path, trials: list[TransferTrial]) -> None:
    save_trial(tmp_path, trials[0])
    back = read_trial(tmp_path)
    assert back.joint_names == trials[0].joint_names and np.array_equal(back.u, trials[0].u)


def test_trials_of_another_robot_are_refused(arm: Arm, trials: list[TransferTrial]) -> None:
    other = replace(trials[1], robot="ur5_robot", joint_names=("a", "b"))
    with pytest.raises(InputError, match=r"trials\[1\]: recorded on robot 'ur5_robot'") as exc:
        FeedforwardModel.fit(arm, [trials[0], other], ())
    assert exc.value.argument == "trials"


def test_trials_of_another_sample_time_are_refused(arm: Arm, trials: list[TransferTrial]) -> None:
    other = make_trial(arm, START + 0.3, dt=2e-3)
    with pytest.raises(InputError, match=r"trials\[1\]: sample time 0.002 s differs") as exc:
        FeedforwardModel.fit(arm, [trials[0], other], ())
    assert exc.value.argument == "trials"
    with pytest.raises(InputError, match=r"reference: sample time 0\.002 s differs"):
        FeedforwardModel.fit(arm, trials, ()).predict(
            quintic_reference(START, START + 0.2, N=100, dt=2e-3)
        )


def test_too_few_trials_are_refused(arm: Arm, trials: list[TransferTrial]) -> None:
    with pytest.raises(InputError, match="too few trials to fit") as exc:
        FeedforwardModel.fit(arm, [], ())
    assert exc.value.argument == "trials"
    ref = quintic_reference(START, START + 0.3, N=20, dt=DT)
    short = TransferTrial("paper", tuple(arm.joint_names), DT, ref.q, ref.v, ref.a,
                          np.zeros((20, 2)), ref.q[:-1])  # fmt: skip
    with pytest.raises(InputError, match="too few samples to fit"):
        FeedforwardModel.fit(arm, [short], ())
