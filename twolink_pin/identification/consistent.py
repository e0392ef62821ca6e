r"""The physically consistent estimate: a convex fit over positive definite pseudo-inertias.

The unknowns :math:`\phi` minimise

.. math::

    f(\phi) = \tfrac12 \lVert R (B \phi - \hat\beta) \rVert^2
    + \tfrac{\lambda}{2} \lVert D^{-1} (\phi - \phi_0) \rVert^2
    \quad \text{subject to} \quad J_i(\phi) \succ 0, \;\; \phi_{joint} \ge 0,

with :math:`R^T R` the data's precision of the base estimate :math:`\hat\beta`
(:mod:`~twolink_pin.identification.base_fit`; the base estimate and its precision summarise
the linear model's data, so this is the weighted torque fit reduced to ``n_base`` rows),
:math:`B` the base parameter matrix, the prior (the model arm, :math:`\phi_0`) weighted by
``prior_weight`` :math:`\lambda` with per-parameter scales :math:`D`, each inertial block's
pseudo-inertia :math:`J_i` (``pin.PseudoInertia``, linear in :math:`\phi`) positive definite
and friction and armature non-negative. The problem is convex (a quadratic over linear matrix
inequalities, Wensing et al. 2017), so it is solved to its global optimum by a log-barrier
interior-point method: damped Newton steps on

.. math:: t f(\phi) - \sum_i \log\det J_i(\phi) - \sum_j \log \phi_j

for growing :math:`t`, until the duality gap :math:`\nu / t` (:math:`\nu = 4 n_{bodies} +
n_{joint}`) is below ``GAP``. Newton's method is affine invariant, which matters here: the
data fix some combinations a million times more tightly than others. (The log-Cholesky chart
with ``scipy.optimize.least_squares`` was tried first and stalls on that anisotropy: on the
Panda, ``trf``, ``dogbox`` and ``lm`` ended, at 2000 evaluations or stalled, at costs from
140 to 1e7, tens of standard errors off the optimum.) It starts from the prior (a convex problem
has one optimum: the start only has to be strictly feasible), each body moved inside the
consistent set.
Standard errors come from the regularised normal matrix :math:`((RB)^T RB + \lambda D^{-2})^{-1}`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import solve_triangular

from twolink_pin._validation import FloatArray
from twolink_pin.identification import parameters as lc

#: duality gap at which the barrier method stops (the cost is in squared standard errors:
#: the optimum's cost is known to 1e-6 of one)
GAP = 1e-6

#: prior weight used when none is given: the fit's free directions would otherwise run off
MIN_PRIOR_WEIGHT = 1e-9

#: the data's precision is capped at this times the prior's (in the scaled variables): a data
#: standard error below 1e-4 of the prior's counts as 1e-4 of it. Standard errors cover noise,
#: not the filter's or the model's systematic errors; on (nearly) noise-free data a nearly
#: uncapped precision let a base estimate's tiny inconsistencies drive the fit along weakly
#: determined directions to absurd bodies (measured with a cap of 1e14, before unexcited
#: directions were left to the prior: 2.7e7 kg links on a noise-free Panda trial)
MAX_CONTRAST = 1e8

#: the start's pseudo-inertia eigenvalues are raised to this, relative to the largest
_START_FLOOR = 1e-4

_MAX_NEWTON = 60
#: a body's pseudo-inertia must keep this ratio of smallest to largest eigenvalue (else it
#: counts as infeasible: numerically singular)
_MARGIN = 1e-12
_MU = 30.0
#: Newton decrement at which a centring step is done
_CENTRED = 1e-8


@dataclass(frozen=True)
class ConsistentFit:
    """The physically consistent estimate.

    Attributes:
        phi: estimates of the unknowns ``(n,)``.
        standard_errors: ``(n,)`` from the regularised normal matrix (``inf`` where neither
            data nor prior determine a parameter).
        covariance: ``(n, n)``.
        success: whether the barrier method reached its duality gap.
        message: how it ended.
        n_iterations: Newton steps taken.
    """

    phi: FloatArray
    standard_errors: FloatArray
    covariance: FloatArray
    success: bool
    message: str
    n_iterations: int


def _basis() -> FloatArray:
    """``E_k`` (10, 4, 4): the pseudo-inertia of unit dynamic parameter ``k``."""
    return np.array([lc.pseudo_inertia(np.eye(10)[k]) for k in range(10)])


def fit_consistent(
    precision_root: FloatArray,
    beta: FloatArray,
    base_matrix: FloatArray,
    n_inertial: int,
    phi0: FloatArray,
    scale: FloatArray,
    prior_weight: float,
) -> ConsistentFit:
    """The consistent estimate (the first ``n_inertial`` unknowns are bodies of 10, the rest
    bounded below by 0), starting from the prior ``phi0`` moved inside the feasible set."""
    n = base_matrix.shape[1]
    n_blocks = n_inertial // 10
    weight = max(prior_weight, MIN_PRIOR_WEIGHT)
    # variables y = phi / scale: the prior term is then isotropic
    u, s, vt = np.linalg.svd(precision_root @ base_matrix * scale, full_matrices=False)
    y_data = vt.T @ ((u.T @ (precision_root @ beta)) / np.maximum(s, 1e-300))
    rbd = np.minimum(s, np.sqrt(MAX_CONTRAST * weight))[:, None] * vt  # capped precision
    target = rbd @ y_data
    y0 = phi0 / scale
    hess = rbd.T @ rbd + weight * np.eye(n)
    chol_h = np.linalg.cholesky(hess)  # Newton steps are solved in z = L^T y: see _newton
    # L^-1 once (L is triangular, its condition at most sqrt(MAX_CONTRAST)): every Newton step
    # is then three small products, not three LAPACK calls (about 50 us each through SciPy)
    l_inv = solve_triangular(chol_h, np.eye(n), lower=True)
    basis_y = _basis()[None] * scale[:n_inertial].reshape(n_blocks, 10, 1, 1)  # (b, 10, 4, 4)
    nu = 4 * n_blocks + (n - n_inertial)

    def cost(y: FloatArray) -> float:
        r = rbd @ y - target
        return float(0.5 * r @ r + 0.5 * weight * (y - y0) @ (y - y0))

    def gradient(y: FloatArray) -> FloatArray:
        return rbd.T @ (rbd @ y - target) + weight * (y - y0)

    def pseudo(y: FloatArray) -> FloatArray:
        return np.einsum("bk,bkij->bij", y[:n_inertial].reshape(n_blocks, 10), basis_y)

    def barrier_value(y: FloatArray) -> float:
        """The barrier at ``y`` (``inf`` outside the feasible set, to rounding)."""
        if np.any(y[n_inertial:] <= 0.0):
            return float("inf")
        eig = np.linalg.eigvalsh(pseudo(y))
        if not np.all(eig[:, 0] > _MARGIN * eig[:, -1]):
            return float("inf")  # (numerically) singular: its inverse would be noise
        return -float(np.sum(np.log(eig))) - float(np.sum(np.log(y[n_inertial:])))

    def barrier_derivatives(y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Gradient and Hessian of the barrier."""
        grad, h = np.zeros(n), np.zeros((n, n))
        g_k = np.einsum("bij,bkjl->bkil", np.linalg.inv(pseudo(y)), basis_y)  # J^-1 E_k
        grad[:n_inertial] = -np.trace(g_k, axis1=2, axis2=3).reshape(-1)
        blocks = np.einsum("bkij,blji->bkl", g_k, g_k)
        for i in range(n_blocks):
            h[10 * i : 10 * i + 10, 10 * i : 10 * i + 10] = blocks[i]
        rest = y[n_inertial:]
        grad[n_inertial:] = -1.0 / rest
        h[n_inertial:, n_inertial:] += np.diag(1.0 / rest**2)
        return grad, h

    def max_step(y: FloatArray, step: FloatArray) -> float:
        """The largest ``alpha <= 1`` keeping ``y + alpha step`` strictly feasible (x 0.99)."""
        alpha = 1.0
        if n_blocks:
            chol = np.linalg.cholesky(pseudo(y))  # y is feasible
            d_j = np.einsum("bk,bkij->bij", step[:n_inertial].reshape(n_blocks, 10), basis_y)
            l_inv = np.linalg.inv(chol)
            lam = np.linalg.eigvalsh(l_inv @ d_j @ np.swapaxes(l_inv, 1, 2))[:, 0]
            if np.any(lam < 0):
                alpha = min(alpha, 0.99 / float(np.max(-lam)))
        rest, d_rest = y[n_inertial:], step[n_inertial:]
        neg = d_rest < 0
        if np.any(neg):
            alpha = min(alpha, 0.99 * float(np.min(-rest[neg] / d_rest[neg])))
        return alpha

    y = _strictly_feasible(phi0, n_inertial, scale) / scale
    y_free = np.linalg.solve(hess, rbd.T @ target + weight * y0)
    t = nu / max(cost(y) - cost(y_free), 1.0)
    steps = 0
    while True:
        for _ in range(_MAX_NEWTON):
            b_grad, b_hess = barrier_derivatives(y)
            grad = t * gradient(y) + b_grad
            step = _newton(l_inv, t, b_hess, grad)
            decrement = float(-grad @ step)
            if decrement < _CENTRED:
                break
            value = t * cost(y) + barrier_value(y)
            alpha = max_step(y, step)
            while alpha > 1e-10:
                trial = y + alpha * step
                if t * cost(trial) + barrier_value(trial) <= value - 0.25 * alpha * decrement:
                    break
                alpha *= 0.5
            else:
                break  # no decrease left at this precision: centred enough
            y = y + alpha * step
            steps += 1
        if nu / t < GAP:
            success, message = True, f"duality gap {nu / t:.1e} below {GAP:g}"
            break
        if steps > 40 * _MAX_NEWTON:
            success, message = False, f"stopped after {steps} Newton steps, gap {nu / t:.1e}"
            break
        t *= _MU
    normal = (precision_root @ base_matrix).T @ (precision_root @ base_matrix)
    cov, se = _covariance(normal + np.diag(prior_weight / scale**2))
    return ConsistentFit(y * scale, se, cov, success, message, steps)


