"""Friction and armature: exact recovery on exact data, and what the identified arm holds."""

from __future__ import annotations

import numpy as np
import pytest
from ident_setups import exact_trial, random_two_link, two_link_trial

from twolink_pin import Arm
from twolink_pin.identification import identify
from twolink_pin.identification._arm_update import arm_with, dynamic_parameters

VISCOUS = np.array([0.05, 0.02])
COULOMB = np.array([0.1, 0.04])
ARMATURE = np.array([0.01, 0.003])


def _true_arm() -> Arm:
    arm = random_two_link(7, damping=VISCOUS, armature=ARMATURE)
    assert np.allclose(arm.model.armature, ARMATURE)
    return arm


def _coulomb(v: np.ndarray, a: np.ndarray) -> np.ndarray:
    return COULOMB * np.sign(v)


@pytest.mark.parametrize("seed", [0, 1])
def test_viscous_coulomb_and_armature_come_back_exactly(seed: int) -> None:
    true = _true_arm()
    known = arm_with(Arm.paper(), dynamic_parameters(true))  # links known, joints not
    result = identify(known, exact_trial(true, seed, extra=_coulomb), ["friction", "armature"],
                      cutoff=None)  # fmt: skip
    assert result.names[:2] == ("viscous.joint1", "viscous.joint2")
    expected = np.concatenate([VISCOUS, COULOMB, ARMATURE])
    assert np.allclose(result.estimates, expected, rtol=1e-6, atol=1e-9)
    assert np.allclose(result.arm.damping, VISCOUS, rtol=1e-6)
    assert np.allclose(result.arm.model.armature, ARMATURE, rtol=1e-6)


def test_all_identifies_links_and_joints_together_on_exact_data() -> None:
    true = _true_arm()
    result = identify(Arm.paper(), exact_trial(true, 3, N=1500, extra=_coulomb), "all",
                      cutoff=None)  # fmt: skip
    phi = np.concatenate([dynamic_parameters(true).reshape(-1), VISCOUS, COULOMB, ARMATURE])
    truth = result.base_values(phi)
    assert np.allclose(result.base_estimates, truth, rtol=1e-6, atol=1e-9)
    # planar links, friction, and joint 2's armature (joint 1's only adds to link1.Iyy's)
    assert result.base.n == 6 + 4 + 1
    assert any("armature.joint1" in c for c in result.base.combinations)


def test_viscous_friction_from_a_simulated_trial() -> None:
    true = random_two_link(2, damping=VISCOUS)
    model = arm_with(Arm.paper(), dynamic_parameters(true))
    result = identify(model, two_link_trial(true, seed=0, sigma=1e-4), "viscous")
    est, se = result.estimates, result.standard_errors
    assert np.all(np.abs(est - VISCOUS) < 4 * se + 1e-4)
    assert np.all(se < 0.01)


def test_friction_estimates_stay_non_negative() -> None:
    true = random_two_link(2)  # no friction at all
    model = arm_with(Arm.paper(), dynamic_parameters(true))
    result = identify(model, two_link_trial(true, seed=1, sigma=1e-4), "friction")
    assert np.all(result.estimates >= 0.0)
    assert np.all(result.arm.damping >= 0.0)
