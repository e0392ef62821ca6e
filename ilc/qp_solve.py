"""Solving the sparse QP of :mod:`ilc.qp`: an interior-point solve, then an exact active-set polish.

The QP ``min 1/2 w^T P w + q^T w`` s.t. ``A_eq w = b_eq``, ``low <= G w <= high`` is solved in two
stages:

1. **Solver** (:class:`ClarabelSolver` by default, an interior-point method on the sparse KKT
   system; any object with the :class:`QPSolver` interface plugs in). It finds the active set.
2. **Polish**: with the active rows ``G_a w = t_a`` held as equalities, the KKT system

   .. math::

       \\begin{bmatrix} P & A_{eq}^T & G_a^T \\\\ A_{eq} & 0 & 0 \\\\ G_a & 0 & 0 \\end{bmatrix}
       \\begin{bmatrix} w \\\\ y_{eq} \\\\ y_a \\end{bmatrix}
       = \\begin{bmatrix} -q \\\\ b_{eq} \\\\ t_a \\end{bmatrix}

   is solved exactly (sparse LU, O(N) non-zeros), then checked: every other row within its
   bounds, every active multiplier of the right sign (``y <= 0`` at a lower bound, ``>= 0`` at
   an upper one). A failed check moves the offending rows in or out of the set and solves again
   (a primal-dual active-set iteration, at most ``polish_iterations`` times). A checked result
   satisfies the KKT conditions to rounding: it is *the* optimum, as exact as the unconstrained
   Riccati step, whatever the interior-point tolerance (which is why the solver's
   ``static_regularization`` and tolerances do not limit the accuracy).

Warm start: given the previous step's :class:`WarmStart`, the polish runs first from its active
set; when that checks out the solver is not called at all (the usual case from one trial to the
next, and always when no limit binds).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ilc.exceptions import ILCError
from ilc.qp import SparseQP


class QPSolveError(ILCError, RuntimeError):
    """The constrained step's QP could not be solved (solver failure, or a result that fails
    the checks).

    Attributes:
        status: the solver's status, when there is one.
    """

    def __init__(self, message: str, status: str = "") -> None:
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class RawSolution:
    """What a :class:`QPSolver` returns.

    Attributes:
        x: primal ``(V,)``; y_in: multipliers of ``l <= G w <= h`` ``(n_in,)`` (> 0 at an upper
        bound, < 0 at a lower one); status: the solver's status text; solved: whether the solver
        reports success; iterations: its iteration count.
    """

    x: np.ndarray
    y_in: np.ndarray
    status: str
    solved: bool
    iterations: int


class QPSolver(Protocol):
    """A QP solver adapter: ``solve(qp, warm_start) -> RawSolution``."""

    name: str

    def solve(self, qp: SparseQP, warm_start: WarmStart | None) -> RawSolution:
        """Solve ``qp`` (``warm_start`` may be ignored)."""
        ...


@dataclass(frozen=True)
class WarmStart:
    """A solved step, to start the next one from.

    Attributes:
        x: primal ``(V,)``; y_in: inequality multipliers ``(n_in,)``;
        lower, upper: ``(n_in,)`` bool active sets.
    """

    x: np.ndarray
    y_in: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


class ClarabelSolver:
    """Clarabel's interior-point method (``pip install clarabel``; imported on first use).

    A solve on the same matrices (the same :class:`~ilc.qp.SparseQP` matrix objects, as an LTI
    law reuses them every trial) updates the vectors of the previous solver instance instead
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
            a = sp.vstack([qp.A_eq, qp.G[fin_h], -qp.G[fin_l]], format="csc")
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


@dataclass
class QPInfo:
    """How the QP was solved.

    Attributes:
        solver: the solver's name; status: its status (``"skipped"`` when the warm-started
        polish sufficed); solver_iterations: its iterations; polish_iterations: KKT solves of
        the polish; polished: whether the polished result checked out; n_active: active limit
        rows; warm_started: whether a warm start was given; time: wall time [s].
    """

    solver: str
    status: str
    solver_iterations: int
    polish_iterations: int
    polished: bool
    n_active: int
    warm_started: bool
    time: float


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
    except RuntimeError:  # "Factor is exactly singular"
        return None
    return np.asarray(sol) if np.all(np.isfinite(sol)) else None


def resolve_conflicts(qp: SparseQP, active: np.ndarray, priority: np.ndarray) -> np.ndarray:
    """Drop amplitude rows that would make the active rows linearly dependent.

    Active rate rows link samples of one input into runs; two active amplitude rows in one run
    fix the same degree of freedom twice (dependent rows: a singular KKT system, and with
    generic bounds an inconsistent one). In each run only the amplitude row of highest
    ``priority`` stays.

    Args:
        qp: the QP (its :attr:`~ilc.qp.SparseQP.rows` metadata).
        active: ``(n_in,)`` bool candidate set.
        priority: ``(n_in,)`` float, higher kept first.

    Returns:
        The reduced ``(n_in,)`` bool set.
    """
    out = active.copy()
    n_samples = qp.shape[0]
    sample, inp, rate = qp.rows[:, 0], qp.rows[:, 1], qp.rows[:, 2] == 1
    for i in np.unique(inp[active & ~rate]):
        linked = np.zeros(max(n_samples - 1, 0), dtype=bool)
        rr = np.flatnonzero(active & rate & (inp == i))
        linked[sample[rr]] = True
        run = np.concatenate([[0], np.cumsum(~linked)])  # run label of every sample
        box = np.flatnonzero(active & ~rate & (inp == i))
        order = box[np.lexsort((-priority[box], run[sample[box]]))]
        labels = run[sample[order]]
        first = np.concatenate([[True], labels[1:] != labels[:-1]])
        out[order[~first]] = False
    return out


