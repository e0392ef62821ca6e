"""White measurement noise on any plant's output: :class:`NoisyPlant`.

.. math:: y^{\\text{meas}}_k = y_k + v_k, \\qquad v_k(t_j) \\sim \\mathcal N(0, \\operatorname{diag}
    \\sigma^2)\\ \\text{i.i.d. over samples and trials},

so a law sees the measured error ``e^meas = r - y^meas = e^true - v``. The noise-free plant stays
available (:attr:`NoisyPlant.plant`) to score the *true* error of a run
(:meth:`NoisyPlant.true_rms`), the figure that matters when the noise is only in the sensor.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ILCValueError, ShapeError


class NoisyPlant:
    """A plant whose :meth:`simulate` adds seeded white noise to the output.

    Every other attribute (``n_samples``, ``dt``, ``lifted``, ``Ad``, ...) is the wrapped
    plant's, so model-based laws and :func:`ilc.analyze` see the noise-free model (analyse
    :attr:`plant` itself: the analysis simulates the free response once).

    Args:
        plant: any :class:`ilc.Plant`.
        sigma: noise standard deviation, scalar or ``(p,)`` >= 0 [output units].
        seed: seed of the noise (an int >= 0, ``None`` for fresh entropy, or a
            ``numpy.random.Generator``).

    Raises:
        ILCValueError: ``plant`` is not a plant, a bad ``sigma`` or ``seed``.
    """

    def __init__(self, plant: Any, sigma: Any, seed: Any = 0) -> None:
        if not callable(getattr(plant, "simulate", None)) or not hasattr(plant, "n_outputs"):
            raise ILCValueError(
                f"plant: expected an ilc.Plant (simulate(u), n_outputs), got {v.short(plant)}",
                "plant",
            )
        if not isinstance(seed, np.random.Generator):
            v.as_seed("seed", seed)
        self.plant = plant
        p = int(plant.n_outputs)
        s = v.finite_array("sigma", sigma)
        if s.ndim == 0:
            s = np.full(p, float(s))
        if s.shape != (p,):
            raise ShapeError(f"sigma: expected a scalar or shape ({p},), got {s.shape}", "sigma")
        if np.any(s < 0.0):
            raise ILCValueError(f"sigma: expected values >= 0, got {s.tolist()}", "sigma")
        self.sigma = s
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)

    def __getattr__(self, name: str) -> Any:
        if name == "plant":  # not set yet (unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.plant, name)

    def simulate(self, u: np.ndarray) -> np.ndarray:
        """The wrapped plant's output plus a fresh noise draw ``(N, p)``."""
        y = np.asarray(self.plant.simulate(u), dtype=float)
        return y + self.sigma * self.rng.standard_normal(y.shape)

    def true_errors(self, result: Any) -> np.ndarray:
        """The noise-free errors ``r - plant.simulate(u_k)`` ``(K, N, p)`` of a run's inputs.

        Args:
            result: an :class:`ilc.ILCResult` of a run on this plant.
        """
        return np.array([result.reference - self.plant.simulate(u) for u in result.u])

    def true_rms(self, result: Any) -> np.ndarray:
        """RMS of the noise-free error over the run's stop-rule samples, per trial ``(K,)``."""
        e = self.true_errors(result)
        return np.sqrt(np.mean(e[:, result.mask] ** 2, axis=1))

    def __repr__(self) -> str:
        return f"NoisyPlant({self.plant!r}, sigma={self.sigma.tolist()})"
