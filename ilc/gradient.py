"""Gradient ILC: steepest descent of the next trial's error norm, :class:`Gradient`.

.. math::

    u_{k+1} = u_k + \\beta\\, G^T Q\\, e_k,

the negative gradient of ``||e||_Q^2 / 2`` with respect to ``u`` on the model's lifted ``G``. On
the model the error map is ``I - beta G G^T Q``: monotonic in the Q-norm for
``0 < beta < 2 / ||G^T Q G||``, each singular direction contracting by ``1 - beta q sigma^2``.
``G^T w`` is the adjoint (reverse-time) simulation of the model, so an update costs O(N n^2)
time and O(N n) memory: no N x N matrix.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import NonFiniteError
from ilc.law import LearningLaw, Trial
from ilc.model import (
    LinearModel,
    apply_lifted_adjoint,
    check_finite_model,
    lifted_norm,
    model_argument,
    quiet,
    resolve_model,
)
from ilc.plant import Plant


class Gradient(LearningLaw):
    """Gradient (adjoint) ILC ``u_{k+1} = u_k + beta G^T Q e_k`` on a linear model.

    Args:
        beta: step size > 0; None (default) picks ``1 / (max eig(Q) ||G||_2^2)``, the largest
            step that keeps every direction's contraction factor in ``[0, 1)`` on the model.
        q: error weight, positive scalar or ``(p,)``/``(p, p)``.
        model: linear model (:class:`ilc.LinearPlant`); None uses the plant (it must be linear).
    """

    def __init__(
        self, beta: float | None = None, q: Any = 1.0, model: LinearModel | None = None
    ) -> None:
        self._beta_raw = None if beta is None else v.positive("beta", beta)
        self._q_raw = v.as_weight("q", q)
        self.model_arg = model_argument(model)
        self.beta = float("nan")

    @quiet()
    def setup(self, plant: Plant, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind to the plant: resolve the model, the weight and the step size.

        Raises:
            NonFiniteError: the model's lifted matrix overflows.
        """
        super().setup(plant, reference, mask)
        self.model = resolve_model(self.model_arg, plant, "Gradient")
        check_finite_model(self.model, self._model_argument, "Gradient (its adjoint G^T)")
        self.Q = v.as_weight("q", self._q_raw, self.n_outputs)
        if self._beta_raw is None:
            norm = lifted_norm(self.model)
            scale = float(np.linalg.eigvalsh(self.Q).max()) * norm**2
            if not (np.isfinite(scale) and scale > 0.0):  # no influence, or ||G||^2 underflows
                raise NonFiniteError(
                    f"{self._model_argument}: expected a lifted model with ||G||_2^2 in the "
                    f"floating-point range to pick beta = 1 / (max eig(Q) ||G||_2^2), got "
                    f"||G||_2 = {norm:.3g} for {self.model!r}; give beta explicitly or rescale "
                    f"the model",
                    self._model_argument,
                )
            self.beta = 1.0 / scale
        else:
            self.beta = self._beta_raw

    @quiet()
    def step(self, e: np.ndarray) -> np.ndarray:
        """The input change ``beta G^T Q e`` ``(N, m)``."""
        self._require_setup()
        ee = self._error(e)
        return self.beta * apply_lifted_adjoint(self.model, ee @ self.Q.T)

    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """``u + step(e)``."""
        return self._input(u) + self.step(e)

    def __repr__(self) -> str:
        return f"Gradient(beta={self.beta:.4g})"
