r"""Physically consistent inertial parameters: the pseudo-inertia and its log-Cholesky chart.

A rigid body's ten dynamic parameters, in Pinocchio's order (``Inertia.toDynamicParameters``),

.. math::

    \pi = [m,\; m c_x,\; m c_y,\; m c_z,\; I_{xx},\; I_{xy},\; I_{yy},\; I_{xz},\; I_{yz},
    \; I_{zz}]

(``I`` about the frame's origin, not the centre of mass), are physically consistent exactly
when the 4x4 pseudo-inertia

.. math::

    J(\pi) = \begin{bmatrix} \tfrac12 \operatorname{tr}(I)\, 1 - I & m c \\
    (m c)^T & m \end{bmatrix} = \int \begin{bmatrix} r \\ 1 \end{bmatrix}
    \begin{bmatrix} r \\ 1 \end{bmatrix}^T \mathrm{d}m

is positive definite (Wensing et al. 2017): positive mass, and principal moments about the
centre of mass that satisfy the triangle inequality. The log-Cholesky parameters
:math:`\theta \in \mathbb{R}^{10}` (Rucker and Wensing 2022) chart that set without
constraints: :math:`J = U U^T` with

.. math::

    U = e^{\alpha} \begin{bmatrix} e^{d_1} & s_{12} & s_{13} & t_1 \\ 0 & e^{d_2} & s_{23}
    & t_2 \\ 0 & 0 & e^{d_3} & t_3 \\ 0 & 0 & 0 & 1 \end{bmatrix}, \quad
    \theta = [\alpha, d_1, d_2, d_3, s_{12}, s_{23}, s_{13}, t_1, t_2, t_3]

(``pin.LogCholeskyParameters``' order). Pinocchio maps :math:`\theta \to \pi` and gives the
Jacobian; the inverse map (which Pinocchio does not bind) is the reversed Cholesky factor here.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from twolink_pin._validation import FloatArray

#: floor on the pseudo-inertia's eigenvalues when projecting, relative to its largest one
PROJECTION_FLOOR = 1e-9


def pseudo_inertia(pi: FloatArray) -> FloatArray:
    """The 4x4 pseudo-inertia ``J(pi)`` [kg, kg m, kg m^2] of one body's dynamic parameters."""
    return np.array(pin.PseudoInertia.FromDynamicParameters(np.asarray(pi, float)).toMatrix())


def is_consistent(pi: FloatArray, tol: float = 0.0) -> bool:
    """Whether ``pi`` (10,) is physically consistent: ``J(pi)`` positive definite.

    Args:
        pi: dynamic parameters, Pinocchio's order.
        tol: the smallest eigenvalue must exceed ``tol`` times the largest one.
    """
    eig = np.linalg.eigvalsh(pseudo_inertia(pi))
    return bool(eig[0] > tol * max(eig[-1], 0.0) and eig[-1] > 0.0)


def project_consistent(pi: FloatArray, floor: float = PROJECTION_FLOOR) -> FloatArray:
    """The nearest consistent parameters (in the pseudo-inertia's Frobenius norm).

    Eigenvalues of ``J(pi)`` below ``floor`` times the largest (or below an absolute
    ``1e-12``) are raised to it; a ``J`` with no positive eigenvalue becomes a tiny point mass
    at the origin.

    Args:
        pi: dynamic parameters (10,).
        floor: relative floor on the eigenvalues.

    Returns:
        Consistent dynamic parameters (10,).
    """
    eig, vec = np.linalg.eigh(pseudo_inertia(pi))
    top = max(float(eig[-1]), 1e-12)
    clipped = np.maximum(eig, max(floor * top, 1e-12))
    j_mat = (vec * clipped) @ vec.T
    return dynamic_from_pseudo(0.5 * (j_mat + j_mat.T))


def dynamic_from_pseudo(j_mat: FloatArray) -> FloatArray:
    """Dynamic parameters (10,) of a 4x4 pseudo-inertia matrix."""
    return np.array(pin.PseudoInertia.FromMatrix(np.asarray(j_mat, float)).toDynamicParameters())


def to_log_cholesky(pi: FloatArray) -> FloatArray:
    """Log-Cholesky parameters (10,) of consistent dynamic parameters ``pi`` (10,).

    Raises:
        numpy.linalg.LinAlgError: ``pi`` is not consistent (``J`` not positive definite).
    """
    j_mat = pseudo_inertia(pi)
    lower = np.linalg.cholesky(j_mat[::-1, ::-1])  # J reversed = L L^T
    u_mat = lower[::-1, ::-1]  # J = U U^T, U upper triangular
    scale = u_mat[3, 3]
    u_mat = u_mat / scale
    return np.array(
        [
            np.log(scale),
            np.log(u_mat[0, 0]),
            np.log(u_mat[1, 1]),
            np.log(u_mat[2, 2]),
            u_mat[0, 1],
            u_mat[1, 2],
            u_mat[0, 2],
            u_mat[0, 3],
            u_mat[1, 3],
            u_mat[2, 3],
        ]
    )


def from_log_cholesky(theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Dynamic parameters (10,) of log-Cholesky parameters ``theta`` (10,), and the Jacobian
    ``d pi / d theta`` (10, 10), both from ``pin.LogCholeskyParameters``."""
    lc = pin.LogCholeskyParameters(np.asarray(theta, float))
    return np.array(lc.toDynamicParameters()), np.array(lc.calculateJacobian())


def transform_matrix(placement: pin.SE3) -> FloatArray:
    r"""The linear map :math:`T` (10, 10) with :math:`\pi_{parent} = T \pi_{frame}`.

    It moves a body's dynamic parameters expressed in a frame to the frame's parent, whose
    placement is ``placement`` (``pin.SE3``); Pinocchio's ``SE3.act`` on an ``Inertia`` is
    linear in the dynamic parameters, so :math:`T` is read off by differences on a unit body.
    """
    unit = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0])
    base = placement.act(pin.Inertia.FromDynamicParameters(unit)).toDynamicParameters()
    out = np.empty((10, 10))
    for k in range(10):
        probe = unit.copy()
        probe[k] += 1.0
        moved = placement.act(pin.Inertia.FromDynamicParameters(probe)).toDynamicParameters()
        out[:, k] = moved - base
    return out


def random_body(rng: np.random.Generator, mass: float = 1.0, length: float = 0.3) -> FloatArray:
    """Random consistent dynamic parameters (10,) of a body about ``length`` [m] in size.

    Mass uniform in ``[0.5, 1.5] * mass`` [kg], centre of mass uniform in a cube of side
    ``length``, principal moments of a random box of sides up to ``length`` (so the triangle
    inequality holds strictly), in a random orientation. For tests and examples.
    """
    m = mass * rng.uniform(0.5, 1.5)
    com = rng.uniform(-0.5, 0.5, 3) * length
    sides = rng.uniform(0.2, 1.0, 3) * length
    box = pin.Inertia.FromBox(m, *sides)
    rot = pin.SE3(pin.Quaternion(rng.standard_normal(4)).normalized().matrix(), com)
    return np.array(rot.act(box).toDynamicParameters())