def polish(
    qp: SparseQP,
    lower: np.ndarray,
    upper: np.ndarray,
    iterations: int = 3,
    tol: float = 1e-9,
) -> tuple[WarmStart | None, int]:
    """The exact optimum from a guess of the active set, or None (see the module docstring).

    Args:
        qp: the QP.
        lower, upper: ``(n_in,)`` bool guesses of the rows active at ``l`` and at ``h``.
        iterations: KKT solves at most.
        tol: relative tolerance of the checks.

    Returns:
        ``(solution or None, KKT solves done)``.
    """
    lower = lower & ~upper
    keep = resolve_conflicts(qp, lower | upper, np.zeros(lower.shape))
    lower, upper = lower & keep, upper & keep
    n_var, n_eq = qp.n_variables, qp.A_eq.shape[0]
    bounds = np.concatenate([qp.low, qp.high])
    scale = 1.0 + float(np.max(np.abs(bounds[np.isfinite(bounds)]), initial=0.0))
    for it in range(1, iterations + 1):
        rows = np.flatnonzero(lower | upper)
        target = np.where(lower[rows], qp.low[rows], qp.high[rows])
        sol = _kkt_solve(qp, rows, target)
        if sol is None:
            return None, it
        w, y_a = sol[:n_var], sol[n_var + n_eq :]
        gw = qp.G @ w
        y = np.zeros(qp.G.shape[0])
        y[rows] = y_a
        y_tol = tol * max(1.0, float(np.max(np.abs(y_a), initial=0.0)))
        free = ~(lower | upper)
        below = free & (gw < qp.low - tol * scale)
        above = free & (gw > qp.high + tol * scale)
        wrong_l = lower & (y > y_tol)
        wrong_u = upper & (y < -y_tol)
        if not (below.any() or above.any() or wrong_l.any() or wrong_u.any()):
            return WarmStart(w, y, lower, upper), it
        lower = (lower & ~wrong_l) | below
        upper = (upper & ~wrong_u) | above
        excess = np.maximum(qp.low - gw, gw - qp.high)
        priority = np.where(free, excess, np.inf)  # rows kept from the last set go first
        keep = resolve_conflicts(qp, lower | upper, priority)
        lower, upper = lower & keep, upper & keep
    return None, iterations


def active_sets(qp: SparseQP, x: np.ndarray, y_in: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OSQP's rule: row i is active at ``l`` if ``G_i x - l_i < -y_i``, at ``h`` if
    ``h_i - G_i x < y_i``."""
    gx = qp.G @ x
    return gx - qp.low < -y_in, qp.high - gx < y_in


def solve(
    qp: SparseQP,
    solver: QPSolver,
    warm_start: WarmStart | None = None,
    polish_iterations: int = 3,
) -> tuple[WarmStart, QPInfo]:
    """Solve ``qp``: warm-started polish, else solver then polish (module docstring).

    Returns:
        The solution (as a :class:`WarmStart` for the next step) and its :class:`QPInfo`.

    Raises:
        QPSolveError: the solver failed (its own exception, a failure status, or a non-finite
            result) and no polished result checked out.
    """
    t0 = time.perf_counter()
    n_in = qp.G.shape[0]
    warm = warm_start if warm_start is not None and warm_start.lower.shape == (n_in,) else None
    done = 0
    if warm is not None:
        sol, done = polish(qp, warm.lower, warm.upper, polish_iterations)
        if sol is not None:
            n_active = int((sol.lower | sol.upper).sum())
            info = QPInfo(solver.name, "skipped", 0, done, True, n_active, True, 0.0)
            info.time = time.perf_counter() - t0
            return sol, info
    try:
        raw = solver.solve(qp, warm)
    except ILCError:
        raise
    except Exception as exc:  # a solver's own error type: report it as ours
        raise QPSolveError(f"{solver.name}: the QP solver raised {exc!r}", "exception") from exc
    if raw.x.shape != (qp.n_variables,) or not np.all(np.isfinite(raw.x)):
        raise QPSolveError(
            f"{solver.name}: the QP solver returned a non-finite or misshapen solution "
            f"(status {raw.status!r} after {raw.iterations} iterations)",
            raw.status,
        )
    lower, upper = active_sets(qp, raw.x, raw.y_in)
    sol, more = polish(qp, lower, upper, polish_iterations)
    done += more
    polished = sol is not None
    if sol is None:
        if not raw.solved:
            raise QPSolveError(
                f"{solver.name}: the QP solver stopped with status {raw.status!r} after "
                f"{raw.iterations} iterations and its active set did not polish to an optimum",
                raw.status,
            )
        sol = WarmStart(raw.x, raw.y_in, lower, upper)
    n_active = int((sol.lower | sol.upper).sum())
    info = QPInfo(
        solver.name, raw.status, raw.iterations, done, polished, n_active, warm is not None, 0.0
    )
    info.time = time.perf_counter() - t0
    return sol, info
