"""Model-inverse ILC with a learning gain: :class:`ModelInverse`.

.. math::

    u_{k+1} = u_k + \\beta\\, G^{+} e_k,

with ``G^+`` the (truncated) pseudo-inverse of the model's lifted matrix. On an exact model the
error on the influenceable samples contracts by ``1 - beta`` per trial (dead-beat for
``beta = 1``); with a model error ``G_plant = G (I + Delta)`` it converges monotonically while
``||I - beta (I + Delta)|| < 1``, so ``beta < 1`` buys robustness. Singular values below
``rcond * sigma_max`` are dropped, which regularises nearly uncontrollable directions.
"""

from __future__ import annotations

import numpy as np

from ilc import _validate as v
from ilc.law import LearningLaw, Trial
from ilc.model import LinearModel, check_finite_model, model_argument, quiet, resolve_model
from ilc.plant import Plant


class ModelInverse(LearningLaw):
    """Regularised model-inverse ILC ``u_{k+1} = u_k + beta G^+ e_k``.

    Forms ``G`` and its SVD at setup: O((N m)^3) time and O((N m)^2) memory (short horizons
    only; use :class:`ilc.NormOptimal` with a small ``r`` for long ones). O((N m)^2) per update.

    Args:
        beta: learning gain in (0, 2) (1: dead-beat on the model).
        rcond: relative cut-off of the singular values kept, in [0, 1).
        model: linear model (:class:`ilc.LinearPlant`); None uses the plant (it must be linear).
    """

    def __init__(
        self, beta: float = 1.0, rcond: float = 1e-8, model: LinearModel | None = None
    ) -> None:
        self.beta = v.positive("beta", beta)
        if not self.beta < 2.0:
            raise v.ILCValueError(f"beta: expected a value in (0, 2), got {beta!r}", "beta")
        rc = v.as_real("rcond", rcond)
        if not 0.0 <= rc < 1.0:
            raise v.ILCValueError(f"rcond: expected a value in [0, 1), got {rcond!r}", "rcond")
        self.rcond = rc
        self.model_arg = model_argument(model)

    @quiet()
    def setup(self, plant: Plant, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind to the plant: resolve the model and form its truncated pseudo-inverse.

        Raises:
            NonFiniteError: the model's lifted matrix overflows (checked before the SVD).
        """
        super().setup(plant, reference, mask)
        self.model = resolve_model(self.model_arg, plant, "ModelInverse")
        check_finite_model(self.model, self._model_argument, "ModelInverse (the SVD of G)")
        g = self.model.lifted()
        uu, s, vt = np.linalg.svd(g, full_matrices=False)
        keep = s > self.rcond * s[0] if s.size and s[0] > 0 else np.zeros_like(s, bool)
        self._pinv = (vt[keep].T / s[keep]) @ uu[:, keep].T
        self.rank = int(keep.sum())

    def setup_bytes(self, n_samples: int, n_inputs: int, n_outputs: int, n_states: int) -> float:
        """``G``, its SVD factors and the pseudo-inverse (``(N p) x (N m)`` 7.5 times, LAPACK's
        workspace included; measured 6 at N = 1000) [bytes]
        (:meth:`ilc.LearningLaw.setup_bytes`)."""
        return 60.0 * float(n_samples) ** 2 * float(n_inputs) * float(n_outputs)

    @quiet()
    def step(self, e: np.ndarray) -> np.ndarray:
        """The input change ``beta G^+ e`` ``(N, m)``."""
        self._require_setup()
        ee = self._error(e).reshape(-1)
        return (self.beta * (self._pinv @ ee)).reshape(self.n_samples, self.n_inputs)

    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """``u + step(e)``."""
        return self._input(u) + self.step(e)

    def __repr__(self) -> str:
        return f"ModelInverse(beta={self.beta}, rcond={self.rcond})"
