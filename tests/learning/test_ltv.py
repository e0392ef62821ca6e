"""The LTV linearisation along a trial: Jacobians, RK4 discretisation, lifted == recursive."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from twolink_pin import Arm
from twolink_pin.exceptions import InputError
from twolink_pin.learning.ltv import (
    LTVModel,
    discretize_rk4,
    feedback_matrix,
    linearize_along,
    linearize_trial,
)


@pytest.fixture(scope="module")
def arm() -> Arm:
    return Arm.from_params(m1=1.2, m2=0.9, payload=0.1, damping=(0.2, 0.05))


def _random_states(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-3, 3, (n, 2)), rng.normal(0, 2, (n, 2)), rng.normal(0, 5, (n, 2))


def test_linearize_along_equals_arm_linearize_at_every_sample(arm: Arm) -> None:
    q, v, tau = _random_states(25, seed=1)
    a, b = linearize_along(arm.model, q, v, tau)
    for t in range(len(q)):
        a_ref, b_ref = arm.linearize(q[t], v[t], tau[t])
        np.testing.assert_allclose(a[t], a_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b[t], b_ref, rtol=0, atol=1e-12)


def test_damping_enters_the_velocity_jacobian(arm: Arm) -> None:
    q, v, tau = _random_states(5, seed=2)
    a_damped, b = linearize_along(arm.model, q, v, tau)
    a_free, _ = linearize_along(arm.model, q, v, tau - v * arm.damping, damping=np.zeros(2))
    minv = b[:, 2:, :]
    np.testing.assert_allclose(a_damped[:, 2:, 2:], a_free[:, 2:, 2:] - minv * arm.damping)


@pytest.mark.parametrize("substeps", [1, 3])
def test_rk4_discretisation_matches_the_matrix_exponential(substeps: int) -> None:
    rng = np.random.default_rng(3)
    a = rng.normal(0, 20, (4, 4, 4))
    b = rng.normal(0, 20, (4, 4, 2))
    dt = 1e-3
    ad, bd = discretize_rk4(a, b, dt, substeps)
    for t in range(4):
        block = np.zeros((6, 6))
        block[:4, :4], block[:4, 4:] = a[t], b[t]
        ex = scipy.linalg.expm(block * dt)
        # RK4 is 4th order: the one-step error is O((h |A|)^5)
        np.testing.assert_allclose(ad[t], ex[:4, :4], atol=1e-7)
        np.testing.assert_allclose(bd[t], ex[:4, 4:], atol=1e-9)


def test_rk4_discretisation_is_rk4_on_the_linear_system() -> None:
    rng = np.random.default_rng(4)
    a, b = rng.normal(0, 5, (1, 4, 4)), rng.normal(0, 5, (1, 4, 2))
    x, u, h = rng.normal(size=4), rng.normal(size=2), 0.01

    def f(z: np.ndarray) -> np.ndarray:
        return a[0] @ z + b[0] @ u

    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    ad, bd = discretize_rk4(a, b, h)
    np.testing.assert_allclose(ad[0] @ x + bd[0] @ u, x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))


def test_lifted_matrix_equals_the_recursive_response(arm: Arm) -> None:
    q, v, tau = _random_states(40, seed=5)
    ltv = linearize_trial(arm, q, v, tau, 1e-2, feedback=feedback_matrix(30.0, 3.0, 2))
    du = np.random.default_rng(6).normal(size=(40, 2))
    g = ltv.lifted()
    assert g.shape == (80, 80)
    np.testing.assert_allclose((g @ du.ravel()).reshape(40, 2), ltv.response(du), atol=1e-14)
    # strict causality: output t depends on inputs before t only (y_0 on none)
    blocks = g.reshape(40, 2, 40, 2)
    for t in range(40):
        assert not np.any(blocks[t, :, t:, :])
        if t > 0:
            assert np.any(blocks[t, :, t - 1, :])


def test_feedback_closes_the_loop_before_or_after_discretisation(arm: Arm) -> None:
    q, v, tau = _random_states(3, seed=7)
    k = feedback_matrix([40.0, 20.0], [4.0, 2.0], 2)
    a, b = linearize_along(arm.model, q, v, tau)
    cont = linearize_trial(arm.model, q, v, tau, 1e-3, feedback=k, feedback_mode="continuous")
    ad, bd = discretize_rk4(a - b @ k, b, 1e-3)
    np.testing.assert_allclose(cont.A, ad)
    sampled = linearize_trial(arm.model, q, v, tau, 1e-3, feedback=k, feedback_mode="sampled")
    ad, bd = discretize_rk4(a, b, 1e-3)
    np.testing.assert_allclose(sampled.A, ad - bd @ k)
    np.testing.assert_allclose(sampled.B, bd)


def test_saturated_torques_have_no_input_effect(arm: Arm) -> None:
    q, v, tau = _random_states(4, seed=8)
    sat = np.zeros((4, 2), dtype=bool)
    sat[2, 1] = True
    ltv = linearize_trial(arm.model, q, v, tau, 1e-3, saturated=sat)
    assert not np.any(ltv.B[2, :, 1])
    assert np.any(ltv.B[2, :, 0]) and np.any(ltv.B[1, :, 1])


def test_bad_arguments_are_named(arm: Arm) -> None:
    q, v, tau = _random_states(4, seed=9)
    with pytest.raises(InputError, match=r"v: expected shape \(4, 2\)"):
        linearize_along(arm.model, q, v[:3], tau)
    with pytest.raises(InputError, match="feedback_mode: expected 'continuous' or 'sampled'"):
        linearize_trial(arm.model, q, v, tau, 1e-3, feedback_mode="held")  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"arm: expected an Arm or a pinocchio\.Model, got str"):
        linearize_trial("arm", q, v, tau, 1e-3)
    with pytest.raises(InputError, match="substeps: expected an integer >= 1, got 0"):
        discretize_rk4(np.zeros((1, 4, 4)), np.zeros((1, 4, 2)), 1e-3, 0)
    with pytest.raises(InputError, match=r"kp: expected a finite scalar or shape \(2,\)"):
        feedback_matrix([1.0, 2.0, 3.0], 1.0, 2)
    with pytest.raises(InputError, match=r"du: expected shape \(4, 2\)"):
        LTVModel(np.zeros((4, 4, 4)), np.zeros((4, 4, 2)), np.eye(2, 4), 1e-3).response(
            np.zeros((3, 2))
        )


def test_lifted_matrix_of_a_constant_model_equals_ilc_linear_plant() -> None:
    import ilc

    rng = np.random.default_rng(4)
    n, nx, nu, ny = 12, 3, 2, 2
    a = 0.5 * rng.normal(size=(nx, nx))
    b = rng.normal(size=(nx, nu))
    c = rng.normal(size=(ny, nx))
    ltv = LTVModel(A=np.tile(a, (n, 1, 1)), B=np.tile(b, (n, 1, 1)), C=c, dt=0.1)
    lti = ilc.LinearPlant(a, b, c, dt=0.1, N=n, discrete=True)
    np.testing.assert_allclose(ltv.lifted(), lti.lifted(), rtol=0, atol=1e-12)
