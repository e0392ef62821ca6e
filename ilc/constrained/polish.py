"""Exact solution of the QP of :mod:`ilc.constrained.qp` on a guessed active set: :func:`polish`.

With the active limit rows ``G_a w = t_a`` (each at its lower or upper bound) held as
equalities, the KKT system

.. math::

    \\begin{bmatrix} P & A_{eq}^T & G_a^T \\\\ A_{eq} & 0 & 0 \\\\ G_a & 0 & 0 \\end{bmatrix}
    \\begin{bmatrix} w \\\\ y_{eq} \\\\ y_a \\end{bmatrix}
    = \\begin{bmatrix} -q \\\\ b_{eq} \\\\ t_a \\end{bmatrix}

is solved by a sparse LU factorisation (O(N) non-zeros: the matrix is banded up to a
permutation). The result is exact to rounding, whatever tolerance found the set. It is the
optimum when it also satisfies the rest of the KKT conditions: every other row within its bounds
and every active multiplier of the right sign (``y <= 0`` at a lower bound, ``>= 0`` at an upper
one); :class:`Polished` reports both checks.

Active rate rows link the samples of one input into runs; two active amplitude rows in one run
fix the same degree of freedom twice (a singular system). :func:`resolve_conflicts` keeps one
amplitude row per run (in exactly degenerate cases, e.g. ``u_max - u_min`` an integer multiple
of ``du_max``, the dropped row is implied by the others, but the multiplier check may then fail).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilc.constrained.qp import SparseQP


@dataclass(frozen=True)
class Polished:
    """A KKT solve on an active set.

    Attributes:
        x: primal ``(V,)``; y_in: multipliers of the limit rows ``(n_in,)`` (0 off the set);
        lower, upper: ``(n_in,)`` bool, the set used; violation: largest violation of a limit
        row [its units]; wrong_sign: largest wrong-signed active multiplier, relative to the
        largest one (0 when all are right).
    """

    x: np.ndarray
    y_in: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    violation: float
    wrong_sign: float

    def wrong_signed(self, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` bool: the active rows whose multiplier has the wrong sign."""
        y_tol = tol * max(float(np.max(np.abs(self.y_in), initial=0.0)), np.finfo(float).tiny)
        return self.lower & (self.y_in > y_tol), self.upper & (self.y_in < -y_tol)

    def is_optimal(self, qp: SparseQP, tol: float = 1e-9) -> bool:
        """Whether both checks hold to ``tol`` (relative to ``1 + max |finite bound|``)."""
        return self.violation <= tol * bound_scale(qp) and self.wrong_sign <= tol


def bound_scale(qp: SparseQP) -> float:
    """``1 + max |finite bound|`` of the limit rows."""
    bounds = np.concatenate([qp.low, qp.high])
    return 1.0 + float(np.max(np.abs(bounds[np.isfinite(bounds)]), initial=0.0))


def objective(qp: SparseQP, x: np.ndarray) -> float:
    """``1/2 x^T P x + q^T x`` (``P`` stored as its upper triangle)."""
    px = qp.P @ x + qp.P.T @ x - qp.P.diagonal() * x
    return float(0.5 * x @ px + qp.q @ x)


def _kkt_solve(qp: SparseQP, rows: np.ndarray, target: np.ndarray) -> np.ndarray | None:
    """``(w, y_eq, y_a)`` of the equality-constrained KKT system, or None if singular."""
    import scipy.sparse as sp  # lazy: keeps `import ilc` cheap
    import scipy.sparse.linalg as spla

    p_full = qp.P + sp.triu(qp.P, 1, format="csc").T
    cons = sp.vstack([qp.A_eq, qp.G[rows]], format="csc")
    kkt = sp.bmat([[p_full, cons.T], [cons, None]], format="csc")
    rhs = np.concatenate([-qp.q, qp.b_eq, target])
    try:
        sol = spla.splu(kkt).solve(rhs)
    except RuntimeError:  # SuperLU: "Factor is exactly singular"
        return None
    return np.asarray(sol) if np.all(np.isfinite(sol)) else None


