r"""The two estimates: base parameters by weighted least squares, then consistent parameters.

**Base parameters.** With :math:`A_\beta` the base columns of the torque equations,
two-step weighted least squares: an unweighted fit gives each joint's residual deviation
:math:`\sigma_j`, and rows are then weighted by :math:`1/\sigma_j`. On the weighted,
column-scaled :math:`A_w = U S V^T` the estimate keeps only excited directions
(:mod:`~twolink_pin.identification.excitation`), the rest from the prior :math:`\beta_0`:

.. math::

    \hat\beta = \beta_0 + V_k S_k^{-1} U_k^T (b_w - A_w \beta_0), \quad
    \operatorname{cov}\hat\beta = V_k S_k^{-1}\, \Omega\, S_k^{-1} V_k^T,

with :math:`\Omega` the Newey-West (HAC) long-run covariance of the per-point scores
:math:`g_t = U_{k,t}^T r_t` (Bartlett weights over ``max_lag`` lags, within each trial). The
low-pass makes neighbouring residuals correlated and concentrates them near the cutoff, far
above the motion's own frequencies: the plain :math:`s^2 (A^T A)^{-1}` would be wrong either
way (measured: three to ten times too large here), the sandwich is not.

**Consistent parameters.** The unknowns :math:`\phi(x)`, inertial blocks through log-Cholesky
parameters (:mod:`~twolink_pin.identification.parameters`), friction and armature bounded
below by 0, minimise (``scipy.optimize.least_squares``, ``dogbox``, analytic Jacobian;
``trf`` crawls when a bound is active)

.. math::

    \lVert R (B \phi(x) - \hat\beta) \rVert^2
    + \lambda \lVert D^{-1} (\phi(x) - \phi_0) \rVert^2,

with :math:`R^T R` the data's precision of :math:`\hat\beta` (the pseudo-inverse of its
covariance: nothing along unexcited directions) and :math:`B` the base parameter matrix: the
base estimate is a sufficient statistic of the linear model, so this is the weighted
torque fit reduced to ``k`` rows. The prior (the model arm, :math:`\phi_0`) is weighted by
``prior_weight`` :math:`\lambda` with per-parameter scales :math:`D` (so that
:math:`D/\sqrt\lambda` is the prior's standard deviation). It starts from the prior-metric
least-norm :math:`\phi` with :math:`B\phi = \hat\beta`, each body projected onto
consistency. Standard errors come from the regularised normal matrix
:math:`((RB)^T RB + \lambda D^{-2})^{-1}`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from twolink_pin._validation import FloatArray
from twolink_pin.identification import parameters as lc
from twolink_pin.identification.excitation import Excitation, decompose, excitation

#: bound on the log-Cholesky parameters' logarithms (alpha, d1..d3): exp(2 * 25) ~ 5e21
_LOG_BOUND = 25.0

#: the prior's pseudo-inertia eigenvalues are raised to this, relative to the largest (a
#: rod's J is singular)
_PRIOR_FLOOR = 1e-8

#: a base parameter with more than this (norm) in the unexcited directions is not identified
_UNEXCITED_SHARE = 0.1


@dataclass(frozen=True)
class BaseFit:
    """Weighted least squares of the base parameters.

    Attributes:
        beta: estimates ``(n_base,)``.
        standard_errors: ``(n_base,)``; NaN where the motion does not identify it.
        covariance: ``(n_base, n_base)`` (zero along the unexcited directions).
        precision_root: ``(k, n_base)`` ``R`` with ``R^T R`` the data's precision of
            :attr:`beta` (the pseudo-inverse of :attr:`covariance`), ``k`` excited directions.
        identified: per base parameter, whether the motion determines it.
        sigma: per-joint residual deviation used as weight [N m].
        excitation: the singular value report.
    """

    beta: FloatArray
    standard_errors: FloatArray
    covariance: FloatArray
    precision_root: FloatArray
    identified: NDArray[np.bool_]
    sigma: FloatArray
    excitation: Excitation


def fit_base(
    a: FloatArray,
    b: FloatArray,
    n_points: tuple[int, ...],
    beta0: FloatArray,
    base_names: tuple[str, ...],
    threshold: float,
    max_lag: int,
) -> BaseFit:
    """Two-step weighted, truncated least squares of ``a beta = b`` (rows point-major), with
    the HAC covariance of ``max_lag`` lags."""
    n_rows, n = a.shape
    nv = n_rows // sum(n_points)
    floor = 1e-12 * max(float(np.sqrt(np.mean(b**2))), 1e-300)
    sigma = np.ones(nv)
    for _ in range(2):
        w = np.tile(1.0 / sigma, sum(n_points))
        dec = decompose(a * w[:, None])
        keep = dec.s >= threshold * dec.s[0] if dec.s.size else np.zeros(0, bool)
        u_k, s_k, vt_k = dec.u[:, keep], dec.s[keep], dec.vt[keep]
        beta = beta0 + (vt_k.T @ ((u_k.T @ (w * (b - a @ beta0))) / s_k)) / dec.scale
        resid = (b - a @ beta).reshape(-1, nv)
        dof = max(n_rows - int(keep.sum()), 1) / n_rows
        sigma = np.maximum(np.sqrt(np.mean(resid**2, axis=0) / dof), floor)
    r_w = (b - a @ beta) * w / np.sqrt(dof)
    scores = (u_k * r_w[:, None]).reshape(-1, nv, u_k.shape[1]).sum(axis=1)
    middle = hac(scores, n_points, max_lag) / np.outer(s_k, s_k)  # cov in V_k coordinates
    eig, vec = np.linalg.eigh(0.5 * (middle + middle.T))
    eig = np.maximum(eig, 1e-300)
    cov = (vt_k.T @ middle @ vt_k) / np.outer(dec.scale, dec.scale)
    root = ((vec / np.sqrt(eig)).T @ vt_k) * dec.scale
    share = np.linalg.norm(dec.vt[~keep], axis=0) if (~keep).any() else np.zeros(n)
    identified = share <= _UNEXCITED_SHARE
    se = np.where(identified, np.sqrt(np.maximum(np.diag(cov), 0.0)), np.nan)
    report = excitation(dec, base_names, threshold)
    return BaseFit(beta, se, cov, root, identified, sigma, report)


def hac(scores: FloatArray, n_points: tuple[int, ...], max_lag: int) -> FloatArray:
    r"""Newey-West long-run covariance :math:`\sum_{|l| \le L} (1 - \tfrac{|l|}{L+1})
    \sum_t g_t g_{t+l}^T` of per-point scores ``(n_points_total, k)``, within each trial."""
    k = scores.shape[1]
    out = np.zeros((k, k))
    start = 0
    for n in n_points:
        g = scores[start : start + n]
        start += n
        out += g.T @ g
        for lag in range(1, min(max_lag, n - 1) + 1):
            c = g[lag:].T @ g[: n - lag] * (1.0 - lag / (max_lag + 1))
            out += c + c.T
    return out


@dataclass(frozen=True)
class ConsistentFit:
    """The physically consistent estimate.

    Attributes:
        phi: estimates of the unknowns ``(n,)``.
        standard_errors: ``(n,)`` from the regularised normal matrix (``inf`` where neither
            data nor prior determine a parameter).
        covariance: ``(n, n)``.
        success: whether the solver met its tolerance.
        message: the solver's message.
        n_evaluations: residual evaluations.
    """

    phi: FloatArray
    standard_errors: FloatArray
    covariance: FloatArray
    success: bool
    message: str
    n_evaluations: int


def fit_consistent(
    precision_root: FloatArray,
    beta: FloatArray,
    base_matrix: FloatArray,
    n_inertial: int,
    phi0: FloatArray,
    phi_start: FloatArray,
    scale: FloatArray,
    prior_weight: float,
    min_extent: float,
) -> ConsistentFit:
    """Solve the regularised, consistent problem on the base estimate: data term
    ``||R (B phi - beta)||^2`` (``R = precision_root``); the first ``n_inertial`` unknowns
    are inertial blocks of 10, whose log-Cholesky diagonal :math:`e^{d_i}` is kept above
    ``min_extent`` [m] (a body at least that thick along each axis: a strict margin inside
    the consistent set, where the solver converges; a thin rod sits on its boundary)."""
    n = base_matrix.shape[1]
    n_blocks = n_inertial // 10
    target = phi0.copy()  # a prior on the consistent set's boundary (a thin rod) moved inside
    for i in range(n_blocks):
        sl = slice(10 * i, 10 * i + 10)
        if np.any(phi0[sl] != 0.0):
            target[sl] = lc.project_consistent(phi0[sl], _PRIOR_FLOOR)
    r_mat = precision_root @ base_matrix
    rhs = precision_root @ beta
    root = np.sqrt(prior_weight) / scale

    def unpack(x: FloatArray) -> tuple[FloatArray, FloatArray]:
        phi = x.copy()
        jac = np.eye(n)
        for i in range(n_blocks):
            sl = slice(10 * i, 10 * i + 10)
            phi[sl], jac[sl, sl] = lc.from_log_cholesky(x[sl])
        return phi, jac

    def residual(x: FloatArray) -> FloatArray:
        phi, _ = unpack(x)
        return np.concatenate([r_mat @ phi - rhs, root * (phi - target)])

    def jacobian(x: FloatArray) -> FloatArray:
        _, jac = unpack(x)
        return np.vstack([r_mat @ jac, root[:, None] * jac])

    x0 = phi_start.copy()
    for i in range(n_blocks):
        sl = slice(10 * i, 10 * i + 10)
        x0[sl] = lc.to_log_cholesky(lc.project_consistent(phi_start[sl]))
    lower, upper = np.full(n, -np.inf), np.full(n, np.inf)
    alphas = 10 * np.arange(n_blocks)
    diags = (alphas[:, None] + np.arange(1, 4)).reshape(-1)
    lower[alphas], upper[alphas] = -_LOG_BOUND, _LOG_BOUND  # exp() stays finite
    lower[diags], upper[diags] = np.log(min_extent), _LOG_BOUND
    lower[n_inertial:] = 0.0
    x0 = np.clip(x0, lower, upper)
    sol = least_squares(
        residual, x0, jac=jacobian, bounds=(lower, upper), method="dogbox",
        ftol=1e-10, xtol=1e-10, gtol=1e-10, max_nfev=200,
    )  # fmt: skip
    phi, _ = unpack(sol.x)
    normal = r_mat.T @ r_mat + np.diag(root**2)
    cov, se = _covariance(normal)
    return ConsistentFit(phi, se, cov, bool(sol.success), str(sol.message), int(sol.nfev))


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


def least_norm(
    base_matrix: FloatArray, beta: FloatArray, phi0: FloatArray, scale: FloatArray
) -> FloatArray:
    """The ``phi`` nearest ``phi0`` in the ``scale`` metric with ``base_matrix phi = beta``."""
    bs = base_matrix * scale
    correction, *_ = np.linalg.lstsq(bs, beta - base_matrix @ phi0, rcond=None)
    return phi0 + scale * correction
