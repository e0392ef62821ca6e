"""The constrained norm-optimal step: :func:`constrained_norm_optimal_step` (LTI or LTV model).

.. math::

    u_{k+1} = \\arg\\min_{u'} \\|e_k - G (u' - u_k)\\|_Q^2 + \\|u' - u_k\\|_R^2
    \\quad\\text{s.t.}\\quad u_{\\min} \\le u'_j \\le u_{\\max},\\
    |u'_{j+1} - u'_j| \\le \\Delta u_{\\max},

the :class:`ilc.NormOptimal` step with the limits of :mod:`ilc.limits` on the next input. The
lifted ``G`` is never formed: the QP has the model's states as variables (the dynamics as
equality constraints, :mod:`ilc.constrained.qp`), so its KKT system is banded with O(N) non-zeros;
it is solved by an interior-point method, then polished exactly on the active set
(:mod:`ilc.constrained.solve`). The solver's rounding-level violations of the limits are checked
against ``feasibility_tol`` and removed by :meth:`ilc.limits.InputLimits.project`.

The step is stateless and takes per-sample ``(A_j, B_j, C_j)`` as :func:`ilc.norm_optimal_step`
does: a robot-side law calls it with the linearization of each trial, passing the previous
step's ``info.warm_start``. :class:`ilc.ConstrainedNormOptimal` is the law on a linear model.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.constrained.clarabel_solver import ClarabelSolver
from ilc.constrained.polish import bound_scale, polish
from ilc.constrained.problem import StepProblem, step_scale
from ilc.constrained.qp import qp_model
from ilc.constrained.screen import violated
from ilc.constrained.solve import QPInfo, QPSolveError, QPSolver, WarmStart, solve
from ilc.exceptions import ShapeError
from ilc.limits import InputLimits, input_limits


@dataclass
class StepInfo:
    """What one constrained step did (:class:`ilc.constrained.solve.QPInfo` plus the limit checks).

    Attributes:
        qp: how the QP was solved (solver, status, iterations, polish, active rows, time [s]).
        violation: largest violation of the limits by the QP's solution [input units], before
            the projection.
        correction: largest change the projection made [input units].
        warm_start: the solution, to pass as ``warm_start`` to the next step.
    """

    qp: QPInfo
    violation: float
    correction: float
    warm_start: WarmStart


def limit_tolerance(limits: InputLimits, feasibility_tol: float) -> float:
    """``feasibility_tol`` scaled to the limits: times ``1 + max |finite limit|``."""
    finite = np.concatenate([limits.u_min, limits.u_max, limits.du_max])
    finite = finite[np.isfinite(finite)]
    return feasibility_tol * (1.0 + float(np.max(np.abs(finite), initial=0.0)))


def solve_step(
    problem: StepProblem,
    e: np.ndarray,
    u: np.ndarray,
    solver: QPSolver,
    warm_start: WarmStart | None = None,
    feasibility_tol: float = 1e-6,
    scale: np.ndarray | None = None,
) -> tuple[np.ndarray, StepInfo]:
    """One step: the cheap stages first, then the solver; checked, projected ``u + du``.

    1. ``warm``: the KKT solve on ``warm_start``'s active set, taken when it is the optimum;
    2. ``unconstrained``: the KKT solve with no limit active, taken when within the limits
       (then it is the optimum: the unconstrained norm-optimal step); skipped when the warm
       start had active limits (they most likely bind again);
    3. ``solver``: :func:`ilc.constrained.solve.solve` on the QP in units of ``scale``
       (:mod:`ilc.constrained.problem`; None: from the unconstrained step, or the warm start's when
       that step was skipped), screened around the rows the unconstrained step violates and
       the warm start's active rows (:mod:`ilc.constrained.screen`).

    Raises:
        QPSolveError: the solver failed, or its result violates the limits by more than
            ``feasibility_tol`` (relative to ``1 + max |finite limit|``).
    """
    t0 = time.perf_counter()
    limits, m = problem.limits, problem.model.shape[2]
    warm = warm_start if warm_start is not None and warm_start.du_scale.shape == (m,) else None
    if scale is not None:
        first = scale
    elif warm is not None:
        first = warm.du_scale
    else:  # a guess: the room the amplitude limits leave (the step's own peaks come next)
        first = step_scale(np.full_like(u, np.inf), u, limits)
    qp = problem.qp(e, u, first)
    if warm is not None and warm.lower.shape != (qp.G.shape[0],):
        warm = None
    found, stage, free = None, "", None
    if warm is not None:
        pol = polish(qp, warm.lower, warm.upper)
        if pol is not None and pol.is_optimal(qp):
            found, stage = pol, "warm"
        if not (warm.lower | warm.upper).any():
            free = pol  # the unconstrained solve, already done
    if found is None and (free is not None or warm is None):  # limits bound last time: skip
        if free is None:
            none = np.zeros(qp.G.shape[0], dtype=bool)
            free = polish(qp, none, none)
        if free is not None and free.violation <= 1e-9 * bound_scale(qp):
            found, stage = free, "unconstrained"
    if found is not None:
        sol = WarmStart(found.x, found.y_in, found.lower, found.upper, qp.du_scale)
        n_act = int((found.lower | found.upper).sum())
        info = QPInfo(solver.name, stage, "not run", 0, True, n_act, warm is not None, 0.0)
    else:
        seeds = np.zeros(qp.G.shape[0], dtype=bool)
        if free is not None:  # the rows the unconstrained step violates
            seeds |= violated(qp, free.x, 1e-9 * bound_scale(qp))
            better = step_scale(qp.du(free.x), u, limits)
            if scale is None and not np.all(np.abs(np.log10(better / qp.du_scale)) <= 1.0):
                qp = problem.qp(e, u, better)  # rebuilt only when a scale is off by 10x
        if warm is not None:
            seeds |= warm.lower | warm.upper
        sol, info = solve(qp, solver, warm, seeds=seeds)
        info.warm_started = warm is not None
    info.time = time.perf_counter() - t0
    u_next = u + qp.du(sol.x)
    worst = limits.violation(u_next)
    allowed = limit_tolerance(limits, feasibility_tol)
    if worst > allowed:
        raise QPSolveError(
            f"{solver.name}: the QP's solution violates the input limits by {worst:.3g} "
            f"(allowed {allowed:.3g}; status {info.status!r}, polished {info.polished})",
            info.status,
        )
    projected = limits.project(u_next) if worst > 0.0 else u_next
    correction = float(np.max(np.abs(projected - u_next), initial=0.0))
    return projected, StepInfo(info, worst, correction, sol)


def constrained_norm_optimal_step(
    A: Any,
    B: Any,
    C: Any,
    e: Any,
    u: Any,
    Q: Any,
    R: Any,
    u_min: Any = None,
    u_max: Any = None,
    du_max: Any = None,
    warm_start: WarmStart | None = None,
    *,
    D: Any = None,
    solver: QPSolver | None = None,
    feasibility_tol: float = 1e-6,
) -> tuple[np.ndarray, StepInfo]:
    """The next input of a norm-optimal step with input limits, on an LTI or LTV model.

    Args:
        A: discrete state matrix ``(n, n)`` or per sample ``(N, n, n)``.
        B: ``(n, m)`` or ``(N, n, m)``.
        C: ``(p, n)`` or ``(N, p, n)``.
        e: last trial's error ``(N, p)`` [output units]; its length is the horizon N.
        u: last trial's input ``(N, m)`` [input units].
        Q: error weight: scalar, ``(p,)`` or ``(p, p)`` positive semi-definite.
        R: input-change weight: scalar, ``(m,)`` or ``(m, m)`` positive definite.
        u_min, u_max: amplitude limits of the next input, scalar or ``(m,)``; None: none.
        du_max: largest ``|u_{j+1} - u_j|`` of the next input, scalar or ``(m,)`` [input units
            per sample], >= 0; None: none.
        warm_start: ``info.warm_start`` of the previous step (same N and limits), or None.
        D: feedthrough ``(p, m)`` or ``(N, p, m)``; None for zero.
        solver: a :class:`ilc.constrained.solve.QPSolver`; None for a new
            :class:`ilc.constrained.solve.ClarabelSolver`.
        feasibility_tol: largest violation of the limits accepted from the solver, relative to
            ``1 + max |finite limit|`` (then removed by projection).

    Returns:
        ``(u_next (N, m), StepInfo)``; ``u_next`` is within the limits (to rounding).

    Raises:
        ShapeError: a matrix, ``e``, ``u`` or a limit of the wrong shape.
        NonFiniteError: NaN/inf in a matrix, ``e``, ``u``, or NaN in a limit.
        ILCValueError: ``u_min > u_max``, a negative ``du_max``, a weight that is not
            (semi-)definite.
        QPSolveError: the QP solver failed (never a solver's own exception).
    """
    ee = v.finite_array("e", e, ndim=2)
    n_samples = ee.shape[0]
    model = qp_model(A, B, C, Q, R, n_samples, D)
    _, _, m, p = model.shape
    if ee.shape[1] != p:
        raise ShapeError(f"e: expected shape ({n_samples}, {p}) (N, p), got {ee.shape}", "e")
    uu = v.trajectory("u", u, n_samples, m)
    limits = input_limits(u_min, u_max, du_max, m)
    return solve_step(
        StepProblem(model, limits),
        ee,
        uu,
        ClarabelSolver() if solver is None else solver,
        warm_start,
        v.positive("feasibility_tol", feasibility_tol),
    )


def limits_arguments(u_min: Any, u_max: Any, du_max: Any) -> int:
    """Check the limits as far as possible without the input count; return the implied m."""
    sizes = {int(np.size(x)) for x in (u_min, u_max, du_max) if x is not None and np.ndim(x)}
    m = sizes.pop() if len(sizes) == 1 else 1
    if len(sizes) > 0:
        raise ShapeError(
            f"u_min, u_max, du_max: expected scalars or arrays of one length (n_inputs), got "
            f"shapes {[np.shape(x) for x in (u_min, u_max, du_max)]}",
            "u_max",
        )
    input_limits(u_min, u_max, du_max, m)
    return m
