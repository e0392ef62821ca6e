"""Linear models for model-based laws: resolution against a plant, and O(N) lifted products.

A model-based law (norm-optimal, gradient, model inverse) needs a linear model of the plant;
it may differ from the plant. :func:`resolve_model` picks it (the plant itself when no model is
given and the plant is linear), and the functions below apply the model's lifted matrix ``G``
and its transpose without forming ``G`` (forward simulation from ``z_0 = 0``, and the adjoint
recursion ``lambda_j = A_d^T lambda_{j+1} + C^T v_{j+1}``), O(N n^2) time, O(N n) memory.
"""

from __future__ import annotations

from typing import Protocol, TypeGuard, runtime_checkable

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ILCValueError, ModelRequiredError, NonFiniteError, ShapeError
from ilc.plant import LiftedPlant, Plant, as_plant


class LinearModel(LiftedPlant, Protocol):
    """What a model-based law needs of its model: an :class:`ilc.LinearPlant` or a duck type.

    The discrete matrices ``Ad`` ``(n, n)``, ``Bd`` ``(n, m)``, ``C`` ``(p, n)``, ``D``
    ``(p, m)``, the :class:`ilc.Plant` members, ``lifted()`` and ``with_samples(N)``;
    ``markov_parameters()`` and ``frequency_response(w)`` are used when present.
    """

    Ad: np.ndarray
    Bd: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def with_samples(self, N: int) -> LinearModel:
        """The same model over a horizon of ``N`` samples."""
        ...


@runtime_checkable
class FrequencyModel(Protocol):
    """A model with a frequency response ``P(e^{j w})`` ``(len(w), p, m)``."""

    def frequency_response(self, w: np.ndarray) -> np.ndarray:
        """``P(e^{j w})`` at the frequencies ``w`` [rad/sample]."""
        ...


def is_linear_model(obj: object) -> TypeGuard[LinearModel]:
    """Whether ``obj`` has the discrete matrices ``Ad``, ``Bd``, ``C``, ``D`` of a linear model."""
    return all(hasattr(obj, name) for name in ("Ad", "Bd", "C", "D", "n_samples", "dt"))


def model_argument(model: object) -> LinearModel | None:
    """A law's ``model=`` argument checked at construction: None or a linear model.

    Raises:
        ModelRequiredError: ``model`` is neither None nor a linear model.
    """
    if model is None:
        return None
    if not is_linear_model(model):
        raise ModelRequiredError(
            f"model: expected a LinearPlant (Ad, Bd, C, D) or None, got {type(model).__name__}",
            "model",
        )
    return model


def resolve_model(model: LinearModel | None, plant: Plant, law: str) -> LinearModel:
    """The linear model a model-based law uses on ``plant``.

    Args:
        model: a :class:`ilc.LinearPlant` (or duck-typed equivalent), or None for the plant.
        plant: the plant the law runs on.
        law: the law's name, for messages.

    Returns:
        The model, over the plant's horizon.

    Raises:
        ModelRequiredError: no model and the plant is not linear.
        ShapeError: the model's input/output counts differ from the plant's.
        ILCValueError: the model's sample time differs from the plant's.
    """
    if model is None:
        if not is_linear_model(plant):
            raise ModelRequiredError(
                f"model: {law} needs a linear model; expected model=LinearPlant(...) because the "
                f"plant {type(plant).__name__} is not linear, got None",
                "model",
            )
        model = plant
    elif not is_linear_model(model):
        raise ModelRequiredError(
            f"model: expected a LinearPlant (Ad, Bd, C, D), got {type(model).__name__}", "model"
        )
    as_plant("model", model)
    if (model.n_inputs, model.n_outputs) != (plant.n_inputs, plant.n_outputs):
        raise ShapeError(
            f"model: expected (n_inputs, n_outputs) = ({plant.n_inputs}, {plant.n_outputs}) "
            f"as the plant, got ({model.n_inputs}, {model.n_outputs})",
            "model",
        )
    if not np.isclose(float(model.dt), float(plant.dt)):
        raise ILCValueError(f"model: expected dt = {plant.dt} [s], got {model.dt}", "model")
    if model.n_samples != plant.n_samples:
        model = model.with_samples(plant.n_samples)
    return model


def quiet() -> np.errstate:
    """NumPy's floating-point state for the numeric work of laws, runner and analysis.

    Overflow and invalid values are checked explicitly (:func:`check_finite_model`, or the
    runner's divergence test), so NumPy's RuntimeWarnings would only repeat them.
    """
    return np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore")


