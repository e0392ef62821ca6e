"""Stationary error covariance of an LTI law under output noise: :func:`noise_covariance`.

With white measurement noise ``v_k`` (covariance ``S = sigma^2 I`` per sample, independent over
trials) the law reads ``e^meas_k = e_k - v_k``. For a law ``u_{k+1} = u_k + T_e e^meas_k``
(``T_u = I``), on the samples ``M`` the input can influence, the deviation of the true error
from its fixed point obeys

.. math::

    \\delta e_{k+1} = T\\, \\delta e_k + G_M T_e\\, v_k, \\qquad T = I - G_M T_{e,M},

and otherwise (a Q-filtered law) the input deviation obeys
``delta u_{k+1} = (T_u - T_e G) delta u_k - T_e v_k``, with ``delta e = -G delta u``. When the
map's spectral radius is below 1 the covariance converges to the solution of the discrete
Lyapunov equation

.. math:: \\Sigma = T \\Sigma T^T + W, \\qquad W = c\\, B_v S B_v^T,

(``B_v`` the noise's input matrix above; ``c`` the law's ``noise_variance_factor``, ``1/n`` for
:class:`ilc.TrialAveraging`), solved on the lifted map by
``scipy.linalg.solve_discrete_lyapunov``. The measured error adds the noise itself:
``Sigma_meas = Sigma + S`` (``v_k`` is independent of ``delta e_k``). O((N p)^3) time and
O((N max(m, p))^2) memory, like :func:`ilc.analyze`: short horizons only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ILCValueError, ModelRequiredError, ShapeError
from ilc.law import LearningLaw
from ilc.model import check_finite_model, quiet
from ilc.plant import influence_mask
from ilc.runner import stop_mask

#: Largest analysed dimension for which the full covariance is kept in the result.
FULL_COVARIANCE_MAX = 2000


@dataclass
class NoiseCovariance:
    """What :func:`noise_covariance` predicts (all RMS values in output units).

    Attributes:
        sigma: noise standard deviation per output ``(p,)``.
        true_rms: stationary RMS of the true (noise-free) error's deviation from the fixed
            point, over the stop rule's samples (``inf`` when the law does not converge).
        measured_rms: the same for the measured error (``sqrt(true_rms^2 + mean sigma^2)``).
        true_variance: ``(N, p)`` stationary variance of the true error per sample (0 where
            the input has no influence; ``inf`` everywhere when not stationary).
        measured_variance: ``(N, p)`` the same for the measured error.
        covariance: full stationary covariance of the true error on :attr:`samples`
            (row-major sample/output order), or None when larger than
            :data:`FULL_COVARIANCE_MAX` or not stationary.
        samples: ``(N, p)`` bool, the samples :attr:`covariance` covers.
        spectral_radius: of the map iterated (< 1: stationary).
        amplification: ``true_rms / rms(sigma)``: how much of the noise the law passes on.
        map_kind: ``"error"`` or ``"input"``, as in :class:`ilc.Analysis`.
    """

    sigma: np.ndarray
    true_rms: float
    measured_rms: float
    true_variance: np.ndarray
    measured_variance: np.ndarray
    covariance: np.ndarray | None
    samples: np.ndarray
    spectral_radius: float
    amplification: float
    map_kind: str

    @property
    def stationary(self) -> bool:
        """Whether the error covariance converges (spectral radius < 1)."""
        return self.spectral_radius < 1.0

    def __repr__(self) -> str:
        return (
            f"NoiseCovariance(sigma={self.sigma.tolist()}, true_rms={self.true_rms:.4g}, "
            f"measured_rms={self.measured_rms:.4g}, amplification={self.amplification:.4g}, "
            f"spectral_radius={self.spectral_radius:.6g}, {self.map_kind} map)"
        )


def noise_bytes(n: int, m: int, p: int, input_identity: bool = True) -> int:
    """Estimated peak memory of :func:`noise_covariance` [bytes]: the lifted ``G``, ``T_u``,
    ``T_e`` and the Lyapunov solve's ~10 copies of the ``d x d`` map (``d = N p`` or ``N m``)."""
    d = n * (p if input_identity else m)
    return 8 * (2 * n * n * p * m + 2 * (n * m) ** 2 + 10 * d * d)


def _sigma(sigma: Any, p: int) -> np.ndarray:
    s = v.finite_array("noise_sigma", sigma)
    if s.ndim == 0:
        s = np.full(p, float(s))
    if s.shape != (p,):
        raise ShapeError(
            f"noise_sigma: expected a scalar or shape ({p},), got {s.shape}", "noise_sigma"
        )
    if np.any(s < 0.0):
        raise ILCValueError(f"noise_sigma: expected values >= 0, got {s.tolist()}", "noise_sigma")
    return s


