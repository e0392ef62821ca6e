"""Gain selection for P-, D- and PD-type laws: :func:`pick_gain`.

For a gain ``K = gamma K_0`` (direction ``K_0``, scalar ``gamma``) the error map on the
influenceable samples is affine in gamma, ``T(gamma) = I - gamma X``, so its induced 2-norm is
convex in gamma and ``||T(gamma)|| < 1`` needs ``|gamma| < 2 / ||X||``. :func:`pick_gain`
minimises the norm over gamma in that interval (bounded Brent search, on the side where a
small step already lowers the norm below ``||T(0)|| = 1``; by convexity no other side can) for
each candidate direction (``"identity"``: ``K_0 = I``; ``"decoupled"``: ``K_0`` the inverse of
the first nonzero Markov parameter the law sees, which makes the diagonal blocks of ``T``
equal), and for PD laws over the ratio ``tau = k_d / k_p`` [s] on a grid. It returns the best
law when its norm is below 1 and raises :class:`ilc.NoMonotonicGainError` (or reports
``monotonic=False``) when no gain of that structure is monotonic on the model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ilc import _validate as v
from ilc.analysis import MAX_BYTES, analysis_bytes
from ilc.exceptions import ILCValueError, ModelRequiredError, NoMonotonicGainError
from ilc.model import check_finite_model, quiet, sigma_max
from ilc.pd import DERIVATIVES, DType, PDType, PType
from ilc.plant import LiftedPlant, as_plant, influence_mask

KINDS = ("P", "D", "PD")
STRUCTURES = ("auto", "identity", "decoupled")


class MarkovModel(LiftedPlant, Protocol):
    """What :func:`pick_gain` needs of its model: ``lifted()`` and ``markov_parameters()``."""

    def markov_parameters(self, count: int | None = None) -> np.ndarray:
        """Markov parameters ``(count, p, m)``: ``D, C B_d, C A_d B_d, ...``."""
        ...


@dataclass
class GainChoice:
    """The gain :func:`pick_gain` found.

    Attributes:
        law: the tuned law (not set up): a :class:`ilc.PType` for ``kind="P"``, a
            :class:`ilc.DType` for ``"D"``, a :class:`ilc.PDType` for ``"PD"``.
        kp: proportional gain ``(m, p)``.
        kd: derivative gain ``(m, p)``.
        monotonic_norm: ``||T||_2`` of the error map on the model.
        monotonic: ``monotonic_norm < 1``.
        structure: ``"identity"`` or ``"decoupled"``.
    """

    law: PDType
    kp: np.ndarray
    kd: np.ndarray
    monotonic_norm: float
    monotonic: bool
    structure: str


def _map_part(
    model: MarkovModel,
    kp: np.ndarray,
    kd: np.ndarray,
    sel: np.ndarray,
    g: np.ndarray,
    lead: int,
    derivative: str,
    mask: np.ndarray,
) -> np.ndarray:
    law = PDType(kp, kd, derivative=derivative, lead=lead)
    law.setup(model, np.zeros((model.n_samples, model.n_outputs)), mask)
    _, te = law.lifted_update()
    return np.asarray(g[sel] @ te[:, sel])


@quiet()
def pick_gain(
    model: MarkovModel,
    kind: str = "D",
    lead: int = 1,
    derivative: str = "backward",
    structure: str = "auto",
    taus: Any = None,
    strict: bool = True,
) -> GainChoice:
    """Pick a P/D/PD gain that makes the law monotonically convergent on ``model``.

    Args:
        model: a linear plant with ``lifted()`` and ``markov_parameters()``
            (:class:`ilc.LinearPlant`).
        kind: ``"P"``, ``"D"`` or ``"PD"``.
        lead: the law's lead [samples].
        derivative: the law's difference scheme.
        structure: ``"identity"``, ``"decoupled"`` or ``"auto"`` (both, keep the better).
        taus: PD ratios ``k_d / k_p`` [s] to try (default ``dt * [0.1, 0.3, 1, 3, 10]``).
        strict: raise when no monotonic gain exists; else return the best with
            ``monotonic=False``.

    Returns:
        The :class:`GainChoice` with the smallest error-map norm.

    Raises:
        NoMonotonicGainError: (strict) the smallest norm found is >= 1.
        ModelRequiredError: ``model`` has no ``lifted()`` or ``markov_parameters()`` (not linear).
        NonFiniteError: its lifted matrix overflows.
        ILCValueError: ``model`` not an :class:`ilc.Plant`, or needing more than 2 GiB
            (:data:`ilc.analysis.MAX_BYTES`, as :func:`ilc.analyze` estimates it); bad kind,
            lead, derivative, structure, taus or strict.
    """
    as_plant("model", model)
    missing = [name for name in ("lifted", "markov_parameters") if not hasattr(model, name)]
    if missing:
        raise ModelRequiredError(
            f"model: expected a linear plant with lifted() and markov_parameters() "
            f"(an ilc.LinearPlant, e.g. a linearization), got {type(model).__name__} without "
            f"{' and '.join(name + '()' for name in missing)}",
            "model",
        )
    kind = v.as_choice("kind", kind, KINDS)
    structure = v.as_choice("structure", structure, STRUCTURES)
    lead = v.as_int("lead", lead, minimum=0)
    derivative = v.as_choice("derivative", derivative, DERIVATIVES)
    strict = v.as_flag("strict", strict)
    if taus is not None:
        taus = v.finite_array("taus", taus, ndim=1)
        if taus.size == 0:
            raise ILCValueError("taus: expected at least one ratio k_d / k_p [s], got none", "taus")
    need = analysis_bytes(int(model.n_samples), int(model.n_inputs), int(model.n_outputs))
    if need > MAX_BYTES:
        raise ILCValueError(
            f"model: pick_gain needs about {need / 2**30:.3g} GiB for the lifted error maps of "
            f"N = {model.n_samples} samples, expected at most {MAX_BYTES / 2**30:.3g} GiB; tune "
            f"on fewer samples (model.with_samples(N)) or a larger dt",
            "model",
        )
    check_finite_model(model, "model", "pick_gain (the lifted error map)")
    m, p, dt = model.n_inputs, model.n_outputs, float(model.dt)
    mask = influence_mask(model)
    sel = mask.reshape(-1)
    g = np.asarray(model.lifted())
    structures = ["identity", "decoupled"] if structure == "auto" else [structure]
    if m != p and "identity" in structures:
        structures.remove("identity")
        if not structures:
            structures = ["decoupled"]
    ratios = (
        [0.0]
        if kind == "P"
        else [np.inf]
        if kind == "D"
        else (list(dt * np.array([0.1, 0.3, 1.0, 3.0, 10.0])) if taus is None else list(taus))
    )
    best: tuple[float, np.ndarray, np.ndarray, str] | None = None
    for st in structures:
        k0 = np.eye(p) if st == "identity" else _decoupling(model, lead, kind)
        for tau in ratios:
            kp0, kd0 = (np.zeros_like(k0), k0) if tau == np.inf else (k0, tau * k0)
            x = _map_part(model, kp0, kd0, sel, g, lead, derivative, mask)
            eye = np.eye(x.shape[0])
            xn = float(sigma_max(x))
            if xn == 0.0:
                continue

            def f(gam: float, x: np.ndarray = x, eye: np.ndarray = eye) -> float:
                return float(sigma_max(eye - gam * x))

            for sign in (1.0, -1.0):
                # convex with f(0) = 1: if a small step does not decrease f, no larger one will
                eps = sign * 1e-4 * 2.0 / xn
                f_eps = f(eps)
                if best is None or f_eps < best[0]:
                    best = (f_eps, eps * kp0, eps * kd0, st)
                if f_eps >= 1.0:
                    continue
                import scipy.optimize  # lazy: keeps `import ilc` cheap

                lo, hi = sorted((eps, sign * 2.0 / xn))
                res = scipy.optimize.minimize_scalar(
                    f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-5 / xn}
                )
                val = float(res.fun)
                if val < best[0]:
                    best = (val, float(res.x) * kp0, float(res.x) * kd0, st)
    if best is None:
        raise NoMonotonicGainError(f"model: no input influences the outputs ({kind}-type)")
    norm, kp, kd, st = best
    law = _law(kind, kp, kd, derivative, lead)
    if norm >= 1.0 and strict:
        raise NoMonotonicGainError(
            f"{kind}-type (lead={lead}, derivative={derivative!r}, structure={structure!r}): "
            f"no monotonic gain on this model; the smallest error-map norm is {norm:.6g} >= 1",
            best_gain=(kp, kd),
            best_norm=norm,
        )
    return GainChoice(law, kp, kd, norm, norm < 1.0, st)


def _law(kind: str, kp: np.ndarray, kd: np.ndarray, derivative: str, lead: int) -> PDType:
    """The law of ``kind``: a :class:`PType`, :class:`DType` or :class:`PDType`."""
    if kind == "P":
        return PType(kp, lead=lead)
    if kind == "D":
        return DType(kd, derivative=derivative, lead=lead)
    return PDType(kp, kd, derivative=derivative, lead=lead)


def _decoupling(model: MarkovModel, lead: int, kind: str) -> np.ndarray:
    """Inverse of the first nonzero Markov parameter reached with this lead (scaled for D)."""
    mk = model.markov_parameters(min(model.n_samples, lead + 2 + 1))
    k = min(max(lead, 1), mk.shape[0] - 1)
    first = mk[k]
    if not np.any(first):
        nz = [i for i in range(1, mk.shape[0]) if np.any(mk[i])]
        first = mk[nz[0]] if nz else np.eye(*first.shape)
    inv = np.linalg.pinv(first)
    return inv * (float(model.dt) if kind == "D" else 1.0)
