"""Model-free gradient ILC: the adjoint from extra experiments on the plant, :class:`ModelFree`.

For an LTI plant the lifted ``G`` is block lower-triangular Toeplitz, so its transpose is the
time reversal ``J`` of the same operator with transposed blocks. Per input channel ``c`` and
output channel ``i``, with ``G_{ic}`` the SISO map from ``u_c`` to ``y_i``:

.. math::

    (G^T v)_c = \\sum_i J\\, G_{ic}\\, J\\, v_i, \\qquad
    G_{ic} w = y_i(\\text{simulate}(w\\, e_c)) - y_i(\\text{simulate}(0)),

so the gradient step ``u_{k+1} = u_k + beta G^T Q e_k`` needs no model, only ``m p`` extra
experiments per trial (one per input/output channel pair; the zero-input response is measured
once at setup). It is exact for linear plants (and is what :func:`ilc.analyze` then
sees) and an approximation for nonlinear ones. No N x N matrix; O(N (m + p)) memory.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import NonFiniteError
from ilc.law import LearningLaw, Trial
from ilc.model import quiet
from ilc.plant import Plant


class ModelFree(LearningLaw):
    """Gradient ILC with the adjoint ``G^T e`` measured by time-reversed plant experiments.

    Each update runs ``m * p`` extra experiments with ``plant.simulate`` (not counted as trials
    by :func:`ilc.run`).

    Args:
        beta: step size > 0; None estimates ``1 / ||G||_2^2`` at setup by ``power_iterations``
            power iterations on ``G^T G``, each costing ``2 m p`` experiments.
        q: error weight, positive scalar or ``(p,)``/``(p, p)``.
        power_iterations: iterations of that estimate (>= 1).
    """

    def __init__(self, beta: float | None = None, q: Any = 1.0, power_iterations: int = 20):
        self._beta_raw = None if beta is None else v.positive("beta", beta)
        self._q_raw = v.as_weight("q", q)
        self.power_iterations = v.as_int("power_iterations", power_iterations, minimum=1)
        self.beta = float("nan")
        self.experiments = 0

    def setup(self, plant: Plant, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind to the plant: measure its zero-input response; estimate the step if needed.

        Raises:
            NonFiniteError: the plant's responses overflow during the step-size estimate.
        """
        super().setup(plant, reference, mask)
        self.Q = v.as_weight("q", self._q_raw, self.n_outputs)
        self.experiments = 0
        self._y_zero = self._simulate(np.zeros((self.n_samples, self.n_inputs)))
        if self._beta_raw is not None:
            self.beta = self._beta_raw
            return
        x = np.random.default_rng(0).standard_normal((self.n_samples, self.n_inputs))
        est = 0.0
        for _ in range(self.power_iterations):
            x /= np.linalg.norm(x)
            with quiet():
                gx = self._apply(x)
                finite = bool(np.all(np.isfinite(gx)))
                if finite:  # the adjoint experiments need a finite input
                    x = self.adjoint(gx)
                    est = float(np.linalg.norm(x))
            if not (finite and np.isfinite(est)):
                raise NonFiniteError(
                    f"plant: expected finite responses to estimate beta (power iteration on "
                    f"G^T G), got NaN/inf from {self.plant!r}; give beta explicitly or use a "
                    f"shorter horizon",
                    "plant",
                )
        self.beta = 1.0 / (float(np.linalg.eigvalsh(self.Q).max()) * max(est, 1e-300))

    def _simulate(self, u: np.ndarray) -> np.ndarray:
        self.experiments += 1
        return v.real_array("plant.simulate(u)", self.plant.simulate(u))

    def _apply(self, u: np.ndarray) -> np.ndarray:
        """``G u`` ``(N, p)`` by one experiment."""
        return self._simulate(u) - self._y_zero

    def adjoint(self, w: np.ndarray) -> np.ndarray:
        """``G^T w`` ``(N, m)`` for ``w`` ``(N, p)``, by ``m p`` time-reversed experiments."""
        self._require_setup()
        w = v.trajectory("w", w, self.n_samples, self.n_outputs)
        out = np.zeros((self.n_samples, self.n_inputs))
        for c in range(self.n_inputs):
            for i in range(self.n_outputs):
                u = np.zeros((self.n_samples, self.n_inputs))
                u[:, c] = w[::-1, i]
                out[:, c] += self._apply(u)[::-1, i]
        return out

    @quiet()
    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """``u + beta G^T Q e`` with ``G^T`` measured on the plant."""
        self._require_setup()
        return self._input(u) + self.beta * self.adjoint(self._error(e) @ self.Q.T)

    def __repr__(self) -> str:
        return f"ModelFree(beta={self.beta:.4g})"
