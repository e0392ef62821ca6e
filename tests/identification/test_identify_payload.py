"""Issue 13's UR5 target: a 2 kg payload at tool0 the model does not know, q noise 1e-4 rad."""

from __future__ import annotations

import numpy as np
import pytest
from ident_setups import PAYLOAD, ur5_trial, with_payload

from twolink_pin import Arm, example_robot_urdf
from twolink_pin.identification import Identification, identify

TRUE_PI = PAYLOAD.toDynamicParameters()


@pytest.fixture(scope="module")
def ur5() -> tuple[Arm, Arm]:
    model = Arm.from_urdf(example_robot_urdf("ur5_robot"))
    return model, with_payload(model, "tool0", PAYLOAD)


@pytest.fixture(scope="module")
def trials(ur5: tuple[Arm, Arm]) -> list:
    model, true = ur5
    return [ur5_trial(true, model, seed) for seed in range(3)]


@pytest.fixture(scope="module")
def one(ur5: tuple[Arm, Arm], trials: list) -> Identification:
    return identify(ur5[0], trials[0], "payload@tool0")


def test_one_trial_gives_the_mass_within_2_percent(one: Identification) -> None:
    mass, se = one.estimate("payload@tool0.m")
    assert abs(mass - 2.0) < 0.02 * 2.0
    assert 0 < se < 0.01
    assert abs(mass - 2.0) < 4 * se


def test_three_trials_give_the_mass_within_half_a_percent(
    ur5: tuple[Arm, Arm], trials: list
) -> None:
    result = identify(ur5[0], trials, "payload@tool0")
    mass, se = result.estimate("payload@tool0.m")
    assert abs(mass - 2.0) < 0.005 * 2.0
    assert se < one_trial_se(ur5, trials)
    assert result.n_points == tuple(result.n_points[0] for _ in range(3))


def one_trial_se(ur5: tuple[Arm, Arm], trials: list) -> float:
    return identify(ur5[0], trials[0], "payload@tool0").estimate("payload@tool0.m")[1]


def test_mass_and_centre_of_mass_lie_within_four_standard_errors(one: Identification) -> None:
    for i, name in enumerate(["m", "mc_x", "mc_y", "mc_z"]):
        value, se = one.estimate(f"payload@tool0.{name}")
        assert abs(value - TRUE_PI[i]) < 4 * se + 1e-9, name


def test_the_identified_arm_carries_the_payload(ur5: tuple[Arm, Arm], one: Identification) -> None:
    model, true = ur5
    q = np.array([0.3, -1.0, 1.2, -0.5, 0.8, 0.1])
    g_true, g_id, g_model = true.gravity(q), one.arm.gravity(q), model.gravity(q)
    assert np.abs(g_id - g_true).max() < 1e-3 * np.abs(g_true).max()
    assert np.abs(g_model - g_true).max() > 1.0  # what the model misses [N m]
    assert one.arm is not model and model.model.inertias[6].mass == pytest.approx(0.1879)
    assert one.arm.params is None


def test_the_fit_report_shows_the_residual_fall(one: Identification) -> None:
    assert one.residual_rms.shape == (6,)
    assert np.all(one.residual_rms[:5] < 0.05 * one.residual_rms_prior[:5])
    text = one.report()
    assert "payload@tool0.m" in text and "condition number" in text
    assert one.condition_number == pytest.approx(one.singular_values[0] / one.singular_values[-1])
    assert one.unidentifiable == ()
