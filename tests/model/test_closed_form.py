"""The closed form against eq. 3 as printed and against first principles (energies)."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_pin import closed_form
from twolink_pin.exceptions import InputError
from twolink_pin.model.closed_form import Params

PARAMS = [Params(), Params(m1=2.0, m2=0.7, l1=0.4, l2=0.25, g=9.81, payload=0.3)]


def _eq3_as_printed(q: np.ndarray, v: np.ndarray, p: Params) -> tuple[np.ndarray, ...]:
    """Eq. 3 typed in from the paper (no payload)."""
    m1, m2, l1, l2, g = p.m1, p.m2, p.l1, p.l2, p.g
    th1, th2 = q
    d1, d2 = v
    m11 = (m1 / 3 + m2) * l1**2 + m2 * l2**2 / 3 + m2 * l1 * l2 * np.cos(th2)
    m12 = m2 * (l2**2 / 3 + l1 * l2 * np.cos(th2) / 2)
    m22 = m2 * l2**2 / 3
    c_vec = np.array(
        [
            -m2 * l1 * l2 * np.sin(th2) * d1 * d2 - m2 * l1 * l2 * np.sin(th2) * d2**2 / 2,
            m2 * l1 * l2 * np.sin(th2) * d1**2 / 2,
        ]
    )
    g_vec = np.array(
        [
            (m1 / 2 + m2) * g * l1 * np.cos(th1) + m2 * g * l2 * np.cos(th1 + th2) / 2,
            m2 * g * l2 * np.cos(th1 + th2) / 2,
        ]
    )
    return np.array([[m11, m12], [m12, m22]]), c_vec, g_vec


def _bodies(q: np.ndarray, p: Params) -> list[tuple[float, float, np.ndarray, np.ndarray]]:
    """(mass, inertia about COM, COM position, COM Jacobian (2x2)) of rods and payload."""
    th1, th12 = q[0], q[0] + q[1]
    e1, e12 = np.array([np.cos(th1), np.sin(th1)]), np.array([np.cos(th12), np.sin(th12)])
    n1, n12 = np.array([-np.sin(th1), np.cos(th1)]), np.array([-np.sin(th12), np.cos(th12)])
    rod1 = (p.m1, p.m1 * p.l1**2 / 12, p.l1 / 2 * e1, np.column_stack([p.l1 / 2 * n1, 0 * n1]))
    jac2 = np.column_stack([p.l1 * n1 + p.l2 / 2 * n12, p.l2 / 2 * n12])
    rod2 = (p.m2, p.m2 * p.l2**2 / 12, p.l1 * e1 + p.l2 / 2 * e12, jac2)
    jac_tip = np.column_stack([p.l1 * n1 + p.l2 * n12, p.l2 * n12])
    tip = (p.payload, 0.0, p.l1 * e1 + p.l2 * e12, jac_tip)
    return [rod1, rod2, tip]


def _mass_from_kinetic_energy(q: np.ndarray, p: Params) -> np.ndarray:
    mass = np.zeros((2, 2))
    omega = [np.array([1.0, 0.0]), np.array([1.0, 1.0]), np.array([1.0, 1.0])]
    for (m, inertia, _, jac), w in zip(_bodies(q, p), omega, strict=True):
        mass += m * jac.T @ jac + inertia * np.outer(w, w)
    return mass


def _potential(q: np.ndarray, p: Params) -> float:
    return sum(m * p.g * com[1] for m, _, com, _ in _bodies(q, p))


def _states(seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, 2), rng.normal(0, 2, 2)) for _ in range(50)]


def test_payload_zero_is_eq3_as_printed() -> None:
    p = Params(m1=1.3, m2=0.8, l1=0.35, l2=0.28)
    for q, v in _states(0):
        mass, c_vec, g_vec = _eq3_as_printed(q, v, p)
        np.testing.assert_allclose(closed_form.mass_matrix(q, p), mass, rtol=1e-14)
        np.testing.assert_allclose(closed_form.coriolis(q, v, p), c_vec, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(closed_form.gravity(q, p), g_vec, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("p", PARAMS)
def test_mass_matrix_from_kinetic_energy(p: Params) -> None:
    for q, _ in _states(1):
        np.testing.assert_allclose(
            closed_form.mass_matrix(q, p), _mass_from_kinetic_energy(q, p), rtol=1e-13
        )


@pytest.mark.parametrize("p", PARAMS)
def test_gravity_is_gradient_of_potential(p: Params) -> None:
    h = 1e-6
    for q, _ in _states(2):
        grad = [(_potential(q + h * e, p) - _potential(q - h * e, p)) / (2 * h) for e in np.eye(2)]
        np.testing.assert_allclose(closed_form.gravity(q, p), grad, rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("p", PARAMS)
def test_coriolis_from_christoffel_symbols(p: Params) -> None:
    """C v = Mdot v - 1/2 d/dq (v^T M v), derivatives by central differences."""
    h = 1e-6
    for q, v in _states(3):
        mdot = (closed_form.mass_matrix(q + h * v, p) - closed_form.mass_matrix(q - h * v, p)) / (
            2 * h
        )
        grad = np.array(
            [
                v
                @ (closed_form.mass_matrix(q + h * e, p) - closed_form.mass_matrix(q - h * e, p))
                @ v
                / (2 * h)
                for e in np.eye(2)
            ]
        )
        expected = mdot @ v - grad / 2
        np.testing.assert_allclose(closed_form.coriolis(q, v, p), expected, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(
            closed_form.coriolis_matrix(q, v, p) @ v, closed_form.coriolis(q, v, p), atol=1e-14
        )
        skew = mdot - 2 * closed_form.coriolis_matrix(q, v, p)
        np.testing.assert_allclose(skew, -skew.T, atol=1e-8)


def test_forward_dynamics_solves_eq3() -> None:
    p = PARAMS[1]
    for q, v in _states(4):
        tau = np.array([0.3, -0.2])
        ddq = closed_form.forward_dynamics(q, v, tau, p)
        lhs = closed_form.mass_matrix(q, p) @ ddq + closed_form.coriolis(q, v, p)
        np.testing.assert_allclose(lhs + closed_form.gravity(q, p), tau, atol=1e-12)


def test_closed_form_shape_errors() -> None:
    with pytest.raises(InputError, match=r"^q: expected shape \(2,\), got shape \(3,\)"):
        closed_form.mass_matrix(np.zeros(3))
    with pytest.raises(InputError, match=r"^v: expected shape \(2,\), got shape \(1,\)"):
        closed_form.coriolis(np.zeros(2), np.zeros(1))
    with pytest.raises(InputError, match=r"^tau: expected finite values"):
        closed_form.forward_dynamics(np.zeros(2), np.zeros(2), [np.nan, 0.0])
