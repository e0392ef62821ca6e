"""Constraint screening for the QP of :mod:`ilc.constrained.qp`: solve on the limit rows that can
matter.

Of the ``~2 N m`` limit rows of a constrained step only a few bind (18 of 32 000 on eq. 8 at
N = 8000 with the limits at 80 % of the free step's peak), and they bind near the samples where
the unconstrained step (or the last trial's solution) breaks the limits. The solver therefore
first sees only the rows within ``d`` samples of those *seed* rows (:func:`dilate`,
:func:`restrict`), about half the KKT system; a row left out that the solution violates is
added with its neighbourhood and the reduced QP solved again (constraint generation). The
result is checked against *every* row (then polished on the full QP, :mod:`ilc.constrained.solve`),
so screening changes the cost, never the answer.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ilc.constrained.qp import SparseQP


def neighbourhood(n_samples: int) -> int:
    """Samples ``d`` on each side of a seed row kept by :func:`dilate`: ``max(10, N // 200)``."""
    return max(10, n_samples // 200)


def dilate(qp: SparseQP, seeds: np.ndarray, d: int) -> np.ndarray:
    """``(n_in,)`` bool: the rows whose sample is within ``d`` samples of a seed row's.

    Args:
        qp: the QP (its :attr:`~ilc.constrained.qp.SparseQP.rows` metadata).
        seeds: ``(n_in,)`` bool.
        d: half-width [samples].
    """
    n_samples = qp.shape[0]
    hit = np.zeros(n_samples + 1, dtype=int)
    s = qp.rows[seeds, 0]
    np.add.at(hit, np.clip(s - d, 0, n_samples), 1)
    np.add.at(hit, np.clip(s + d + 1, 0, n_samples), -1)
    near = np.cumsum(hit)[:n_samples] > 0
    return near[qp.rows[:, 0]]


def restrict(qp: SparseQP, keep: np.ndarray) -> SparseQP:
    """The QP with only the limit rows ``keep`` (``(n_in,)`` bool)."""
    g = qp.G.tocsr()[keep].tocsc()
    return dataclasses.replace(qp, G=g, low=qp.low[keep], high=qp.high[keep], rows=qp.rows[keep])


def violated(qp: SparseQP, x: np.ndarray, tol: float) -> np.ndarray:
    """``(n_in,)`` bool: the rows ``x`` violates by more than ``tol``."""
    gx = qp.G @ x
    return (gx < qp.low - tol) | (gx > qp.high + tol)
