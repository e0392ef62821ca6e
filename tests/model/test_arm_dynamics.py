"""Pinocchio's M, C, G and forward dynamics against eq. 3 in closed form, and their structure."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_pin import closed_form, urdf_template
from twolink_pin.model.arm import Arm
from twolink_pin.model.closed_form import Params
from twolink_pin.model.resources import bundled_urdf_path

#: >= 5 parameter sets, with and without payload, and another gravity.
PARAM_SETS = [
    Params(),
    Params(m1=2.0, m2=0.5, l1=0.5, l2=0.2),
    Params(m1=0.3, m2=1.7, l1=0.15, l2=0.45, payload=0.5),
    Params(payload=2.0),
    Params(m1=5.0, m2=3.0, l1=1.2, l2=0.9, g=3.71, payload=0.25),
    Params(m1=0.05, m2=0.02, l1=0.08, l2=0.06, g=9.81, payload=0.01),
]
N_STATES = 200
RTOL = 1e-9


def _arm(p: Params) -> Arm:
    return Arm.from_params(m1=p.m1, m2=p.m2, l1=p.l1, l2=p.l2, g=p.g, payload=p.payload)


def _states(seed: int, n: int = N_STATES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (n, 2))
    v = rng.normal(0.0, 3.0, (n, 2))
    tau = rng.normal(0.0, 5.0, (n, 2))
    return q, v, tau


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


@pytest.mark.parametrize("index", range(len(PARAM_SETS)))
def test_pinocchio_matches_closed_form(index: int) -> None:
    p = PARAM_SETS[index]
    arm = _arm(p)
    worst = {"M": 0.0, "C": 0.0, "Cmat": 0.0, "G": 0.0, "ddq": 0.0}
    for q, v, tau in zip(*_states(index), strict=True):
        worst["M"] = max(worst["M"], _rel(arm.mass_matrix(q), closed_form.mass_matrix(q, p)))
        worst["C"] = max(worst["C"], _rel(arm.coriolis(q, v), closed_form.coriolis(q, v, p)))
        worst["Cmat"] = max(
            worst["Cmat"],
            _rel(arm.coriolis_matrix(q, v), closed_form.coriolis_matrix(q, v, p)),
        )
        worst["G"] = max(worst["G"], _rel(arm.gravity(q), closed_form.gravity(q, p)))
        worst["ddq"] = max(
            worst["ddq"],
            _rel(arm.forward_dynamics(q, v, tau), closed_form.forward_dynamics(q, v, tau, p)),
        )
    assert max(worst.values()) < RTOL, worst


@pytest.mark.parametrize("index", [0, 2, 4])
def test_mass_matrix_symmetric_positive_definite(index: int) -> None:
    arm = _arm(PARAM_SETS[index])
    for q in _states(10 + index)[0]:
        mass = arm.mass_matrix(q)
        assert np.array_equal(mass, mass.T)
        assert np.linalg.eigvalsh(mass)[0] > 0.0


def _mdot_minus_2c(arm: Arm, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    h = 1e-6
    mdot = (arm.mass_matrix(q + h * v) - arm.mass_matrix(q - h * v)) / (2 * h)
    return mdot - 2 * arm.coriolis_matrix(q, v)


@pytest.mark.parametrize("index", [0, 3, 4])
def test_mdot_minus_2c_is_skew_symmetric(index: int) -> None:
    arm = _arm(PARAM_SETS[index])
    q_all, v_all, _ = _states(20 + index, 50)
    for q, v in zip(q_all, v_all, strict=True):
        skew = _mdot_minus_2c(arm, q, v)
        scale = np.abs(arm.coriolis_matrix(q, v)).max() + 1e-12
        assert np.abs(skew + skew.T).max() < 1e-6 * scale


def test_coriolis_vector_is_matrix_times_velocity() -> None:
    arm = Arm.paper()
    for q, v, _ in zip(*_states(30, 20), strict=True):
        np.testing.assert_allclose(
            arm.coriolis(q, v), arm.coriolis_matrix(q, v) @ v, rtol=1e-12, atol=1e-15
        )


def test_forward_dynamics_inverts_the_equation_of_motion() -> None:
    arm = Arm.from_params(damping=(0.3, 0.1), payload=0.2)
    damp = np.diag(arm.damping)
    for q, v, tau in zip(*_states(31, 50), strict=True):
        ddq = arm.forward_dynamics(q, v, tau)
        lhs = arm.mass_matrix(q) @ ddq + arm.coriolis(q, v) + arm.gravity(q)
        np.testing.assert_allclose(lhs, tau - damp @ v, rtol=1e-10, atol=1e-10)


def test_gravity_is_the_gradient_of_potential_energy() -> None:
    import pinocchio as pin

    arm = Arm.from_params(payload=0.4)
    h = 1e-6
    for q in _states(32, 20)[0]:
        grad = np.zeros(2)
        for i in range(2):
            dq = np.zeros(2)
            dq[i] = h
            up = pin.computePotentialEnergy(arm.model, arm.data, q + dq)
            down = pin.computePotentialEnergy(arm.model, arm.data, q - dq)
            grad[i] = (up - down) / (2 * h)
        np.testing.assert_allclose(arm.gravity(q), grad, rtol=1e-6, atol=1e-8)


def test_from_params_defaults_equal_paper() -> None:
    paper_arm, params_arm = Arm.paper(), Arm.from_params()
    assert paper_arm.params == params_arm.params
    assert paper_arm.gravity_constant == params_arm.gravity_constant == 9.8
    assert paper_arm.joint_names == params_arm.joint_names
    assert paper_arm.frame_names == params_arm.frame_names
    for a, b in zip(paper_arm.model.inertias, params_arm.model.inertias, strict=True):
        assert a.isApprox(b, 1e-15)
    for a, b in zip(paper_arm.model.jointPlacements, params_arm.model.jointPlacements, strict=True):
        assert a.isApprox(b, 1e-15)
    np.testing.assert_array_equal(paper_arm.damping, params_arm.damping)


def test_bundled_urdf_is_the_rendered_template() -> None:
    assert bundled_urdf_path().read_text(encoding="utf-8") == urdf_template.render()


def test_payload_is_a_point_mass_at_the_tip() -> None:
    base, loaded = Arm.from_params(), Arm.from_params(payload=0.7)
    q = np.array([0.4, -1.1])
    # the payload's gravity torque about joint 2 is m_p g x_tip, x_tip measured from joint 2
    tip, elbow = base.frame_position(q, "tip"), base.frame_position(q, "link2")
    dg = loaded.gravity(q) - base.gravity(q)
    assert dg[1] == pytest.approx(0.7 * 9.8 * (tip[0] - elbow[0]), rel=1e-12)
    assert dg[0] == pytest.approx(0.7 * 9.8 * tip[0], rel=1e-12)
