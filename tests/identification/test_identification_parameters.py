"""Physical consistency, log-Cholesky charts, frame transforms, the vocabulary, the signals."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from ident_setups import PAYLOAD, exact_trial, random_two_link, two_link_trial, with_payload

from twolink_pin import Arm, example_robot_urdf
from twolink_pin.identification import TrialData, identify
from twolink_pin.identification import parameters as lc
from twolink_pin.identification.signals import prepare
from twolink_pin.identification.unknowns import parse

SEEDS = range(6)


@pytest.mark.parametrize("seed", SEEDS)
def test_log_cholesky_round_trips_and_its_jacobian_is_pinocchios(seed: int) -> None:
    pi = lc.random_body(np.random.default_rng(seed))
    assert lc.is_consistent(pi)
    theta = lc.to_log_cholesky(pi)
    back, jac = lc.from_log_cholesky(theta)
    assert np.allclose(back, pi, atol=1e-14)
    eps = 1e-7
    numeric = np.array(
        [(lc.from_log_cholesky(theta + eps * e)[0] - back) / eps for e in np.eye(10)]
    ).T
    assert np.allclose(jac, numeric, atol=1e-5)


def test_consistency_is_the_triangle_inequality() -> None:
    ok = pin.Inertia(1.0, np.zeros(3), np.diag([0.3, 0.4, 0.5])).toDynamicParameters()
    bad = pin.Inertia(1.0, np.zeros(3), np.diag([0.1, 0.1, 0.5])).toDynamicParameters()
    negative = ok * np.r_[-1.0, np.ones(9)]
    assert lc.is_consistent(ok) and not lc.is_consistent(bad) and not lc.is_consistent(negative)
    fixed = lc.project_consistent(bad)
    assert lc.is_consistent(fixed)
    assert np.linalg.norm(fixed - bad) < np.linalg.norm(ok - bad)  # the nearest, not any


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_the_frame_transform_is_pinocchios_act(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pi = lc.random_body(rng)
    placement = pin.SE3(pin.Quaternion(rng.standard_normal(4)).normalized().matrix(),
                        rng.standard_normal(3))  # fmt: skip
    moved = placement.act(pin.Inertia.FromDynamicParameters(pi)).toDynamicParameters()
    assert np.allclose(lc.transform_matrix(placement) @ pi, moved, atol=1e-12)


def test_the_vocabulary_names_and_priors() -> None:
    ur5 = Arm.from_urdf(example_robot_urdf("ur5_robot"), damping=np.full(6, 0.1))
    layout = parse(["payload@tool0", "links:tool0,forearm_link", "friction"], ur5)
    labels = [b.label for b in layout.inertial]
    assert labels == ["forearm_link", "wrist_3_link", "payload@tool0"]  # tool0 is merged
    assert layout.names[0] == "forearm_link.m" and layout.names[-1] == "coulomb.wrist_3_joint"
    assert layout.n == 30 + 12
    assert np.allclose(layout.prior[30:36], 0.1)  # viscous: the model's damping
    assert np.all(layout.prior[20:30] == 0.0)  # the payload the model does not have
    everything = parse("all", ur5)
    assert everything.n == 60 + 18 and everything.joint_kinds == ("viscous", "coulomb", "armature")


def test_held_torque_points_are_the_interval_midpoints() -> None:
    t = np.arange(101)[:, None] * 0.01
    q = np.hstack([t**3, np.sin(t)])
    trial = TrialData(q=q, tau=np.zeros((100, 2)), dt=0.01)
    s = prepare(trial, None, 1)
    mid = t[1:-2] + 0.005
    assert np.allclose(s.v[:, 0], 3 * mid[:, 0] ** 2, atol=1e-4)
    assert np.allclose(s.a[:, 0], 6 * mid[:, 0], atol=1e-9)  # exact for a cubic
    assert np.allclose(s.q[:, 1], np.sin(mid[:, 0]), atol=2e-5)


def test_the_identified_arm_is_physically_consistent() -> None:
    true = random_two_link(4)
    result = identify(Arm.paper(), two_link_trial(true, seed=2, sigma=1e-4), "links")
    for j in (1, 2):
        assert lc.is_consistent(result.arm.model.inertias[j].toDynamicParameters())
    ur5 = Arm.from_urdf(example_robot_urdf("ur5_robot"))
    on_ur5 = identify(ur5, exact_trial(with_payload(ur5, "tool0", PAYLOAD), 1, N=300),
                      "payload@tool0", cutoff=None)  # fmt: skip
    assert np.allclose(on_ur5.estimates, PAYLOAD.toDynamicParameters(), atol=1e-6)
    assert lc.is_consistent(on_ur5.estimates)


def test_sampled_and_held_torques_both_identify() -> None:
    true = random_two_link(5)
    sim = two_link_trial(true)
    held = TrialData.from_sim(sim)
    sampled = TrialData(q=sim.q[:-1], tau=sim.tau, dt=sim.dt)  # tau[k] read as at t_k
    assert held.held and not sampled.held
    phi = np.concatenate([true.model.inertias[j].toDynamicParameters() for j in (1, 2)])
    for trial, tol in ((held, 1e-4), (sampled, 1e-2)):  # a half-sample shift, if misread
        r = identify(Arm.paper(), trial, "links")
        t = r.base_values(phi)
        assert np.max(np.abs(r.base_estimates - t) / np.abs(t)) < tol
