r"""Ridge regression with the regularization chosen by cross-validation over groups of rows.

For one joint's rows :math:`X w \approx y` (columns scaled to unit RMS), the fit for weight
:math:`\lambda` is :math:`w_\lambda = (X^\top X + \lambda n I)^{-1} X^\top y` (``n`` rows, so
:math:`\lambda` is relative to the data's mean square). Each candidate :math:`\lambda` of the
grid is scored by the held-out squared error summed over the folds (each fold leaves out one
group: a trial, or a block of samples); the smallest score wins (ties: the larger
:math:`\lambda`). Every candidate is finite, so is the choice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from twolink_pin._validation import FloatArray

#: the candidate regularizations (relative to the mean square of the scaled columns)
DEFAULT_GRID: FloatArray = np.logspace(-12, 2, 15)


@dataclass(frozen=True)
class RidgeFit:
    """One joint's fit.

    Attributes:
        coefficients: ``(p,)`` in the columns' own units.
        regularization: the chosen :math:`\\lambda`.
        cv_rms: held-out RMS error per candidate of the grid ``(n_grid,)``.
        held_out: held-out residual of every row at the chosen :math:`\\lambda` ``(n,)``
            (each row predicted by the fit that left its group out).
    """

    coefficients: FloatArray
    regularization: float
    cv_rms: FloatArray
    held_out: FloatArray


def _solve(xtx: FloatArray, xty: FloatArray, n: int, lam: float) -> FloatArray:
    p = xtx.shape[0]
    return np.asarray(np.linalg.solve(xtx + lam * n * np.eye(p), xty))


def fit_ridge(
    x: FloatArray, y: FloatArray, groups: np.ndarray, grid: FloatArray = DEFAULT_GRID
) -> RidgeFit:
    """Fit ``y ≈ x w`` with :math:`\\lambda` chosen by leave-one-group-out.

    Args:
        x: ``(n, p)`` columns.
        y: ``(n,)`` targets.
        groups: ``(n,)`` integer fold label of each row (at least two distinct).
        grid: candidate :math:`\\lambda` values, finite and > 0.
    """
    grid = np.asarray(grid, dtype=float)
    scale = np.sqrt(np.mean(x**2, axis=0))
    scale[scale == 0] = 1.0
    xs = x / scale
    labels = np.unique(groups)
    xtx_all, xty_all = xs.T @ xs, xs.T @ y
    sse = np.zeros(len(grid))
    held = np.zeros((len(y), len(grid)))
    for g in labels:
        test = groups == g
        xt, yt = xs[test], y[test]
        xtx, xty = xtx_all - xt.T @ xt, xty_all - xt.T @ yt
        n_train = int(np.count_nonzero(~test))
        e, v = np.linalg.eigh(xtx)  # every lambda at once: w = V (E + lam n)^-1 V^T X^T y
        w = v @ ((v.T @ xty)[:, None] / (e[:, None] + grid[None, :] * n_train))
        r = yt[:, None] - xt @ w
        sse += np.sum(r**2, axis=0)
        held[test] = r
    scores = sse[::-1]
    best = len(grid) - 1 - int(np.argmin(scores))  # ties: the larger lambda
    lam = float(grid[best])
    w = _solve(xtx_all, xty_all, len(y), lam) / scale
    return RidgeFit(w, lam, np.sqrt(sse / len(y)), held[:, best])