def check_finite_model(model: LiftedPlant, argument: str, use: str) -> None:
    """Raise :class:`NonFiniteError` unless the lifted matrix ``G`` of ``model`` is usable.

    ``G`` is built from the Markov parameters ``D, C B_d, C A_d B_d, ...``: with an unstable
    ``A_d`` they overflow over a long horizon, or grow so large that ``G^T G`` does (the
    products, SVDs and factorisations of the lifted laws and :func:`ilc.analyze` would then give
    NaN, raise raw LAPACK errors, or print LAPACK warnings). Checked before any of those.

    Args:
        model: a linear model with ``markov_parameters()`` (or only ``lifted()``).
        argument: the argument that gave the model, for the message (``"model"``, ``"plant"``).
        use: what needs ``G``, for the message.
    """
    with quiet():
        if hasattr(model, "markov_parameters"):
            mk = np.asarray(model.markov_parameters(), dtype=float)
        else:
            mk = np.asarray(model.lifted(), dtype=float)
    size = max(int(model.n_samples) * max(int(model.n_inputs), int(model.n_outputs)), 1)
    hint = (
        "use a shorter horizon (N), a smaller dt, or a stabilised model (e.g. closed loop with "
        "feedback)"
    )
    finite = np.isfinite(mk).reshape(mk.shape[0], -1).all(axis=1)
    if not finite.all():
        k = int(np.argmin(finite))
        where = f"Markov parameter {k}" if mk.ndim == 3 else f"lifted row {k}"
        raise NonFiniteError(
            f"{argument}: expected a finite lifted model for {use}, got {model!r} whose {where} "
            f"overflows to NaN/inf over N = {model.n_samples} samples; {hint}",
            argument,
        )
    peak = float(np.abs(mk).max()) if mk.size else 0.0
    if peak > 0.0 and not np.isfinite(peak * peak * size):
        raise NonFiniteError(
            f"{argument}: expected a lifted model whose G^T G is finite for {use}, got {model!r} "
            f"with entries up to {peak:.3g} over N = {model.n_samples} samples; {hint}",
            argument,
        )


def apply_lifted(model: LinearModel, u: np.ndarray) -> np.ndarray:
    """``G u`` as a trajectory ``(N, p)`` for ``u`` ``(N, m)`` (zero initial state)."""
    ad, bd, c, d = model.Ad, model.Bd, model.C, model.D
    n = u.shape[0]
    bu = u @ bd.T
    z = np.zeros(ad.shape[0])
    x = np.empty((n, ad.shape[0]))
    for j in range(n):
        x[j] = z
        z = ad @ z + bu[j]
    return np.asarray(x @ c.T + u @ d.T)


def apply_lifted_adjoint(model: LinearModel, w: np.ndarray) -> np.ndarray:
    """``G^T w`` as a trajectory ``(N, m)`` for ``w`` ``(N, p)``."""
    ad, bd, c, d = model.Ad, model.Bd, model.C, model.D
    n = w.shape[0]
    cw = w @ c  # (N, n)
    lam = np.zeros(ad.shape[0])
    out = np.empty((n, bd.shape[1]))
    adt = ad.T
    for j in range(n - 1, -1, -1):
        out[j] = bd.T @ lam
        lam = adt @ lam + cw[j]
    return np.asarray(out + w @ d)


def binary_scale(x: np.ndarray, axes: tuple[int, ...] | None = None) -> np.ndarray:
    """Powers of two bringing the entries of ``x`` (over ``axes``) near 1, where they are extreme.

    1 while the largest magnitude lies in ``[2^-500, 2^500]`` (the usual case: results are then
    bit-identical to unscaled ones); else ``2^(e - 1)``, ``e`` the largest entry's exponent, so
    that LAPACK sees entries of order 1 (no overflow of squares, no non-convergence near 1e308).
    Dividing by a power of two is exact, and a zero or non-finite peak gives 1.
    """
    peak = np.abs(x).max(axis=axes, keepdims=axes is not None) if x.size else np.zeros(())
    _, exp = np.frexp(np.where(np.isfinite(peak) & (peak > 0), peak, 1.0))
    extreme = (peak > 2.0**500) | ((peak < 2.0**-500) & (peak > 0))
    return np.where(extreme & np.isfinite(peak), np.ldexp(1.0, exp - 1), 1.0)


