"""Analytic linearisation against finite differences, and eq. 8's B against Pinocchio's."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_pin import paper
from twolink_pin.model.arm import Arm
from twolink_pin.model.example_robots import example_robot_urdf


def _fd_jacobians(arm: Arm, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Central differences of [v, forward_dynamics] w.r.t. [q, v, tau]: shape (2n, 3n)."""
    n = arm.nv
    h = 1e-6
    z = np.concatenate([q, v, tau])

    def f(z: np.ndarray) -> np.ndarray:
        return np.concatenate([z[n : 2 * n], arm.forward_dynamics(z[:n], z[n : 2 * n], z[2 * n :])])

    jac = np.zeros((2 * n, 3 * n))
    for i in range(3 * n):
        dz = np.zeros(3 * n)
        dz[i] = h
        jac[:, i] = (f(z + dz) - f(z - dz)) / (2 * h)
    return jac


def _check_against_fd(arm: Arm, seed: int, n_states: int) -> None:
    rng = np.random.default_rng(seed)
    n = arm.nv
    for _ in range(n_states):
        q = rng.uniform(-np.pi, np.pi, n)
        v = rng.normal(0.0, 2.0, n)
        tau = arm.gravity(q) + rng.normal(0.0, 1.0, n)  # off equilibrium: ddq != 0, v != 0
        assert np.abs(arm.forward_dynamics(q, v, tau)).max() > 1e-3
        a_mat, b_mat = arm.linearize(q, v, tau)
        jac = _fd_jacobians(arm, q, v, tau)
        scale = np.abs(jac).max()
        np.testing.assert_allclose(a_mat, jac[:, : 2 * n], rtol=1e-6, atol=1e-6 * scale)
        np.testing.assert_allclose(b_mat, jac[:, 2 * n :], rtol=1e-6, atol=1e-6 * scale)


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"damping": (0.4, 0.15)}, {"payload": 0.6, "damping": (1.0, 0.0), "m1": 2.0}],
    ids=["undamped", "damped", "payload-damped"],
)
def test_linearize_matches_finite_differences(kwargs: dict[str, object]) -> None:
    _check_against_fd(Arm.from_params(**kwargs), seed=1, n_states=20)  # type: ignore[arg-type]


@pytest.mark.parametrize("damping", [None, np.linspace(0.1, 0.6, 6)], ids=["urdf", "damped"])
def test_linearize_matches_finite_differences_on_ur5(damping: np.ndarray | None) -> None:
    arm = Arm.from_urdf(example_robot_urdf("ur5_robot"), damping=damping)
    _check_against_fd(arm, seed=2, n_states=3)


def test_damping_enters_only_the_velocity_block() -> None:
    q, v = np.array([0.2, 0.9]), np.array([0.5, -1.0])
    d = np.array([0.7, 0.2])
    plain, damped = Arm.from_params(), Arm.from_params(damping=tuple(d))
    tau = plain.gravity(q)
    a0, b0 = plain.linearize(q, v, tau - d * v)  # same acceleration as the damped arm
    a1, b1 = damped.linearize(q, v, tau)
    np.testing.assert_allclose(b1, b0, rtol=1e-12)
    np.testing.assert_allclose(a1[:, :2], a0[:, :2], rtol=1e-10, atol=1e-12)
    minv = b0[2:]
    np.testing.assert_allclose(a1[2:, 2:], a0[2:, 2:] - minv @ np.diag(d), rtol=1e-10, atol=1e-12)


def test_defaults_are_rest_and_holding_torque() -> None:
    arm = Arm.from_params(damping=(0.3, 0.3))
    q = np.array([-0.7, 1.3])
    a_default, b_default = arm.linearize(q)
    a_full, b_full = arm.linearize(q, np.zeros(2), arm.gravity(q))
    np.testing.assert_array_equal(a_default, a_full)
    np.testing.assert_array_equal(b_default, b_full)
    assert np.abs(arm.forward_dynamics(q, np.zeros(2), arm.gravity(q))).max() < 1e-12


def test_linearize_structure() -> None:
    arm = Arm.from_params(payload=0.1)
    a_mat, b_mat = arm.linearize(np.array([0.1, 0.2]), np.array([0.3, 0.4]))
    assert a_mat.shape == (4, 4) and b_mat.shape == (4, 2)
    np.testing.assert_array_equal(a_mat[:2], np.hstack([np.zeros((2, 2)), np.eye(2)]))
    np.testing.assert_array_equal(b_mat[:2], np.zeros((2, 2)))
    np.testing.assert_allclose(b_mat[2:], np.linalg.inv(arm.mass_matrix([0.1, 0.2])), rtol=1e-12)


@pytest.mark.parametrize("theta1", [-np.pi / 2, 0.0, 1.0])
def test_eq8_b_matches_pinocchio_at_theta2_zero(theta1: float) -> None:
    _, b_mat = Arm.paper().linearize(np.array([theta1, 0.0]))
    # four significant digits
    np.testing.assert_allclose(b_mat[2:], paper.B[2:], rtol=5e-4)
    # the paper truncates (19.0476 -> 19.04) rather than rounds
    np.testing.assert_array_equal(np.trunc(b_mat[2:] * 100) / 100, paper.B[2:])


def test_eq8_b_does_not_match_away_from_theta2_zero() -> None:
    _, b_mat = Arm.paper().linearize(np.array([-np.pi / 2, 0.5]))
    assert np.abs(b_mat[2:] / paper.B[2:] - 1).max() > 0.05


def test_state_space_is_the_linearization() -> None:
    arm = Arm.paper()
    q = np.array([-np.pi / 2, 0.0])
    sys = arm.state_space(q)
    a_mat, b_mat = arm.linearize(q)
    np.testing.assert_array_equal(sys.A, a_mat)
    np.testing.assert_array_equal(sys.B, b_mat)
    np.testing.assert_array_equal(sys.C, paper.C)
    np.testing.assert_array_equal(sys.D, np.zeros((2, 2)))
    assert sys.input_labels == ["tau_joint1", "tau_joint2"]
    assert sys.output_labels == ["q_joint1", "q_joint2"]