def _newton(l_inv: FloatArray, t: float, b_hess: FloatArray, grad: FloatArray) -> FloatArray:
    """The Newton step ``-(t H + H_b)^-1 g`` with ``H = L L^T`` (``l_inv = L^-1``), solved in
    ``z = L^T y``, where the quadratic part is ``t I``: the data make ``H`` itself too
    ill-conditioned to factor ``t H + H_b`` directly."""
    w_hess = l_inv @ b_hess @ l_inv.T
    w_grad = l_inv @ grad
    system = t * np.eye(len(grad)) + 0.5 * (w_hess + w_hess.T)
    try:
        dz = -np.linalg.solve(system, w_grad)
    except np.linalg.LinAlgError:  # a body on the boundary: its barrier curvature is huge
        dz = -np.linalg.lstsq(system, w_grad, rcond=None)[0]
    return np.asarray(l_inv.T @ dz)


def _strictly_feasible(phi: FloatArray, n_inertial: int, scale: FloatArray) -> FloatArray:
    """``phi`` with each body's pseudo-inertia moved well inside (a body of zeros, the
    unknown payload's prior, becomes a small sphere) and joint parameters > 0."""
    out = phi.copy()
    for i in range(n_inertial // 10):
        sl = slice(10 * i, 10 * i + 10)
        if np.all(phi[sl] == 0.0):
            mass, radius = 1e-2 * scale[sl][0], 0.1 * np.sqrt(scale[sl][4] / scale[sl][0])
            out[sl] = pin.Inertia.FromSphere(mass, radius).toDynamicParameters()
        else:
            out[sl] = lc.project_consistent(phi[sl], _START_FLOOR)
    rest = out[n_inertial:]
    out[n_inertial:] = np.maximum(rest, 1e-3 * scale[n_inertial:])
    return out


def _covariance(normal: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Inverse of a symmetric PSD matrix and the square roots of its diagonal (``inf`` on
    directions it does not determine)."""
    eig, vec = np.linalg.eigh(normal)
    good = eig > 1e-12 * max(float(eig[-1]), 1e-300)
    cov = (vec[:, good] / eig[good]) @ vec[:, good].T
    loose = np.linalg.norm(vec[:, ~good], axis=1) > 1e-6
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    se[loose] = np.inf
    return cov, se