def sigma_max(x: np.ndarray) -> np.ndarray:
    """Largest singular value of a matrix, or of each matrix of a stack ``(k, r, c)``, scaled
    (:func:`binary_scale`) so that finite entries near the float range give a finite result or
    inf, never a LAPACK error. An empty matrix has 0."""
    if x.size == 0:
        return np.zeros(x.shape[:-2])
    scale = binary_scale(x, axes=(-2, -1))
    with quiet():
        s = np.linalg.svd(x / scale, compute_uv=False)[..., 0]
        return np.asarray(s * scale[..., 0, 0])


def hinf_norm(model: FrequencyModel, n_frequencies: int = 4096) -> float:
    """``sup_w sigma_max(P(e^{jw}))`` on a grid refined around its peak: an upper bound (up to
    the grid) of the lifted norm of a causal LTI model, and its limit for long horizons.

    inf when the model has a pole on the grid of the unit circle (e.g. an integrator at w = 0).
    """
    w = np.linspace(0.0, np.pi, n_frequencies)
    for _ in range(3):
        pz = model.frequency_response(w)
        if not np.all(np.isfinite(pz)):
            return float("inf")
        s = sigma_max(pz)
        i = int(np.argmax(s))
        step = w[1] - w[0]
        w = np.linspace(max(w[i] - step, 0.0), min(w[i] + step, np.pi), 64)
    return float(s.max())


def _norm(x: np.ndarray) -> float:
    """2-norm of ``x`` scaled by its largest entry: no overflow of the squares (to ~1e308)."""
    peak = float(np.abs(x).max()) if x.size else 0.0
    if peak == 0.0 or not np.isfinite(peak):
        return peak
    return peak * float(np.linalg.norm(x / peak))


def lifted_norm(
    model: LinearModel, iterations: int = 200, seed: int = 0, rtol: float = 1e-4
) -> float:
    """Induced 2-norm of the model's lifted ``G`` by power iteration on ``G^T G`` (O(N) memory).

    For horizons over 1000 samples on a model with ``frequency_response``, the
    :func:`hinf_norm` upper bound is returned instead (power iteration converges slowly there,
    the top singular values of a long Toeplitz matrix being close together).

    Args:
        model: a linear model.
        iterations: power iterations.
        seed: seed of the random start vector.
        rtol: stop when the estimate of ``||G||_2^2`` changes by less than this, relatively.

    Returns:
        ``||G||_2`` (a lower estimate converging from below).
    """
    if model.n_samples > 1000 and isinstance(model, FrequencyModel):
        bound = hinf_norm(model)
        if np.isfinite(bound):  # else a pole on the unit circle: the power iteration below
            return bound
    rng = np.random.default_rng(v.as_seed("seed", seed))
    x = rng.standard_normal((model.n_samples, model.n_inputs))
    x /= np.linalg.norm(x)
    est = 0.0
    for _ in range(iterations):
        y = apply_lifted_adjoint(model, apply_lifted(model, x))
        ny = _norm(y)
        if ny == 0.0:
            return 0.0
        if abs(ny - est) <= rtol * ny:
            est = ny
            break
        est, x = ny, y / ny
    return float(np.sqrt(est))


def spectral_radius(t: np.ndarray, times: np.ndarray | None = None) -> float:
    """Spectral radius of a trial-to-trial map; exact for block lower-triangular (causal) maps.

    A causal map (no entry from a later sample to an earlier one) has the eigenvalues of its
    diagonal (same-sample) blocks; computing them per block avoids the large errors that
    ``eigvals`` makes on such strongly non-normal matrices (an N-fold near-Jordan structure).

    Args:
        t: square map.
        times: sample index of every row/column (ascending); None for a general eigen-solve.

    Returns:
        ``max |eig(t)|``.
    """
    if t.size == 0:
        return 0.0
    unit = float(binary_scale(t))  # 1 unless the entries are extreme: no LAPACK overflow
    if times is not None:
        later = times[:, None] < times[None, :]
        scale = max(1.0, float(np.abs(t).max()))
        if not later.any() or float(np.abs(t[later]).max()) <= 1e-13 * scale:
            rho = 0.0
            for j in np.unique(times):
                idx = np.flatnonzero(times == j)
                block = t[np.ix_(idx, idx)] / unit
                rho = max(rho, unit * float(np.abs(np.linalg.eigvals(block)).max()))
            return rho
    return unit * float(np.abs(np.linalg.eigvals(t / unit)).max())
