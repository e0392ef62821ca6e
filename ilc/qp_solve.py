"""Solving the sparse QP of :mod:`ilc.qp`: a QP solver, then an exact polish: :func:`solve`.

The QP ``min 1/2 w^T P w + q^T w`` s.t. ``A_eq w = b_eq``, ``low <= G w <= high`` is solved in
up to three stages:

1. **Warm start**: given the previous step's :class:`WarmStart`, the KKT system is solved on its
   active set (:func:`ilc.qp_polish.polish`); when the result checks out as the optimum (all
   rows within bounds, multipliers of the right sign) the solver is not called at all: the
   usual case when no limit binds, or when the active set did not change since the last trial.
2. **Solver**: a :class:`QPSolver` (:class:`ilc.ClarabelSolver` by default, an interior-point
   method) solves the QP to its tolerance.
3. **Polish**: the KKT system on the solver's active set. Its result is taken when it is within
   the bounds and either passes the multiplier check or has an objective no worse than the
   solver's (so it is at least as good; in the usual non-degenerate case it is exact to
   rounding, e.g. equal to the unconstrained Riccati step when no limit binds, whatever the
   solver's tolerance and regularisation). Otherwise the solver's own solution is returned.

A solver's own exception, a failure status without a usable polish, or a non-finite solution
raise :class:`QPSolveError`, never a raw solver error.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ilc.exceptions import ILCError
from ilc.qp import SparseQP
from ilc.qp_polish import active_sets, bound_scale, objective, polish


class QPSolveError(ILCError, RuntimeError):
    """The constrained step's QP could not be solved.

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
        x: primal ``(V,)``.
        y_in: multipliers of ``low <= G w <= high`` ``(n_in,)`` (> 0 at an upper bound, < 0
            at a lower one).
        status: the solver's status text.
        solved: whether the solver reports success.
        iterations: its iteration count.
    """

    x: np.ndarray
    y_in: np.ndarray
    status: str
    solved: bool
    iterations: int


@dataclass(frozen=True)
class WarmStart:
    """A solved step, to start the next one from (same horizon and limits).

    Attributes:
        x: primal ``(V,)``; y_in: limit multipliers ``(n_in,)``; lower, upper: ``(n_in,)`` bool
        active sets.
    """

    x: np.ndarray
    y_in: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


class QPSolver(Protocol):
    """A QP solver adapter: a ``name`` and ``solve(qp, warm_start) -> RawSolution``."""

    name: str

    def solve(self, qp: SparseQP, warm_start: WarmStart | None) -> RawSolution:
        """Solve ``qp`` (``warm_start`` may be ignored)."""
        ...


@dataclass
class QPInfo:
    """How the QP was solved.

    Attributes:
        solver: the solver's name.
        status: its status, or ``"skipped"`` when the warm-started polish was the optimum.
        solver_iterations: its iterations (0 when skipped).
        polished: whether the returned solution is the polished one.
        n_active: active limit rows of the returned solution.
        warm_started: whether a usable warm start was given.
        time: wall time [s].
    """

    solver: str
    status: str
    solver_iterations: int
    polished: bool
    n_active: int
    warm_started: bool
    time: float


def solve(
    qp: SparseQP, solver: QPSolver, warm_start: WarmStart | None = None
) -> tuple[WarmStart, QPInfo]:
    """Solve ``qp`` (see the module docstring).

    Args:
        qp: the QP.
        solver: the :class:`QPSolver` for stage 2.
        warm_start: the previous solution, or None (ignored when its size differs).

    Returns:
        The solution (a :class:`WarmStart` for the next step) and its :class:`QPInfo`.

    Raises:
        QPSolveError: the solver raised, returned a non-finite solution, or failed without a
            polished result that checks out.
    """
    t0 = time.perf_counter()
    n_in = qp.G.shape[0]
    warm = warm_start if warm_start is not None and warm_start.lower.shape == (n_in,) else None
    if warm is not None:
        pol = polish(qp, warm.lower, warm.upper)
        if pol is not None and pol.is_optimal(qp):
            n_act = int((pol.lower | pol.upper).sum())
            sol = WarmStart(pol.x, pol.y_in, pol.lower, pol.upper)
            return sol, QPInfo(
                solver.name, "skipped", 0, True, n_act, True, time.perf_counter() - t0
            )
    try:
        raw = solver.solve(qp, warm)
    except ILCError:
        raise
    except Exception as exc:  # a solver's own error type: reported as ours
        raise QPSolveError(f"{solver.name}: the QP solver raised {exc!r}", "exception") from exc
    if raw.x.shape != (qp.n_variables,) or not np.all(np.isfinite(raw.x)):
        raise QPSolveError(
            f"{solver.name}: the QP solver returned a non-finite or misshapen solution "
            f"(status {raw.status!r} after {raw.iterations} iterations)",
            raw.status,
        )
    lower, upper = active_sets(qp, raw.x, raw.y_in)
    pol = polish(qp, lower, upper)
    usable = pol is not None and pol.violation <= 1e-9 * bound_scale(qp)
    if pol is not None and usable and not pol.is_optimal(qp):
        f_raw = objective(qp, raw.x)
        usable = objective(qp, pol.x) <= f_raw + 1e-12 * (1.0 + abs(f_raw))
    if pol is not None and usable:
        sol = WarmStart(pol.x, pol.y_in, pol.lower, pol.upper)
    elif raw.solved:
        sol = WarmStart(raw.x, raw.y_in, lower, upper)
    else:
        raise QPSolveError(
            f"{solver.name}: the QP solver stopped with status {raw.status!r} after "
            f"{raw.iterations} iterations, and its active set gave no usable solution",
            raw.status,
        )
    n_act = int((sol.lower | sol.upper).sum())
    used = pol is not None and usable
    return sol, QPInfo(
        solver.name,
        raw.status,
        raw.iterations,
        used,
        n_act,
        warm is not None,
        time.perf_counter() - t0,
    )
