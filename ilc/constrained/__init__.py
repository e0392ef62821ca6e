"""The constrained norm-optimal step: input amplitude and rate limits as a sparse QP.

- :mod:`~ilc.constrained.law`: :class:`ConstrainedNormOptimal`, the law.
- :mod:`~ilc.constrained.step`: :func:`constrained_norm_optimal_step`, its LTI/LTV step.
- :mod:`~ilc.constrained.problem`: the step's QP in scaled input units
(:class:`~ilc.constrained.problem.StepProblem`).
- :mod:`~ilc.constrained.qp`: the sparse QP built from the model and the limits.
- :mod:`~ilc.constrained.screen`: the limits that cannot bind, screened out first.
- :mod:`~ilc.constrained.solve`: solving it (:class:`WarmStart`, :class:`QPSolveError`).
- :mod:`~ilc.constrained.polish`: the active set's polish of the solver's answer.
- :mod:`~ilc.constrained.clarabel_solver`: :class:`ClarabelSolver`, the interior-point back end.
"""

from __future__ import annotations

from ilc.constrained.clarabel_solver import ClarabelSolver
from ilc.constrained.law import ConstrainedNormOptimal
from ilc.constrained.solve import QPSolveError, WarmStart
from ilc.constrained.step import StepInfo, constrained_norm_optimal_step

__all__ = [
    "ClarabelSolver",
    "ConstrainedNormOptimal",
    "QPSolveError",
    "StepInfo",
    "WarmStart",
    "constrained_norm_optimal_step",
]
