"""A gain decreasing over the trials (stochastic-approximation ILC): :class:`DecreasingGain`.

.. math::

    u_{k+1} = u_k + \\gamma_k \\big(\\text{law}(u_k, e_k) - u_k\\big), \\qquad
    \\gamma_k = \\frac{\\gamma_0}{(\\max(k - k_0, 0) + 1)^a},

e.g. ``u_{k+1} = u_k + gamma_k L e_k`` around a P-type or norm-optimal law. With measurement
noise of covariance ``S`` a constant-gain law converges to a stationary error covariance (the
noise it feeds back every trial; :func:`ilc.noise_covariance`), while for ``1/2 < a <= 1`` the
gains satisfy ``sum gamma_k = inf`` and ``sum gamma_k^2 < inf`` (Robbins-Monro), so the input
converges to the noise-free optimum (the learned input averages the noise away). With an exact
inverse law ``L = G^{-1}``, ``gamma_0 = 1``, ``a = 1`` and ``k_0 = 0``, ``u_k`` is exactly the
inverse of the mean of the ``k`` measured outputs so far: the true error's RMS falls as
``sigma / sqrt(k)`` where the constant gain stays at ``sigma``. The price is slower learning of
the deterministic error: ``k_0`` trials at the full gain ``gamma_0`` learn it first.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ILCValueError
from ilc.law import LearningLaw, Trial
from ilc.model import quiet


class DecreasingGain(LearningLaw):
    """Scale any law's input change by a gain ``gamma_k`` decreasing with the trial index k.

    O(N m) per update on top of the inner law. :func:`ilc.analyze` sees the first trial's map
    (``gamma_0``); the law is not time-invariant.

    Args:
        law: the inner :class:`ilc.LearningLaw`.
        gamma0: first gain ``gamma_0`` > 0.
        exponent: decay exponent ``a`` >= 0 (0: constant gain; ``1/2 < a <= 1`` for
            stochastic-approximation convergence).
        delay: trials ``k_0`` >= 0 at the full gain before it starts to decrease.
        schedule: ``schedule(k) -> gamma_k`` instead of the formula (k is the 0-based trial
            index); it must return finite values > 0.
    """

    def __init__(
        self,
        law: LearningLaw,
        gamma0: float = 1.0,
        exponent: float = 1.0,
        delay: int = 0,
        schedule: Callable[[int], float] | None = None,
    ) -> None:
        if not isinstance(law, LearningLaw):
            raise ILCValueError(f"law: expected a LearningLaw, got {type(law).__name__}", "law")
        if schedule is not None and not callable(schedule):
            raise ILCValueError(
                f"schedule: expected a callable k -> gamma_k or None, got "
                f"{type(schedule).__name__}",
                "schedule",
            )
        self.law = law
        self.gamma0 = v.positive("gamma0", gamma0)
        self.exponent = float(exponent)
        if not (np.isfinite(self.exponent) and self.exponent >= 0.0):
            raise ILCValueError(
                f"exponent: expected a finite number >= 0, got {exponent!r}", "exponent"
            )
        self.delay = v.as_int("delay", delay, minimum=0)
        self.schedule = schedule
        self.input_identity = law.input_identity

    def gain(self, k: int) -> float:
        """``gamma_k`` for the 0-based trial index ``k``.

        Raises:
            ILCValueError: ``schedule`` returned a value that is not finite and > 0.
        """
        if self.schedule is not None:
            g = self.schedule(int(k))
            try:
                return v.positive("schedule", g)
            except ILCValueError as exc:
                raise ILCValueError(
                    f"schedule: expected a finite gain > 0 at trial index {k}, got {g!r}",
                    "schedule",
                ) from exc
        return self.gamma0 / (max(int(k) - self.delay, 0) + 1) ** self.exponent

    def setup(self, plant: Any, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind the inner law too."""
        super().setup(plant, reference, mask)
        self.law.setup(plant, reference, self.mask)

    @quiet()
    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """``u + gamma_k (law.update(u, e, trial) - u)`` with ``k = trial.index``."""
        self._require_setup()
        uu = np.asarray(u, dtype=float)
        inner = np.asarray(self.law.update(u, e, trial), dtype=float)
        return uu + self.gain(trial.index) * (inner - uu)

    def __repr__(self) -> str:
        if self.schedule is not None:
            return f"DecreasingGain({self.law!r}, schedule={self.schedule!r})"
        return (
            f"DecreasingGain({self.law!r}, gamma0={self.gamma0:g}, exponent={self.exponent:g}, "
            f"delay={self.delay})"
        )
