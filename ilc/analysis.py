"""Convergence analysis before the first trial: :func:`analyze` and its :class:`Analysis`.

On the lifted system ``y = G u + y_free`` (``G`` of the plant or model analysed), a linear law
``u_{k+1} = T_u u_k + T_e e_k`` gives, with ``M`` the influenceable output samples
(:func:`ilc.influence_mask`, the same set the stop rule uses):

- when ``T_u = I`` (every law but a Q-filtered one) the **error map**
  ``e_{k+1,M} = (I - G_M T_{e,M}) e_{k,M} + f`` with ``f = -G_M T_{e,\\bar M} e_{\\bar M}`` (the
  errors the input cannot change, read by the law; 0 when the law ignores them);
- otherwise the **input map** ``u_{k+1} = (T_u - T_e G) u_k + T_e (r - y_free)``.

Its spectral radius < 1 is necessary and sufficient for convergence (to the fixed point);
its induced 2-norm < 1 gives monotonic convergence in the 2-norm, at least the factor
``monotonic_norm`` per trial. For an LTI plant ``P(z)`` and LTI law ``L(z)`` (edge effects
ignored), the frequency-domain condition ``sup_w sigma_max(Q(w) (I - L P)(e^{jw})) < 1``
bounds the finite-horizon norm from above, so it is sufficient for monotonic convergence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ILCValueError, ModelRequiredError, NonFiniteError
from ilc.frequency import frequency_norm
from ilc.law import LearningLaw
from ilc.model import check_finite_model, quiet, sigma_max, spectral_radius
from ilc.plant import LiftedPlant, as_plant, influence_mask
from ilc.runner import LAW_HINT, stop_mask

#: Default ``max_bytes`` of :func:`analyze`: 2 GiB.
MAX_BYTES = 2 * 2**30

#: Largest ``n_frequencies`` of :func:`analyze` (a grid of 2^20 points on [0, pi]).
MAX_FREQUENCIES = 2**20


@dataclass
class Analysis:
    """What :func:`analyze` predicts.

    Attributes:
        map: the trial-to-trial map (see :attr:`map_kind`).
        map_kind: ``"error"`` (on the influenceable error samples, plus any other sample the
            stop rule reads) or ``"input"``.
        spectral_radius: ``max |eig(map)|``; < 1 iff the iteration converges.
        monotonic_norm: ``||map||_2``; < 1 gives monotonic convergence in the 2-norm.
        converges: ``spectral_radius < 1``.
        monotonic: ``monotonic_norm < 1``.
        fixed_point_error: ``max |e_inf|`` on the influenceable samples, where the iteration
            converges (needs a reference).
        predicted_trials: trials until ``max |e| < tol`` iterating the lifted map (None if not
            within ``max_trials`` or no reference/tol given).
        trials_bound: guaranteed upper bound on those trials from ``monotonic_norm`` (monotonic
            laws only, else None).
        predicted_status: the status :func:`ilc.run` will report with the same ``tol``,
            ``max_trials`` and ``divergence_factor`` (None without a reference).
        frequency_norm: ``sup_w sigma_max(Q (I - L P))`` for LTI plant and law, else None.
        mask: ``(N, p)`` analysed samples (the stop rule's).
        noise: the stationary error covariance under output noise
            (:class:`ilc.noise.NoiseCovariance`) when ``analyze`` was given ``noise_sigma``,
            else None.
    """

    map: np.ndarray
    map_kind: str
    spectral_radius: float
    monotonic_norm: float
    converges: bool
    monotonic: bool
    fixed_point_error: float | None
    predicted_trials: int | None
    trials_bound: int | None
    predicted_status: str | None
    frequency_norm: float | None
    mask: np.ndarray
    noise: Any = None

    def __repr__(self) -> str:
        freq = "None" if self.frequency_norm is None else f"{self.frequency_norm:.6g}"
        fixed = "None" if self.fixed_point_error is None else f"{self.fixed_point_error:.3g}"
        return (
            f"Analysis({self.map_kind} map {self.map.shape}, spectral_radius="
            f"{self.spectral_radius:.6g}, monotonic_norm={self.monotonic_norm:.6g}, "
            f"converges={self.converges}, monotonic={self.monotonic}, fixed_point_error={fixed}, "
            f"predicted_trials={self.predicted_trials}, predicted_status="
            f"{self.predicted_status!r}, trials_bound={self.trials_bound}, frequency_norm={freq})"
        )

    @property
    def frequency_monotonic(self) -> bool | None:
        """``frequency_norm < 1`` (None when not computed)."""
        return None if self.frequency_norm is None else self.frequency_norm < 1.0


def analyze(
    plant_or_model: LiftedPlant,
    law: LearningLaw,
    reference: Any = None,
    u0: Any = None,
    tol: float = 0.05,
    max_trials: int = 1000,
    samples: Any = "influenceable",
    n_frequencies: int = 2048,
    divergence_factor: float = 1e6,
    max_bytes: float = MAX_BYTES,
    noise_sigma: Any = None,
) -> Analysis:
    """Predict how ``law`` converges on a linear plant (or model) before running a trial.

    Builds the lifted matrices, so O((N max(m, p))^2) memory and O((N max(m, p))^3) time: for
    short horizons (N ~ 100s). ``law.setup`` is called on ``plant_or_model``. The memory is
    estimated first (:func:`analysis_bytes`) and checked against ``max_bytes``.

    Args:
        plant_or_model: a linear plant with ``lifted()`` (:class:`ilc.LinearPlant`).
        law: a linear :class:`ilc.LearningLaw` (its own model, if any, may differ).
        reference: ``(N, p)``; needed for the fixed point and the trial predictions.
        u0: first input ``(N, m)``, zeros by default.
        tol: tolerance of the predicted ``max |e| < tol`` (output units).
        max_trials: horizon of the predicted trial count.
        samples: the error samples analysed, as in :func:`ilc.run`: ``"influenceable"``
            (default), ``"all"`` or an ``(N, p)`` bool mask.
        n_frequencies: grid on ``[0, pi]`` [rad/sample] for the frequency-domain condition,
            1 to :data:`MAX_FREQUENCIES` points.
        divergence_factor: as in :func:`ilc.run`: the predicted run stops as ``"diverged"``
            when ``max |e|`` exceeds this times the first trial's.
        max_bytes: largest memory estimate allowed [bytes] (default 2 GiB).
        noise_sigma: white output-noise standard deviation, scalar or ``(p,)`` [output units]:
            also predict the stationary error covariance (:func:`ilc.noise_covariance`, in
            :attr:`Analysis.noise`); None (default) skips it.

    Returns:
        The :class:`Analysis`.

    Raises:
        ModelRequiredError: ``plant_or_model`` has no ``lifted()``.
        ILCValueError: the lifted matrices would need more than ``max_bytes``; a plant that is
            not an :class:`ilc.Plant`, a law that is not an :class:`ilc.LearningLaw`, or a bad
            tol, max_trials, n_frequencies, divergence_factor or max_bytes.
        NonFiniteError: its lifted matrix (or the law's map, or its frequency response)
            overflows.
    """
    if not hasattr(as_plant("plant_or_model", plant_or_model), "lifted"):
        raise ModelRequiredError(
            f"plant_or_model: expected a linear plant with lifted(), got "
            f"{type(plant_or_model).__name__}",
            "plant_or_model",
        )
    plant = plant_or_model
    law = v.as_instance("law", law, LearningLaw, LAW_HINT)
    tol = v.positive("tol", tol)
    max_trials = v.as_int("max_trials", max_trials, minimum=1)
    n_frequencies = v.as_int("n_frequencies", n_frequencies, minimum=1, maximum=MAX_FREQUENCIES)
    divergence_factor = v.positive("divergence_factor", divergence_factor)
    limit = v.positive("max_bytes", max_bytes)
    n, m, p = int(plant.n_samples), int(plant.n_inputs), int(plant.n_outputs)
    need = analysis_bytes(n, m, p, law.input_identity)
    if need > limit:
        raise ILCValueError(
            f"plant_or_model: analyze needs about {need / 2**30:.3g} GiB ({need} bytes) for the "
            f"lifted matrices of N = {n} samples (m = {m}, p = {p}), expected at most max_bytes "
            f"= {limit / 2**30:.3g} GiB ({limit:.0f} bytes); analyse fewer samples (e.g. "
            f"plant.with_samples(N) or a larger dt), or raise max_bytes",
            "plant_or_model",
        )
    check_finite_model(plant, "plant_or_model", "analyze (the lifted error map)")
    r = None if reference is None else v.trajectory("reference", reference, n, p)
    u_0 = None if u0 is None else v.trajectory("u0", u0, n, m)
    try:
        with quiet():
            result = _analyze(
                plant, law, r, u_0, tol, max_trials, samples, n_frequencies, divergence_factor
            )
    except np.linalg.LinAlgError as exc:  # a last resort: the checks above should prevent it
        raise NonFiniteError(
            f"law: expected a trial-to-trial map LAPACK can factor, got {law!r} on {plant!r} "
            f"failing with {exc} (entries too large or ill-conditioned); use a smaller gain",
            "law",
        ) from exc
    if noise_sigma is not None:
        from ilc.noise import noise_covariance  # lazy: ilc.noise imports this module

        result.noise = noise_covariance(plant, law, noise_sigma, r, samples, limit)
    return result


def _analyze(
    plant: LiftedPlant,
    law: LearningLaw,
    reference: Any,
    u0: Any,
    tol: float,
    max_trials: int,
    samples: Any,
    n_frequencies: int,
    divergence_factor: float,
) -> Analysis:
    n, m, p = plant.n_samples, plant.n_inputs, plant.n_outputs
    r = reference
    mk = stop_mask(plant, samples, n, p)
    law.setup(plant, np.zeros((n, p)) if r is None else r)
    g = np.asarray(plant.lifted())
    tu, te = law.lifted_update()
    sel = mk.reshape(-1)
    # the error map must hold every sample the input can change, whatever the stop rule reads
    msel = sel | influence_mask(plant).reshape(-1)
    if law.input_identity:
        kind = "error"
        t = np.eye(int(msel.sum())) - g[msel] @ te[:, msel]
    else:
        kind = "input"
        t = tu - te @ g
    if not np.all(np.isfinite(t)):  # checked before the SVD: LAPACK would print warnings
        raise NonFiniteError(
            f"law: expected a finite trial-to-trial map, got NaN/inf from {law!r} on {plant!r}",
            "law",
        )
    norm = float(sigma_max(t))
    times = (np.flatnonzero(msel) // p) if kind == "error" else np.arange(n * m) // m
    rho = spectral_radius(t, times)
    fixed, predicted, bound, status = None, None, None, None
    if r is not None:
        fixed, predicted, bound, status = _predict(
            plant,
            g,
            tu,
            te,
            t,
            kind,
            sel,
            msel,
            r,
            u0,
            tol,
            max_trials,
            norm,
            rho,
            divergence_factor,
        )
    return Analysis(
        map=t,
        map_kind=kind,
        spectral_radius=rho,
        monotonic_norm=norm,
        converges=rho < 1.0,
        monotonic=norm < 1.0,
        fixed_point_error=fixed,
        predicted_trials=predicted,
        trials_bound=bound,
        predicted_status=status,
        frequency_norm=frequency_norm(plant, law, n_frequencies),
        mask=mk,
    )


def analysis_bytes(n: int, m: int, p: int, input_identity: bool = True) -> int:
    """Estimated peak memory of :func:`analyze` [bytes] for N = ``n`` samples, m inputs, p outputs.

    .. math:: 8 \\, (4 N^2 p m + 4 (N m)^2 + 3 d^2),

    with ``d = N p`` for an error map (``N m`` for an input map): ``G``, ``T_e`` and their
    masked copies (``N p x N m`` each), ``T_u`` and up to three ``N m x N m`` matrices of a
    lifted law's own set-up (:class:`ilc.NormOptimal`), the map with the copies its SVD and
    eigen-solve make; the other arrays are O(N). Measured peaks (``tracemalloc``, m = p = 2,
    N = 200-300) are 0.5-0.8 times the estimate.
    """
    d = n * (p if input_identity else m)
    return 8 * (4 * n * n * p * m + 4 * (n * m) ** 2 + 3 * d * d)


def _predict(
    plant: LiftedPlant,
    g: np.ndarray,
    tu: np.ndarray,
    te: np.ndarray,
    t: np.ndarray,
    kind: str,
    sel: np.ndarray,
    msel: np.ndarray,
    r: np.ndarray,
    u0: np.ndarray | None,
    tol: float,
    max_trials: int,
    norm: float,
    rho: float,
    divergence_factor: float,
) -> tuple[float | None, int | None, int | None, str]:
    n, m = plant.n_samples, plant.n_inputs
    u = np.zeros(n * m) if u0 is None else u0.reshape(-1)
    d = (r - plant.simulate(np.zeros((n, m)))).reshape(-1)  # r - y_free
    predicted, status, big = None, "max_trials", np.inf
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(max_trials):
            e = d - g @ u
            emax = float(np.abs(e[sel]).max())
            if k == 0:
                big = divergence_factor * max(emax, tol)
            if emax < tol:
                predicted, status = k + 1, "converged"
                break
            if not emax <= big:
                status = "diverged"
                break
            u = tu @ u + te @ e
    fixed = None
    if rho < 1.0 or norm < 1.0:  # I - map invertible: the fixed point; monotonic: a bound
        u_s = np.zeros(n * m) if u0 is None else u0.reshape(-1)
        e0 = d - g @ u_s
        if kind == "error":
            f = -g[msel] @ te[:, ~msel] @ d[~msel]
            e_inf = np.linalg.solve(np.eye(t.shape[0]) - t, f)
            dist = float(np.linalg.norm(e0[msel] - e_inf))
            e_inf = e_inf[sel[msel]]
        else:
            u_inf = np.linalg.solve(np.eye(t.shape[0]) - t, te @ d)
            e_inf = (d - g @ u_inf)[sel]
            dist = float(sigma_max(g[sel]) * np.linalg.norm(u_s - u_inf))
        fixed = float(np.abs(e_inf).max())
        if norm >= 1.0:
            return fixed, predicted, None, status
        margin = tol - fixed
        if margin > 0 and dist > 0:
            if not math.isfinite(dist):  # the start is too far (overflows) to bound the trials
                return fixed, predicted, None, status
            ratio = margin / dist
            log_ratio = math.log(ratio) if ratio > 0 else math.log(margin) - math.log(dist)
            stays = dist < margin or norm == 0.0
            k = 0 if stays else math.ceil(log_ratio / math.log(norm))
            return fixed, predicted, k + 1, status
        if margin > 0:
            return fixed, predicted, 1, status
    return fixed, predicted, None, status
