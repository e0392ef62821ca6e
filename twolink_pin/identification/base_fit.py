r"""Base parameter estimates: weighted least squares with the prior, HAC standard errors.

With :math:`A` the base columns of the equations (:mod:`~twolink_pin.identification.
regressor`), rows weighted by each joint's residual deviation :math:`1/\sigma_j` (two-step:
the deviations come from the previous pass) and columns scaled to unit norm,
:math:`A_w = U S V^T`, keep the excited directions :math:`k` (singular values above
``threshold`` times the largest, :mod:`~twolink_pin.identification.excitation`). The data's
precision of :math:`\beta` and the estimate are

.. math::

    P = V_k S_k^2 \Omega^{-1} V_k^T, \qquad
    \hat\beta = \beta_0 + (P + P_0)^{-1} V_k S_k \Omega^{-1} U_k^T (b_w - A_w \beta_0),
    \qquad \operatorname{cov}\hat\beta = (P + P_0)^{-1},

with :math:`\Omega` the diagonal of the Newey-West (HAC) long-run covariance of the
per-point scores :math:`g_t = U_{k,t}^T r_t` (Bartlett weights over ``max_lag`` lags, within
each trial): each excited direction's own long-run variance (without a prior this is least
squares with sandwich standard errors; with few points per trial the full matrix would be
rank-deficient) and
:math:`P_0 = (B \Sigma_0 B^T)^{-1}` the prior's precision (the model arm's values
:math:`\beta_0 = B\phi_0`, :math:`\Sigma_0` from ``prior_weight``). Along excited directions
:math:`P \gg P_0` and this is least squares; along unexcited ones the data get no say and the
prior decides, instead of noise, or of the filter's small systematic error amplified by the
inverse of a tiny singular value (measured on a noise-free Panda trial: up to 600 prior
deviations off, when such a direction kept its data precision). Mixed directions split as
the prior says: hanging still, gravity sees :math:`m c_z + \epsilon\, m c_x` of the first
link, and the fit moves :math:`m c_z`, not :math:`m c_x`. The sandwich matters: the low-pass
makes the residuals correlated and concentrates them near the cutoff, far above the motion's
frequencies, so the plain :math:`s^2 (A^T A)^{-1}` is wrong (measured: three to ten times too
large here). Without a prior (``prior_weight=0``) the unexcited directions keep the model's
values and get infinite standard errors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from twolink_pin._validation import FloatArray
from twolink_pin.identification.excitation import Excitation, decompose, excitation

#: a base parameter whose variance is more than this share the prior's is not identified
PRIOR_SHARE = 0.5

#: passes of (weights, HAC) re-estimation; the first without the prior
_PASSES = 3


@dataclass(frozen=True)
class BaseFit:
    """Base parameter estimates.

    Attributes:
        beta: estimates ``(n_base,)``.
        standard_errors: ``(n_base,)`` (``inf`` where neither data nor prior determine one).
        covariance: ``(n_base, n_base)``.
        precision_root: ``R`` ``(n_base, n_base)`` with ``R^T R`` the data's precision ``P``
            (no prior), for the consistent fit.
        identified: per base parameter, whether the data determine it (the prior's share of
            its variance at most :data:`PRIOR_SHARE`).
        sigma: per-row-kind residual deviation used as weight [N m, or J].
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
    prior_cov: FloatArray | None,
    base_names: tuple[str, ...],
    threshold: float,
    max_lag: int,
) -> BaseFit:
    """Estimate ``beta`` in ``a beta = b`` (rows point-major, ``len(b) / sum(n_points)`` per
    point) with the prior ``N(beta0, prior_cov)`` (``None``: no prior)."""
    n_rows = a.shape[0]
    per_point = n_rows // sum(n_points)
    floor = 1e-12 * max(float(np.sqrt(np.mean(b**2))), 1e-300)
    sigma = np.ones(per_point)
    beta = beta0.copy()
    omega = None
    for k in range(_PASSES):
        w = np.tile(1.0 / sigma, sum(n_points))
        dec = decompose(a * w[:, None])
        prior_s = None  # pass 0: plain LS, for the residuals
        if prior_cov is not None and k > 0:
            prior_s = prior_cov * np.outer(dec.scale, dec.scale)
        keep = dec.s > threshold * dec.s[0]  # unexcited directions: no data precision
        u, s, vt = dec.u[:, keep], dec.s[keep], dec.vt[keep]
        om = np.eye(len(s)) if omega is None or omega.shape[0] != len(s) else omega
        z = u.T @ (w * (b - a @ beta0))
        beta_s, cov_s, p_data = _solve(s, vt, om, z, prior_s)
        beta = beta0 + beta_s / dec.scale
        resid = (b - a @ beta).reshape(-1, per_point)
        dof = max(n_rows - len(s), 1) / n_rows
        sigma = np.maximum(np.sqrt(np.mean(resid**2, axis=0) / dof), floor)
        r_w = (b - a @ beta) * w / np.sqrt(dof)
        scores = (u * r_w[:, None]).reshape(-1, per_point, len(s)).sum(axis=1)
        omega = hac(scores, n_points, max_lag)
    inv_scale = np.outer(1.0 / dec.scale, 1.0 / dec.scale)
    cov = cov_s * inv_scale
    if prior_s is None:
        unexcited = np.linalg.norm(dec.vt[~keep], axis=0) > 1e-12
        identified = ~unexcited
        se = np.where(unexcited, np.inf, np.sqrt(np.maximum(np.diag(cov), 0.0)))
    else:
        from_prior = np.diag(cov_s @ np.linalg.inv(prior_s) @ cov_s)
        identified = from_prior <= PRIOR_SHARE * np.diag(cov_s)
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    eig, vec = np.linalg.eigh(0.5 * (p_data + p_data.T))
    root = (vec * np.sqrt(np.maximum(eig, 0.0))).T * dec.scale
    return BaseFit(beta, se, cov, root, identified, sigma, excitation(dec, base_names, threshold))


