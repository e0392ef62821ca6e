"""The constrained step's QP for one model and limits, in scaled input units: :class:`StepProblem`.

Norm-optimal weights span many decades: the default ``r = 1e-7 ||G||^2`` of a stiff 6-DOF
model under PD feedback is ~1e-12 [1/(N m)^2] while its input changes reach 1e4-1e5 N m. An
interior-point method on such a QP stops at its tolerance with an input far from the optimum
(the cost is nearly flat in ``du``) and multipliers ~1e-19 (no active set to read off). So the
QP is posed in the variable ``d = du / s`` (per input ``i``, ``s_i`` a typical size of the
step, e.g. the peak of the unconstrained one):

.. math::

    B \\to B\\,S,\\quad D \\to D\\,S,\\quad R \\to S R S,\\quad
    (u, u_{\\min}, u_{\\max}, \\Delta u_{\\max}) \\to S^{-1} (\\cdot),

with ``S = diag(s)``: the same problem (``du = S d``) with variables of order one. The
matrices of the last scale are cached, so an LTI law that keeps its scale builds them once.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ilc.constrained.qp import QPModel, SparseQP, build_matrices, build_vectors, limit_rows
from ilc.limits import InputLimits


def step_scale(du: np.ndarray, u: np.ndarray, limits: InputLimits) -> np.ndarray:
    """Per input ``(m,)``: the peak ``|du|`` of the unconstrained step ``du``, or the largest
    change the amplitude limits allow from ``u`` when smaller; inputs with neither get the
    largest scale (or 1)."""
    room = np.maximum(np.abs(limits.u_max - u), np.abs(u - limits.u_min)).max(axis=0)
    peak = np.minimum(np.max(np.abs(du), axis=0, initial=0.0), room)
    top = float(peak.max(initial=0.0))
    fallback = top if top > 0.0 and np.isfinite(top) else 1.0
    floor = 1e-9 * fallback
    return np.where(np.isfinite(peak) & (peak > floor), peak, fallback)


class StepProblem:
    """Builds the :class:`ilc.constrained.qp.SparseQP` of a step for a trial's ``(e, u)`` at an
    input scale.

    Args:
        model: the checked model (:func:`ilc.constrained.qp.qp_model`).
        limits: the input limits.
    """

    def __init__(self, model: QPModel, limits: InputLimits) -> None:
        self.model = model
        self.limits = limits
        self._cached: tuple[np.ndarray, QPModel, InputLimits, Any, Any, Any, np.ndarray] | None
        self._cached = None

    def _scaled(self, scale: np.ndarray) -> tuple[QPModel, InputLimits, Any, Any, Any, np.ndarray]:
        c = self._cached
        if c is not None and np.array_equal(c[0], scale):
            return c[1], c[2], c[3], c[4], c[5], c[6]
        mdl, lim = self.model, self.limits
        model = dataclasses.replace(
            mdl, B=mdl.B * scale, D=mdl.D * scale, R=mdl.R * np.outer(scale, scale)
        )
        limits = InputLimits(lim.u_min / scale, lim.u_max / scale, lim.du_max / scale)
        p_mat, a_eq, g_mat = build_matrices(model, limits)
        rows = limit_rows(mdl.shape[0], limits)
        self._cached = (scale.copy(), model, limits, p_mat, a_eq, g_mat, rows)
        return model, limits, p_mat, a_eq, g_mat, rows

    def qp(self, e: np.ndarray, u: np.ndarray, scale: np.ndarray | None = None) -> SparseQP:
        """The QP for error ``e`` ``(N, p)`` and input ``u`` ``(N, m)``, variables ``du / scale``.

        Args:
            e: the trial's error.
            u: the trial's input.
            scale: ``(m,)`` > 0 input scale; None for ones.
        """
        s = np.ones(self.model.shape[2]) if scale is None else np.asarray(scale, dtype=float)
        model, limits, p_mat, a_eq, g_mat, rows = self._scaled(s)
        q, low, high = build_vectors(model, limits, e, u / s)
        zero = np.zeros(a_eq.shape[0])
        return SparseQP(p_mat, q, a_eq, zero, g_mat, low, high, model.shape, rows, s.copy())
