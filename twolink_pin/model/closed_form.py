r"""Eq. 3 of the paper in closed form: the two-link arm of uniform rods.

.. math::

    M(\theta)\ddot\theta + C(\theta, \dot\theta) + G(\theta) = \tau

with :math:`\theta_1` measured from the horizontal and :math:`\theta_2` relative to link 1, in
a vertical plane. The paper's formulas are generalised by an optional point ``payload`` [kg] at
the tip of link 2 (``payload=0`` gives eq. 3 exactly):

.. math::

    M_{11} &= (\tfrac13 m_1 + m_2 + m_p) l_1^2 + (\tfrac13 m_2 + m_p) l_2^2
              + (m_2 + 2 m_p) l_1 l_2 \cos\theta_2 \\
    M_{12} &= (\tfrac13 m_2 + m_p) l_2^2 + (\tfrac12 m_2 + m_p) l_1 l_2 \cos\theta_2 \\
    M_{22} &= (\tfrac13 m_2 + m_p) l_2^2 \\
    h &= (\tfrac12 m_2 + m_p) l_1 l_2 \sin\theta_2 \\
    C &= [-h (2\dot\theta_1\dot\theta_2 + \dot\theta_2^2),\; h \dot\theta_1^2] \\
    G &= [(\tfrac12 m_1 + m_2 + m_p) g l_1 \cos\theta_1 + (\tfrac12 m_2 + m_p) g l_2
          \cos(\theta_1+\theta_2),\; (\tfrac12 m_2 + m_p) g l_2 \cos(\theta_1+\theta_2)]

All functions take 1-D arrays of shape ``(2,)`` and return NumPy arrays; bad shapes or
NaN/inf raise :class:`~twolink_pin.exceptions.InputError` (a ``ValueError``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin._validation import as_vector
from twolink_pin.paper import constants as paper

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Params:
    """Parameters of the closed-form arm.

    Attributes:
        m1: mass of link 1 [kg].
        m2: mass of link 2 [kg].
        l1: length of link 1 [m].
        l2: length of link 2 [m].
        g: gravity [m/s^2].
        payload: point mass at the tip of link 2 [kg].
    """

    m1: float = paper.M1
    m2: float = paper.M2
    l1: float = paper.L1
    l2: float = paper.L2
    g: float = paper.G
    payload: float = 0.0


def _vec2(name: str, x: ArrayLike) -> FloatArray:
    return as_vector(name, x, 2)


def mass_matrix(q: ArrayLike, p: Params = Params()) -> FloatArray:
    """Inertia matrix ``M(theta)`` [kg m^2], shape ``(2, 2)``."""
    q = _vec2("q", q)
    mp = p.payload
    c2 = np.cos(q[1])
    m22 = (p.m2 / 3 + mp) * p.l2**2
    m12 = m22 + (p.m2 / 2 + mp) * p.l1 * p.l2 * c2
    m11 = (p.m1 / 3 + p.m2 + mp) * p.l1**2 + m22 + (p.m2 + 2 * mp) * p.l1 * p.l2 * c2
    return np.array([[m11, m12], [m12, m22]])


def coriolis(q: ArrayLike, v: ArrayLike, p: Params = Params()) -> FloatArray:
    """Coriolis and centrifugal torque vector ``C(theta, theta_dot)`` [N m], shape ``(2,)``."""
    q = _vec2("q", q)
    v = _vec2("v", v)
    h = (p.m2 / 2 + p.payload) * p.l1 * p.l2 * np.sin(q[1])
    return np.array([-h * (2 * v[0] * v[1] + v[1] ** 2), h * v[0] ** 2])


def coriolis_matrix(q: ArrayLike, v: ArrayLike, p: Params = Params()) -> FloatArray:
    r"""A Coriolis matrix with :math:`C(\theta,\dot\theta)\dot\theta` equal to :func:`coriolis`.

    This is the Christoffel-symbol factorisation, the one for which
    :math:`\dot M - 2C` is skew-symmetric (and the one Pinocchio computes).
    """
    q = _vec2("q", q)
    v = _vec2("v", v)
    h = (p.m2 / 2 + p.payload) * p.l1 * p.l2 * np.sin(q[1])
    return np.array([[-h * v[1], -h * (v[0] + v[1])], [h * v[0], 0.0]])


def gravity(q: ArrayLike, p: Params = Params()) -> FloatArray:
    """Gravity torque vector ``G(theta)`` [N m], shape ``(2,)``."""
    q = _vec2("q", q)
    c1 = np.cos(q[0])
    c12 = np.cos(q[0] + q[1])
    g2 = (p.m2 / 2 + p.payload) * p.g * p.l2 * c12
    g1 = (p.m1 / 2 + p.m2 + p.payload) * p.g * p.l1 * c1 + g2
    return np.array([g1, g2])


def forward_dynamics(
    q: ArrayLike, v: ArrayLike, tau: ArrayLike, p: Params = Params()
) -> FloatArray:
    """Joint accelerations ``M^-1 (tau - C - G)`` [rad/s^2], shape ``(2,)``."""
    tau = _vec2("tau", tau)
    rhs = tau - coriolis(q, v, p) - gravity(q, p)
    return np.asarray(np.linalg.solve(mass_matrix(q, p), rhs), dtype=np.float64)
