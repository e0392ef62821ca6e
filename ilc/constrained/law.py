"""Norm-optimal ILC with input amplitude and rate limits: :class:`ConstrainedNormOptimal`.

.. math::

    u_{k+1} = \\arg\\min_{u'} \\|e_k - G (u' - u_k)\\|_Q^2 + \\|u' - u_k\\|_R^2
    \\quad\\text{s.t.}\\quad u_{\\min} \\le u'_j \\le u_{\\max},\\
    |u'_{j+1} - u'_j| \\le \\Delta u_{\\max},

on a linear model (the plant when it is linear, as for :class:`ilc.NormOptimal`, whose weights
and default ``r`` it shares). The QP's matrices are built once at setup (states as variables,
O(N) non-zeros, :mod:`ilc.constrained.qp`); each update fills in the trial's error and input and
solves it, warm-started from the previous trial's solution (:mod:`ilc.constrained.solve`). Unlike a
clipped law, the optimiser knows the limits, so it moves the effort the limits deny to where it is
allowed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.constrained.clarabel_solver import ClarabelSolver
from ilc.constrained.problem import StepProblem
from ilc.constrained.qp import qp_model
from ilc.constrained.solve import QPSolveError, QPSolver, WarmStart
from ilc.constrained.step import StepInfo, limit_tolerance, limits_arguments, solve_step
from ilc.exceptions import ILCValueError
from ilc.law import LearningLaw, Trial
from ilc.limits import input_limits
from ilc.model import check_finite_model, lifted_norm, model_argument, quiet, resolve_model
from ilc.norm_optimal import R_REL, NormOptimal

ON_FAILURE = ("raise", "diverge")


class ConstrainedNormOptimal(LearningLaw):
    """Norm-optimal ILC whose next input respects amplitude and rate limits (sparse QP).

    Args:
        q: error weight, positive scalar or ``(p,)``/``(p, p)`` [1/output units^2].
        r: input-change weight, positive scalar or ``(m,)``/``(m, m)``; None: as
            :class:`ilc.NormOptimal` (``1e-7 max eig(Q) ||G||_2^2``).
        u_min, u_max: amplitude limits, scalar or ``(m,)`` [input units]; None: none.
        du_max: largest ``|u(t_{j+1}) - u(t_j)|``, scalar or ``(m,)`` [input units per
            sample]; None: none.
        model: linear model (:class:`ilc.LinearPlant`); None uses the plant.
        solver: a :class:`ilc.constrained.solve.QPSolver`; None for
        :class:`ilc.constrained.solve.ClarabelSolver`. warm_start: start each QP from the previous
        trial's solution (default True). on_failure: ``"raise"`` (default) raises
        :class:`ilc.QPSolveError` when the QP fails;
            ``"diverge"`` returns a NaN input instead, so :func:`ilc.run` stops with status
            ``"diverged"`` (the message is kept in :attr:`failure`).
        feasibility_tol: as in :func:`ilc.constrained_norm_optimal_step`.

    Attributes:
        last_info: the :class:`ilc.constrained.step.StepInfo` of the last update (None before).
        failure: the last failure's message (``""`` if none).
    """

    def __init__(
        self,
        q: Any = 1.0,
        r: Any = None,
        u_min: Any = None,
        u_max: Any = None,
        du_max: Any = None,
        model: Any = None,
        *,
        solver: QPSolver | None = None,
        warm_start: bool = True,
        on_failure: str = "raise",
        feasibility_tol: float = 1e-6,
    ) -> None:
        self._q_raw = v.as_weight("q", q)
        self._r_raw = None if r is None else v.as_weight("r", r)
        limits_arguments(u_min, u_max, du_max)
        self._limits_raw = (u_min, u_max, du_max)
        self.model_arg = model_argument(model)
        if solver is not None and not callable(getattr(solver, "solve", None)):
            raise ILCValueError(
                f"solver: expected a QP solver object (e.g. ilc.ClarabelSolver(), with "
                f"solve(qp, warm_start)) or None, got {v.short(solver)}",
                "solver",
            )
        self.solver: QPSolver = ClarabelSolver() if solver is None else solver
        self.use_warm_start = bool(warm_start)
        self.on_failure = v.as_choice("on_failure", on_failure, ON_FAILURE)
        self.feasibility_tol = v.positive("feasibility_tol", feasibility_tol)
        self.last_info: StepInfo | None = None
        self.failure = ""

    @quiet()
    def setup(self, plant: Any, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Resolve the model, weights and limits; build the QP's matrices (O(N) memory).

        Raises:
            ShapeError: a limit not scalar or ``(m,)``, or a model not matching the plant.
            NonFiniteError: the default ``r`` needs a finite lifted model.
        """
        super().setup(plant, reference, mask)
        self.model = resolve_model(self.model_arg, plant, "ConstrainedNormOptimal")
        m, p = self.n_inputs, self.n_outputs
        self.Q = v.as_weight("q", self._q_raw, p)
        if self._r_raw is None:
            check_finite_model(self.model, self._model_argument, "the default r")
            scale = float(np.linalg.eigvalsh(self.Q).max()) * lifted_norm(self.model) ** 2
            self.R = max(R_REL * scale, np.finfo(float).tiny) * np.eye(m)
        else:
            self.R = v.as_weight("r", self._r_raw, m)
        self.limits = input_limits(*self._limits_raw, m)
        mdl = self.model
        self._problem = StepProblem(
            qp_model(mdl.Ad, mdl.Bd, mdl.C, self.Q, self.R, self.n_samples, mdl.D), self.limits
        )
        self._scale: np.ndarray | None = None  # fixed by the first solver run
        self._warm: WarmStart | None = None
        self.last_info = None
        self.failure = ""

    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """The QP's next input, within the limits.

        Raises:
            ILCValueError: the first trial's input (``u0`` of :func:`ilc.run`) is outside the
                limits (by more than ``feasibility_tol``).
            QPSolveError: the QP failed and ``on_failure="raise"``.
        """
        self._require_setup()
        uu = v.trajectory("u", u, self.n_samples, self.n_inputs)
        ee = v.trajectory("e", e, self.n_samples, self.n_outputs)
        if trial.index == 0:
            worst = self.limits.violation(uu)
            if worst > limit_tolerance(self.limits, self.feasibility_tol):
                raise v.ILCValueError(
                    f"u0: expected a first input within the limits {self.limits!r}, got one "
                    f"violating them by {worst:.3g}",
                    "u0",
                )
        warm = self._warm if self.use_warm_start else None
        try:
            u_next, info = solve_step(
                self._problem, ee, uu, self.solver, warm, self.feasibility_tol, self._scale
            )
        except QPSolveError as exc:
            self.failure = f"after trial {trial.index + 1}: {exc}"
            if self.on_failure == "raise":
                raise QPSolveError(f"ConstrainedNormOptimal: {self.failure}", exc.status) from exc
            return np.full((self.n_samples, self.n_inputs), np.nan)
        self._warm = info.warm_start
        if self._scale is None and info.qp.stage == "solver":
            self._scale = info.warm_start.du_scale  # keeps the QP's matrices from now on
        self.last_info = info
        return u_next

    def lifted_update(self) -> tuple[np.ndarray, np.ndarray]:
        """The unconstrained :class:`ilc.NormOptimal`'s lifted ``(I, T_e)`` on the same model
        and weights: the law's map while no limit binds (what :func:`ilc.analyze` reports)."""
        self._require_setup()
        inner = NormOptimal(self.Q, self.R, model=self.model, method="lifted")
        inner.setup(self.plant, self.reference, self.mask)
        return inner.lifted_update()

    def __repr__(self) -> str:
        lim = "unset" if not self.is_setup else repr(self.limits)
        return f"ConstrainedNormOptimal({lim}, solver={self.solver.name!r})"
