"""Issue 13's two-link target: all 20 link parameters unknown, base parameters exact without
noise; and the base parameter structure itself."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from ident_setups import exact_trial, link_phi, random_two_link, two_link_trial

from twolink_pin import Arm, example_robot_urdf
from twolink_pin.identification import TrialData, identify
from twolink_pin.identification.base_parameters import base_parameters
from twolink_pin.identification.regressor import random_columns
from twolink_pin.identification.unknowns import parse

SEEDS = range(5)


def _relative_error(estimate: np.ndarray, true: np.ndarray) -> float:
    return float(np.max(np.abs(estimate - true) / np.abs(true)))


@pytest.mark.parametrize("seed", SEEDS)
def test_exact_data_give_the_base_parameters_to_1e_6(seed: int) -> None:
    true = random_two_link(seed)
    result = identify(Arm.paper(), exact_trial(true, seed), "links", cutoff=None)
    assert _relative_error(result.base_estimates, result.base_values(link_phi(true))) < 1e-6


@pytest.mark.parametrize("seed", SEEDS)
def test_a_noise_free_simulated_trial_gives_them_to_1e_6_by_energy(seed: int) -> None:
    true = random_two_link(seed)
    trial = TrialData.from_sim(two_link_trial(true), velocity=True)
    result = identify(Arm.paper(), trial, "links", formulation="energy")
    assert _relative_error(result.base_estimates, result.base_values(link_phi(true))) < 1e-6


@pytest.mark.parametrize("seed", SEEDS[:2])
def test_the_filtered_torque_formulation_is_within_1e_4_on_the_same_trial(seed: int) -> None:
    # the filter does not commute exactly with the nonlinear regressor: ~2e-5 measured at 3 Hz
    true = random_two_link(seed)
    result = identify(Arm.paper(), two_link_trial(true), "links")
    assert _relative_error(result.base_estimates, result.base_values(link_phi(true))) < 1e-4


def test_the_planar_arm_has_six_base_parameters() -> None:
    result = identify(Arm.paper(), exact_trial(random_two_link(0), 0), "links", cutoff=None)
    base = result.base
    assert base.n == 6 and base.matrix.shape == (6, 20)
    assert "link1.mc_x + 0.3*link2.m" in base.combinations
    assert "link1.Ixx: no effect on the joint torques" in base.unidentifiable
    assert any(u.startswith("link2.m: only in") for u in base.unidentifiable)
    assert result.unidentifiable == base.unidentifiable  # the motion excites all six


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_arms_with_equal_base_parameters_have_equal_torques(seed: int) -> None:
    arm = Arm.from_urdf(example_robot_urdf("ur5_robot"))
    layout = parse("links", arm)
    base = base_parameters(random_columns(arm, layout, 80), layout.names)
    rng = np.random.default_rng(seed)
    null = np.linalg.svd(base.matrix)[2][base.n :]  # directions with B d = 0
    phi = link_phi(arm) + 0.01 * rng.standard_normal(null.shape[0]) @ null
    other = pin.Model(arm.model)  # a move along B's null space need not stay physical
    for j, row in enumerate(phi.reshape(-1, 10), start=1):
        other.inertias[j] = pin.Inertia.FromDynamicParameters(row)
    q, v, a = pin.randomConfiguration(arm.model), rng.standard_normal(6), rng.standard_normal(6)
    tau = pin.rnea(arm.model, arm.data, q, v, a)
    assert np.allclose(pin.rnea(other, other.createData(), q, v, a), tau, atol=1e-10)
    assert base.n == 36  # the UR5's link base parameters (60 inertial unknowns)


def test_all_adds_friction_and_armature_to_the_base_parameters() -> None:
    arm = Arm.from_urdf(example_robot_urdf("ur5_robot"))
    layout = parse("all", arm)
    base = base_parameters(random_columns(arm, layout, 80), layout.names)
    assert layout.n == 60 + 18
    assert base.n == 36 + 12 + 4  # two joints' armature only adds to link combinations
    assert any("armature.shoulder_pan_joint" in c for c in base.combinations)
