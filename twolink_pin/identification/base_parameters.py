r"""Base parameters: the combinations of the unknowns that the joint torques determine.

Many inertial parameters never change the joint torques (a link's inertia about axes it
cannot turn about) or change them only together (a link's mass also acts through every link
before it). Stacking the unknowns' regressor columns :math:`W` at random states (a generic
motion) and factoring it by QR with column pivoting,

.. math::

    W P = Q \begin{bmatrix} R_1 & R_2 \end{bmatrix}, \quad
    W_{dep} = W_{ind} K, \quad K = R_1^{-1} R_2,

gives its rank :math:`r` (the diagonal of :math:`R` past a relative tolerance), the
independent columns (the first :math:`r` pivots) and the dependent ones. The torques are then
:math:`W \phi = W_{ind} \beta` with the **base parameters**

.. math:: \beta = \phi_{ind} + K \phi_{dep} = B \phi

(the standard numerical construction, Gautier 1991). Columns are scaled to unit norm first,
so the rank does not depend on units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import qr, solve_triangular

from twolink_pin._validation import FloatArray

#: relative tolerance on the pivoted R's diagonal for the structural rank
RANK_TOL = 1e-8

#: coefficients of K below this (relative to the column's largest) are exact zeros
ZERO_TOL = 1e-9


@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations of a set of unknowns.

    Attributes:
        names: one per base parameter: the name of its independent parameter.
        combinations: each base parameter written out, e.g. ``"link1.Izz + 0.09*link2.m"``.
        matrix: ``B`` ``(n_base, n)`` with :math:`\\beta = B \\phi`.
        independent: indices of the independent parameters (``B[:, independent] = I``).
        unidentifiable: every parameter that is not identifiable alone, and why.
    """

    names: tuple[str, ...]
    combinations: tuple[str, ...]
    matrix: FloatArray
    independent: tuple[int, ...]
    unidentifiable: tuple[str, ...]

    @property
    def n(self) -> int:
        """Number of base parameters."""
        return len(self.names)


def combination(coefficients: FloatArray, names: tuple[str, ...] | list[str]) -> str:
    """``"a + 0.5*b - 2*c"`` from coefficients and names (zeros left out, 4 digits)."""
    terms = []
    for c, name in zip(coefficients, names, strict=True):
        if c == 0.0:
            continue
        mag = "" if abs(abs(c) - 1.0) < 1e-12 else f"{abs(c):.4g}*"
        sign = "-" if c < 0 else "+"
        terms.append(f"{sign} {mag}{name}")
    text = " ".join(terms) or "0"
    return text[2:] if text.startswith("+ ") else "-" + text[2:]


def base_parameters(w: FloatArray, names: tuple[str, ...], tol: float = RANK_TOL) -> BaseParameters:
    """Base parameters of the unknowns whose regressor at random states is ``w``.

    Args:
        w: ``(rows, n)`` stacked regressor columns at generic states, ``rows >= n``.
        names: the ``n`` unknowns' names.
        tol: relative rank tolerance.

    Returns:
        The :class:`BaseParameters`, ordered as the unknowns are.
    """
    n = w.shape[1]
    scale = np.linalg.norm(w, axis=0)
    zero = scale <= tol * max(float(scale.max(initial=0.0)), 1e-300)
    scale[zero] = 1.0
    _, r_mat, perm = qr(w / scale, mode="economic", pivoting=True)
    diag = np.abs(np.diag(r_mat))
    rank = int(np.sum(diag > tol * diag[0])) if diag.size and diag[0] > 0 else 0
    order = np.argsort(perm[:rank])  # independent parameters in the unknowns' order
    ind, dep = perm[:rank][order], perm[rank:]
    k_scaled = solve_triangular(r_mat[:rank, :rank], r_mat[:rank, rank:])[order]
    k_mat = k_scaled / scale[ind][:, None] * scale[dep][None, :]
    big = np.abs(k_mat).max(axis=0, initial=0.0)
    k_mat[np.abs(k_mat) <= ZERO_TOL * np.maximum(big, 1e-300)] = 0.0
    matrix = np.zeros((rank, n))
    matrix[np.arange(rank), ind] = 1.0
    matrix[:, dep] = k_mat
    base_names = tuple(names[i] for i in ind)
    combos = tuple(combination(row, names) for row in matrix)
    why = []
    for col, d in enumerate(dep):
        used = [base_names[i] for i in np.flatnonzero(k_mat[:, col])]
        why.append(
            f"{names[d]}: only in the base parameter(s) {', '.join(used)}"
            if used
            else f"{names[d]}: no effect on the joint torques"
        )
    return BaseParameters(base_names, combos, matrix, tuple(int(i) for i in ind), tuple(why))