def _solve(
    s: FloatArray, vt: FloatArray, omega: FloatArray, z: FloatArray, prior_s: FloatArray | None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(delta beta, covariance, data precision)`` in scaled coordinates.

    Only the diagonal of ``omega`` is used (each direction's long-run variance): with fewer
    points per trial than base parameters the full matrix is rank-deficient, and weighting by
    its inverse fits noise (measured: a Panda trial at 2 Hz, 32 points for 43 parameters,
    thousands of standard errors off).
    """
    om = np.maximum(np.diag(omega), 1e-300)
    p_data = (vt.T * (s**2 / om)) @ vt
    if prior_s is None:  # least squares on the kept directions
        return vt.T @ (z / s), (vt.T * (om / s**2)) @ vt, p_data
    cov = np.linalg.inv(p_data + np.linalg.inv(prior_s))
    return cov @ (vt.T @ (s * z / om)), cov, p_data


def hac(scores: FloatArray, n_points: tuple[int, ...], max_lag: int) -> FloatArray:
    r"""Newey-West long-run covariance :math:`\sum_t \sum_{|l| \le L} (1 - \tfrac{|l|}{L+1})
    g_t g_{t+l}^T` of per-point scores ``(n_points_total, k)``, within each trial.

    Computed as :math:`\frac{1}{L+1} \sum_t S_t S_t^T` over the moving sums :math:`S_t` of
    :math:`L + 1` scores (zero-padded at the trial's ends): each pair ``l`` apart falls in
    ``L + 1 - l`` of them, so this is the Bartlett sum exactly, in ``O(n k^2)``.
    """
    k = scores.shape[1]
    out = np.zeros((k, k))
    start = 0
    for n in n_points:
        g = scores[start : start + n]
        start += n
        lag = min(max_lag, n - 1)
        padded = np.concatenate([np.zeros((lag + 1, k)), g, np.zeros((lag, k))])
        cum = np.cumsum(padded, axis=0)
        sums = cum[lag + 1 :] - cum[: -lag - 1]  # windows of lag + 1 scores
        out += sums.T @ sums / (lag + 1)
    return out
