"""Update on the mean error of n trials run with the same input: :class:`TrialAveraging`.

The input is held for ``n`` trials; after the n-th the inner law updates once on the mean error

.. math::

    \\bar e = \\frac1n \\sum_{i=1}^{n} e_{k,i} = e_k^{\\text{true}} - \\bar v, \\qquad
    \\operatorname{cov} \\bar v = \\frac{S}{n},

(``e_{k,i}`` the n measurements of the same input ``u_k``, ``S`` the covariance of the
measurement noise). The update map is the inner law's, driven by ``1/n`` of the noise
covariance, so the stationary error covariance of a constant-gain LTI law is exactly ``1/n``
times the inner law's (:func:`ilc.noise_covariance` scales it by :attr:`noise_variance_factor`),
at the cost of ``n`` trials per update.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ILCValueError
from ilc.law import LearningLaw, Trial


class TrialAveraging(LearningLaw):
    """Hold the input for ``n`` trials, then update the inner law on their mean error.

    The inner law sees the update count as ``trial.index`` (so a :class:`ilc.DecreasingGain`
    inside decreases per update, not per trial) and the mean error as ``trial.e``.
    :meth:`lifted_update` is the inner law's map per update; :func:`ilc.analyze` therefore
    counts updates, each of ``n`` trials.

    Args:
        law: the inner :class:`ilc.LearningLaw`.
        n: trials averaged per update, >= 1 (1: the inner law itself).
    """

    def __init__(self, law: LearningLaw, n: int) -> None:
        if not isinstance(law, LearningLaw):
            raise ILCValueError(f"law: expected a LearningLaw, got {type(law).__name__}", "law")
        self.law = law
        self.n = v.as_int("n", n, minimum=1)
        self.input_identity = law.input_identity
        self._errors: list[np.ndarray] = []
        self._updates = 0

    @property
    def noise_variance_factor(self) -> float:
        """``1/n``: the noise covariance an update sees, relative to one trial's."""
        return 1.0 / self.n

    def setup(self, plant: Any, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind the inner law; forget any collected errors."""
        super().setup(plant, reference, mask)
        self.law.setup(plant, reference, self.mask)
        self._errors = []
        self._updates = 0

    def setup_bytes(self, n_samples: int, n_inputs: int, n_outputs: int, n_states: int) -> float:
        """The inner law's, and the ``n`` errors collected per update [bytes]."""
        inner = self.law.setup_bytes(n_samples, n_inputs, n_outputs, n_states)
        return inner + 8.0 * float(self.n) * float(n_samples) * float(n_outputs)

    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """``u`` until ``n`` errors of this input are collected, then the inner law's update."""
        self._require_setup()
        self._errors.append(np.array(e, dtype=float))
        if len(self._errors) < self.n:
            return np.array(u, dtype=float)
        mean = np.mean(self._errors, axis=0)
        self._errors = []
        inner_trial = dataclasses.replace(
            trial, index=self._updates, e=mean, y=trial.reference - mean
        )
        self._updates += 1
        return np.asarray(self.law.update(u, mean, inner_trial), dtype=float)

    def lifted_update(self) -> tuple[np.ndarray, np.ndarray]:
        """The inner law's ``(T_u, T_e)`` (one update, after ``n`` trials)."""
        self._require_setup()
        return self.law.lifted_update()

    def frequency_response(self, w: np.ndarray) -> np.ndarray | None:
        """The inner law's (per update)."""
        return self.law.frequency_response(w)

    def q_response(self, w: np.ndarray) -> np.ndarray | None:
        """The inner law's."""
        return self.law.q_response(w)

    def __repr__(self) -> str:
        return f"TrialAveraging({self.law!r}, n={self.n})"
