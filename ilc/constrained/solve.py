"""Solving the sparse QP of :mod:`ilc.constrained.qp` by a QP solver, then an exact polish:
:func:`solve`.

The QP ``min 1/2 w^T P w + q^T w`` s.t. ``A_eq w = b_eq``, ``low <= G w <= high`` is solved by
a :class:`QPSolver` (:class:`ilc.ClarabelSolver` by default, an interior-point method) to its
tolerance; then the KKT system on the solver's active set is solved exactly
(:func:`ilc.constrained.polish.polish`), with up to two primal-dual active-set corrections (rows
with wrong-signed multipliers released, violated rows added). The polished point is taken when it is
within the bounds and either passes the multiplier check or has an objective no worse than the
solver's (so it is at least as good; in the usual non-degenerate case it is the optimum to
rounding, whatever the solver's tolerance and regularisation). Otherwise the solver's own
solution is returned.

A solver's own exception, a failure status without a usable polish, or a non-finite solution
raise :class:`QPSolveError`, never a raw solver error. :mod:`ilc.constrained.step` runs the
cheaper stages first (the warm-started polish and the unconstrained solution).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ilc.constrained.polish import Polished, active_sets, bound_scale, objective, polish
from ilc.constrained.qp import SparseQP
from ilc.constrained.screen import dilate, neighbourhood, restrict, violated
from ilc.exceptions import ILCError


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
        x: primal ``(V,)`` (input changes in units of ``du_scale``); y_in: limit multipliers
        ``(n_in,)``; lower, upper: ``(n_in,)`` bool active sets; du_scale: ``(m,)`` the QP's
        input scale (:mod:`ilc.constrained.problem`).
    """

    x: np.ndarray
    y_in: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    du_scale: np.ndarray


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
        stage: what gave the solution: ``"warm"`` (the KKT solve on the warm start's active
            set was the optimum), ``"unconstrained"`` (no limit binds: the unconstrained
            optimum) or ``"solver"``.
        status: the solver's status (``"not run"`` unless ``stage == "solver"``).
        solver_iterations: its iterations (0 when not run).
        polished: whether the returned solution is a KKT solve on its active set (exact).
        n_active: active limit rows of the returned solution.
        warm_started: whether a usable warm start was given.
        time: wall time [s].
    """

    solver: str
    stage: str
    status: str
    solver_iterations: int
    polished: bool
    n_active: int
    warm_started: bool
    time: float


def _refined(qp: SparseQP, pol: Polished | None, f_raw: float, refinements: int) -> Polished | None:
    """The polished point if usable: within the bounds, and the optimum or no worse than the
    solver's objective ``f_raw``; while it is not the optimum, rows with wrong-signed
    multipliers are released and violated rows added (one primal-dual active-set step; the
    KKT system solved again) up to ``refinements`` times."""
    best = None
    slack = 1e-12 * (1.0 + abs(f_raw))
    for _ in range(refinements + 1):
        if pol is None:
            break
        feasible = pol.violation <= 1e-9 * bound_scale(qp)
        if feasible and pol.is_optimal(qp):
            return pol
        if feasible and objective(qp, pol.x) <= f_raw + slack:
            best = pol
        wrong_l, wrong_u = pol.wrong_signed()
        gx = qp.G @ pol.x
        free = ~(pol.lower | pol.upper)
        tol = 1e-9 * bound_scale(qp)
        below, above = free & (gx < qp.low - tol), free & (gx > qp.high + tol)
        if not (wrong_l.any() or wrong_u.any() or below.any() or above.any()):
            break
        pol = polish(qp, (pol.lower & ~wrong_l) | below, (pol.upper & ~wrong_u) | above)
    return best


def _raw(qp: SparseQP, solver: QPSolver, warm: WarmStart | None) -> RawSolution:
    """``solver.solve`` with its errors and non-finite results reported as ours."""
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
    return raw


def _screened(
    qp: SparseQP, solver: QPSolver, keep: np.ndarray, rounds: int
) -> tuple[RawSolution, int] | None:
    """The solver's solution on the rows ``keep`` and those it violates
    (:mod:`ilc.constrained.screen`), its multipliers mapped to all rows, and the iterations of all
    rounds; None when rows kept being violated."""
    d = neighbourhood(qp.shape[0])
    keep = keep.copy()
    iterations = 0
    tol = 1e-6 * bound_scale(qp)
    for _ in range(rounds):
        raw = _raw(restrict(qp, keep), solver, None)
        iterations += raw.iterations
        missed = violated(qp, raw.x, tol) & ~keep
        if not missed.any():
            y = np.zeros(qp.G.shape[0])
            y[keep] = raw.y_in
            return dataclasses.replace(raw, y_in=y), iterations
        keep |= dilate(qp, missed, d)
    return None


def solve(
    qp: SparseQP,
    solver: QPSolver,
    warm_start: WarmStart | None = None,
    refinements: int = 2,
    seeds: np.ndarray | None = None,
    rounds: int = 3,
) -> tuple[WarmStart, QPInfo]:
    """Solve ``qp`` by ``solver``, then polish (see the module docstring).

    Args:
        qp: the QP.
        solver: the :class:`QPSolver`.
        warm_start: handed to the solver when it has ``qp``'s size and input scale (and no
            screening is done).
        refinements: times the polish may release rows whose multiplier has the wrong sign.
        seeds: ``(n_in,)`` bool rows to screen around (:mod:`ilc.constrained.screen`); None: all
        rows. rounds: screened solves at most before one on all rows.

    Returns:
        The solution (a :class:`WarmStart` for the next step) and its :class:`QPInfo`.

    Raises:
        QPSolveError: the solver raised, returned a non-finite solution, or failed without a
            polished result that checks out.
    """
    t0 = time.perf_counter()
    warm = warm_start
    if warm is not None and (
        warm.x.shape != (qp.n_variables,) or not np.array_equal(warm.du_scale, qp.du_scale)
    ):
        warm = None
    screened = None
    if seeds is not None and seeds.any():
        keep = dilate(qp, seeds, neighbourhood(qp.shape[0]))
        if int(keep.sum()) < qp.G.shape[0] // 2:  # else screening saves little
            screened = _screened(qp, solver, keep, rounds)
    if screened is not None:
        raw, iterations = screened
    else:
        raw = _raw(qp, solver, warm)
        iterations = raw.iterations
    lower, upper = active_sets(qp, raw.x, raw.y_in)
    pol = _refined(qp, polish(qp, lower, upper), objective(qp, raw.x), refinements)
    if pol is not None:
        sol = WarmStart(pol.x, pol.y_in, pol.lower, pol.upper, qp.du_scale)
    elif raw.solved:
        sol = WarmStart(raw.x, raw.y_in, lower, upper, qp.du_scale)
    else:
        raise QPSolveError(
            f"{solver.name}: the QP solver stopped with status {raw.status!r} after "
            f"{raw.iterations} iterations, and its active set gave no usable solution",
            raw.status,
        )
    n_act = int((sol.lower | sol.upper).sum())
    elapsed = time.perf_counter() - t0
    info = QPInfo(
        solver.name, "solver", raw.status, iterations, pol is not None, n_act, False, elapsed
    )
    return sol, info
