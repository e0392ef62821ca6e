"""The default QP solver of :class:`ilc.ConstrainedNormOptimal`: :class:`ClarabelSolver`.

Clarabel (Goulart & Chen, an interior-point method with a sparse LDL^T factorisation of the
quasi-definite KKT system, homogeneous embedding for infeasibility detection) takes the QP of
:mod:`ilc.constrained.qp` as

.. math::

    \\min \\tfrac12 w^T P w + q^T w \\quad\\text{s.t.}\\quad
    \\begin{bmatrix} A_{eq} \\\\ G \\\\ -G \\end{bmatrix} w + s =
    \\begin{bmatrix} b_{eq} \\\\ h \\\\ -l \\end{bmatrix},\\quad
    s \\in \\{0\\}^{n_{eq}} \\times \\mathbb R_+^{2 n_{in}},

(rows with an infinite bound left out), and its cone duals give the multipliers
``y = z_h - z_l`` of ``l <= G w <= h``. It was chosen by ``benchmarks/bench_constrained.py``
over OSQP and ProxQP: on these ill-conditioned QPs (``r`` ~ 1e-7 of the error weight) it needs
8-12 iterations where the first-order methods need hundreds to thousands.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ilc.constrained.qp import SparseQP
from ilc.constrained.solve import RawSolution, WarmStart


class ClarabelSolver:
    """Clarabel's interior-point method (``pip install clarabel``; imported on first use).

    A solve on the same matrices (the same :class:`~ilc.constrained.qp.SparseQP` matrix objects, as
    an LTI law reuses them every trial) updates the vectors of the previous solver instance instead
    of setting it up again (Clarabel keeps the symbolic factorisation and equilibration).

    Args:
        tol: its gap and feasibility tolerances (the polish makes the result exact where the
            active set checks out).
        max_iter: its iteration limit.
    """

    name = "clarabel"

    def __init__(self, tol: float = 1e-8, max_iter: int = 100) -> None:
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self._cache: tuple[tuple[Any, ...], Any] | None = None

    def solve(self, qp: SparseQP, warm_start: WarmStart | None) -> RawSolution:
        """One interior-point solve (Clarabel has no warm start: ``warm_start`` is ignored)."""
        import clarabel  # lazy: keeps `import ilc` cheap
        import scipy.sparse as sp

        fin_h, fin_l = np.isfinite(qp.high), np.isfinite(qp.low)
        b = np.concatenate([qp.b_eq, qp.high[fin_h], -qp.low[fin_l]])
        key = (qp.P, qp.A_eq, qp.G, fin_h, fin_l)  # held, so no other matrix gets their ids
        old = self._cache
        if (
            old is not None
            and all(x is y for x, y in zip(old[0][:3], key[:3], strict=True))
            and np.array_equal(old[0][3], fin_h)
            and np.array_equal(old[0][4], fin_l)
        ):
            solver = old[1]
            solver.update(q=qp.q, b=b)
        else:
            self._cache = None
            g = qp.G.tocsr()  # row selection is fast on CSR
            a = sp.vstack([qp.A_eq, g[fin_h], -g[fin_l]], format="csc")
            cones = [clarabel.ZeroConeT(qp.A_eq.shape[0])]
            n_in = int(fin_h.sum() + fin_l.sum())
            if n_in:
                cones.append(clarabel.NonnegativeConeT(n_in))
            st = clarabel.DefaultSettings()
            st.verbose = False
            st.max_iter = self.max_iter
            st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = self.tol
            st.presolve_enable = False  # keeps every row: vectors can be updated next time
            solver = clarabel.DefaultSolver(qp.P, qp.q, a, b, cones, st)
            self._cache = (key, solver)
        res = solver.solve()
        z = np.asarray(res.z, dtype=float)
        n_eq, k = qp.A_eq.shape[0], int(fin_h.sum())
        y = np.zeros(qp.G.shape[0])
        y[fin_h] += z[n_eq : n_eq + k]
        y[fin_l] -= z[n_eq + k :]
        status = str(res.status)
        solved = status in ("Solved", "AlmostSolved")
        return RawSolution(np.asarray(res.x, dtype=float), y, status, solved, int(res.iterations))