def noise_covariance(
    plant_or_model: Any,
    law: LearningLaw,
    sigma: Any,
    reference: Any = None,
    samples: Any = "influenceable",
    max_bytes: float = 2 * 2**30,
) -> NoiseCovariance:
    """Predict the stationary error covariance of ``law`` under white output noise ``sigma``.

    Args:
        plant_or_model: a linear plant with ``lifted()`` (:class:`ilc.LinearPlant`).
        law: a linear :class:`ilc.LearningLaw` (set up here on ``plant_or_model``).
        sigma: noise standard deviation, scalar or ``(p,)`` >= 0 [output units].
        reference: ``(N, p)`` for the law's setup (zeros by default; an LTI law's covariance
            does not depend on it).
        samples: the stop rule's samples, as in :func:`ilc.run` (the RMS values cover them).
        max_bytes: largest memory estimate allowed [bytes] (default 2 GiB).

    Returns:
        The :class:`NoiseCovariance`.

    Raises:
        ModelRequiredError: ``plant_or_model`` has no ``lifted()``.
        ILCValueError: the estimate (:func:`noise_bytes`) exceeds ``max_bytes``; a bad sigma.
        NonFiniteError: the lifted model overflows.
    """
    plant = plant_or_model
    if not hasattr(plant, "lifted"):
        raise ModelRequiredError(
            f"plant_or_model: expected a linear plant with lifted(), got {type(plant).__name__}",
            "plant_or_model",
        )
    n, m, p = int(plant.n_samples), int(plant.n_inputs), int(plant.n_outputs)
    s = _sigma(sigma, p)
    limit = v.positive("max_bytes", max_bytes)
    need = noise_bytes(n, m, p, law.input_identity)
    if need > limit:
        raise ILCValueError(
            f"plant_or_model: the noise covariance needs about {need / 2**30:.3g} GiB ({need} "
            f"bytes) for the lifted Lyapunov equation of N = {n} samples (m = {m}, p = {p}), "
            f"expected at most max_bytes = {limit / 2**30:.3g} GiB ({limit:.0f} bytes); "
            f"analyse fewer samples (plant.with_samples(N)), or raise max_bytes",
            "plant_or_model",
        )
    check_finite_model(plant, "plant_or_model", "the noise covariance")
    r = np.zeros((n, p)) if reference is None else v.trajectory("reference", reference, n, p)
    sel = stop_mask(plant, samples, n, p)
    with quiet():
        law.setup(plant, r)
        return _covariance(plant, law, s, sel)


def _covariance(plant: Any, law: LearningLaw, s: np.ndarray, sel: np.ndarray) -> NoiseCovariance:
    import scipy.linalg  # lazy: keeps `import ilc` cheap

    from ilc.analysis import spectral_radius

    n, p = plant.n_samples, plant.n_outputs
    g = np.asarray(plant.lifted())
    tu, te = law.lifted_update()
    msel = (sel | influence_mask(plant)).reshape(-1)
    noise_var = np.tile(s**2, n)  # (N p,): diag of S, row-major
    factor = float(getattr(law, "noise_variance_factor", 1.0))
    if law.input_identity:
        kind = "error"
        t = np.eye(int(msel.sum())) - g[msel] @ te[:, msel]
        bv = g[msel] @ te  # (d, N p)
        times = np.flatnonzero(msel) // p
    else:
        kind = "input"
        t = tu - te @ g
        bv = -te
        times = np.arange(t.shape[0]) // plant.n_inputs
    w = factor * (bv * noise_var[None, :]) @ bv.T
    rho = spectral_radius(t, times) if np.all(np.isfinite(t)) else np.inf
    sig_rms = float(np.sqrt(np.mean(s**2)))
    samples = msel.reshape(n, p)
    var = np.zeros(n * p)
    cov: np.ndarray | None = None
    if rho < 1.0:
        x = scipy.linalg.solve_discrete_lyapunov(t, 0.5 * (w + w.T))
        x = 0.5 * (x + x.T)
        if kind == "input":
            x = g[msel] @ x @ g[msel].T
        var[msel] = np.maximum(np.diag(x), 0.0)
        cov = x if x.shape[0] <= FULL_COVARIANCE_MAX else None
        true_rms = float(np.sqrt(np.mean(var[sel.reshape(-1)])))
    else:
        var[:] = np.inf
        true_rms = np.inf
    meas = var + noise_var
    measured_rms = float(np.sqrt(np.mean(meas[sel.reshape(-1)])))
    amp = true_rms / sig_rms if sig_rms > 0.0 else (0.0 if true_rms == 0.0 else np.inf)
    return NoiseCovariance(
        sigma=s,
        true_rms=true_rms,
        measured_rms=measured_rms,
        true_variance=var.reshape(n, p),
        measured_variance=meas.reshape(n, p),
        covariance=cov,
        samples=samples,
        spectral_radius=float(rho),
        amplification=float(amp),
        map_kind=kind,
    )