def resolve_conflicts(qp: SparseQP, active: np.ndarray, priority: np.ndarray) -> np.ndarray:
    """Keep one amplitude row per run of active rate rows (the one of highest ``priority``).

    Args:
        qp: the QP (its :attr:`~ilc.constrained.qp.SparseQP.rows` metadata).
        active: ``(n_in,)`` bool candidate set.
        priority: ``(n_in,)`` float.

    Returns:
        The reduced ``(n_in,)`` bool set.
    """
    out = active.copy()
    n_samples = qp.shape[0]
    sample, inp, rate = qp.rows[:, 0], qp.rows[:, 1], qp.rows[:, 2] == 1
    for i in np.unique(inp[active & ~rate]):
        linked = np.zeros(max(n_samples - 1, 0), dtype=bool)
        linked[sample[active & rate & (inp == i)]] = True
        run = np.concatenate([[0], np.cumsum(~linked)])  # run label of every sample
        box = np.flatnonzero(active & ~rate & (inp == i))
        order = box[np.lexsort((-priority[box], run[sample[box]]))]
        labels = run[sample[order]]
        first = np.concatenate([[True], labels[1:] != labels[:-1]])
        out[order[~first]] = False
    return out


def active_sets(qp: SparseQP, x: np.ndarray, y_in: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A solver's active sets, by a scale-free form of OSQP's rule.

    Row i is taken as active at its lower bound when ``y_i < 0`` and
    ``|y_i| / max|y| > s_i / max s`` (``s_i = G_i x - l_i`` its slack), likewise at its upper
    bound: for an interior-point solution ``s_i y_i ~ mu``, so active rows have slacks of
    order ``mu / |y_i|`` and inactive ones multipliers of order ``mu / s_i``; normalising both
    by their scales separates them whatever the units of the cost and the limits.
    """
    gx = qp.G @ x
    s_low, s_high = gx - qp.low, qp.high - gx
    slacks = np.concatenate([s_low, s_high])
    slacks = slacks[np.isfinite(slacks)]
    s_scale = max(float(np.max(np.abs(slacks), initial=0.0)), np.finfo(float).tiny)
    y_scale = float(np.max(np.abs(y_in), initial=0.0))
    if y_scale == 0.0:
        none = np.zeros(qp.G.shape[0], dtype=bool)
        return none, none.copy()
    y = y_in / y_scale
    lower = -y > s_low / s_scale
    return lower, (y > s_high / s_scale) & ~lower


def polish(qp: SparseQP, lower: np.ndarray, upper: np.ndarray) -> Polished | None:
    """The KKT solve on the set ``lower | upper`` (conflicts resolved), or None if singular.

    Args:
        qp: the QP.
        lower, upper: ``(n_in,)`` bool rows held at their lower / upper bounds.
    """
    keep = resolve_conflicts(qp, lower | upper, np.zeros(lower.shape))  # earliest row kept
    lower, upper = lower & keep, upper & keep & ~lower
    rows = np.flatnonzero(lower | upper)
    sol = _kkt_solve(qp, rows, np.where(lower[rows], qp.low[rows], qp.high[rows]))
    if sol is None:
        return None
    n_var, n_eq = qp.n_variables, qp.A_eq.shape[0]
    x, y_a = sol[:n_var], sol[n_var + n_eq :]
    y = np.zeros(qp.G.shape[0])
    y[rows] = y_a
    gx = qp.G @ x
    free = ~(lower | upper)
    excess = np.maximum(qp.low - gx, gx - qp.high)
    violation = float(np.max(excess[free], initial=0.0))
    wrong = np.concatenate([y[lower], -y[upper]])  # > 0 is the wrong sign
    scale = max(float(np.max(np.abs(y_a), initial=0.0)), np.finfo(float).tiny)
    wrong_sign = max(float(np.max(wrong, initial=0.0)), 0.0) / scale
    return Polished(x, y, lower, upper, max(violation, 0.0), wrong_sign)
