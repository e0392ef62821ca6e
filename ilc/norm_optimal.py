"""Norm-optimal ILC (Amann, Owens & Rogers): :class:`NormOptimal`.

.. math::

    u_{k+1} = u_k + du, \\qquad
    du = \\arg\\min_{du} \\|e_k - G\\, du\\|_Q^2 + \\|du\\|_R^2
       = (G^T \\bar Q G + \\bar R)^{-1} G^T \\bar Q\\, e_k,

with ``G`` the lifted matrix of the *model* (which may differ from the plant), and
``\\bar Q = I_N \\otimes Q``, ``\\bar R = I_N \\otimes R``. On the model, the error contracts
monotonically: ``e_{k+1} = (I + G R^{-1} G^T Q)^{-1} e_k`` (for Q = q I), every mode with
singular value ``sigma`` by ``r / (r + q sigma^2)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import NonFiniteError
from ilc.law import LearningLaw, Trial
from ilc.model import (
    LinearModel,
    check_finite_model,
    lifted_norm,
    model_argument,
    quiet,
    resolve_model,
)
from ilc.plant import Plant
from ilc.riccati import norm_optimal_apply, norm_optimal_gains

METHODS = ("auto", "lifted", "riccati")

#: Default relative input-change weight: ``r = R_REL * q * ||G||_2^2``.
R_REL = 1e-7


class NormOptimal(LearningLaw):
    """Norm-optimal ILC on a linear model, MIMO; lifted or Riccati implementation.

    ``method="lifted"`` factors ``G^T Q G + R`` once (O((N m)^3) time, O((N m)^2) memory), then
    each update costs O((N m)^2). ``method="riccati"`` runs the Riccati sweep of
    :mod:`ilc.riccati` once at setup (O(N n^3)) and two O(N n^2) passes per update, in
    O(N n (n + m)) memory: no N x N matrix. ``"auto"`` (default) picks
    lifted when ``N m <= lifted_max`` and Riccati otherwise. Both give the same update (tested).

    Args:
        q: error weight, positive scalar or ``(p,)``/``(p, p)`` [1/output units^2].
        r: input-change weight, positive scalar or ``(m,)``/``(m, m)`` [1/input units^2]. None
            (default) scales to the model: ``r = 1e-7 * max(eig(Q)) * ||G||_2^2``, nearly the
            model inverse for the well-excited directions, still regularised for the rest.
        model: linear model (:class:`ilc.LinearPlant`); None uses the plant (it must be linear).
        method: ``"auto"``, ``"lifted"`` or ``"riccati"``.
        lifted_max: largest ``N m`` for which ``"auto"`` picks the lifted method.
    """

    def __init__(
        self,
        q: Any = 1.0,
        r: Any = None,
        model: LinearModel | None = None,
        method: str = "auto",
        lifted_max: int = 2000,
    ) -> None:
        self._q_raw = v.as_weight("q", q)
        self._r_raw = None if r is None else v.as_weight("r", r)
        self.model_arg = model_argument(model)
        self.method = v.as_choice("method", method, METHODS)
        self.lifted_max = v.as_int("lifted_max", lifted_max, minimum=1)
        self.used_method = ""

    @quiet()
    def setup(self, plant: Plant, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind to the plant: resolve the model and weights; factor the lifted system if used.

        Raises:
            NonFiniteError: the model's lifted matrix overflows (needed by the lifted method and
                the default ``r``), or the Riccati sweep does.
        """
        super().setup(plant, reference, mask)
        self.model = resolve_model(self.model_arg, plant, "NormOptimal")
        m, p = self.n_inputs, self.n_outputs
        self.Q = v.as_weight("q", self._q_raw, p)
        has_d = bool(np.any(self.model.D))
        fits = self.n_samples * m <= self.lifted_max
        if self._r_raw is None or self.method == "lifted" or (self.method == "auto" and fits):
            check_finite_model(
                self.model, self._model_argument, "NormOptimal (lifted G or the default r)"
            )
        if self._r_raw is None:
            scale = float(np.linalg.eigvalsh(self.Q).max()) * lifted_norm(self.model) ** 2
            self.R = max(R_REL * scale, np.finfo(float).tiny) * np.eye(m)
        else:
            self.R = v.as_weight("r", self._r_raw, m)
        if self.method == "riccati" and has_d:
            raise v.ILCValueError(
                "method: expected 'lifted' for a model with feedthrough D != 0, got 'riccati'",
                "method",
            )
        if self.method == "auto":
            method = "lifted" if has_d or fits else "riccati"
        else:
            method = self.method
        self.used_method = method
        if method == "riccati":
            mdl = self.model
            self._gains = norm_optimal_gains(
                mdl.Ad, mdl.Bd, mdl.C, self.Q, self.R, self.n_samples, r_name="r"
            )
            if not all(np.all(np.isfinite(x)) for x in (self._gains.K, self._gains.F)):
                raise NonFiniteError(
                    f"model: expected a finite Riccati sweep, got NaN/inf gains for {mdl!r} "
                    f"(its lifted model overflows); use a shorter horizon or a larger r",
                    "model",
                )
        if method == "lifted":
            g = self.model.lifted()
            n = self.n_samples
            qg = np.einsum("ab,jbk->jak", self.Q, g.reshape(n, p, n * m)).reshape(n * p, n * m)
            self._gtq = qg.T
            w = g.T @ qg + np.kron(np.eye(n), self.R)
            if not np.all(np.isfinite(w)):  # checked before the Cholesky factorisation
                raise NonFiniteError(
                    f"{self._model_argument}: expected a finite G^T Q G + R, got NaN/inf for "
                    f"{self.model!r} (its lifted model is too large); use a shorter horizon, "
                    f"a smaller q, or method='riccati'",
                    self._model_argument,
                )
            import scipy.linalg  # lazy: keeps `import ilc` cheap

            self._factor = scipy.linalg.cho_factor(w)

    def setup_bytes(self, n_samples: int, n_inputs: int, n_outputs: int, n_states: int) -> float:
        """The lifted method's ``G``, ``Q G`` (``(N p) x (N m)``) and ``G^T Q G + R``, its
        temporaries and Cholesky factor (``(N m)^2`` four times); the Riccati sweep's gains
        (``N (n^2 + 2 m n + m p)``, twice) [bytes] (:meth:`ilc.LearningLaw.setup_bytes`)."""
        n, m, p = float(n_samples), float(n_inputs), float(n_outputs)
        lifted = self.method == "lifted" or (
            self.method == "auto" and n_samples * n_inputs <= self.lifted_max
        )
        if lifted:
            return 8.0 * (2.0 * (n * p) * (n * m) + 4.0 * (n * m) ** 2)
        s = float(max(n_states, n_outputs))
        return 16.0 * n * (s * s + 2.0 * m * s + m * p)

    @quiet()
    def step(self, e: np.ndarray) -> np.ndarray:
        """The input change ``du`` ``(N, m)`` for error ``e`` ``(N, p)`` (NaN where it overflows:
        :func:`ilc.run` then reports the run as diverged)."""
        self._require_setup()
        ee = self._error(e)
        if self.used_method == "lifted":
            import scipy.linalg  # lazy: keeps `import ilc` cheap

            rhs = self._gtq @ ee.reshape(-1)
            if not np.all(np.isfinite(rhs)):  # scipy would raise a raw ValueError
                return np.full((self.n_samples, self.n_inputs), np.nan)
            du = scipy.linalg.cho_solve(self._factor, rhs)
            return np.asarray(du).reshape(self.n_samples, self.n_inputs)
        return norm_optimal_apply(self._gains, ee)

    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """``u + du``."""
        return self._input(u) + self.step(e)

    def __repr__(self) -> str:
        return f"NormOptimal(method={self.method!r}, used={self.used_method!r})"
