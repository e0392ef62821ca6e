"""Input amplitude and rate limits of a trial: :class:`InputLimits` and :func:`input_limits`.

An input trajectory ``u`` ``(N, m)`` satisfies the limits when, for every sample j and input i,

.. math::

    u_{\\min,i} \\le u_{j,i} \\le u_{\\max,i}, \\qquad
    |u_{j+1,i} - u_{j,i}| \\le \\Delta u_{\\max,i},

``Delta u_max`` in input units per sample (a rate ``dudt_max`` [input units/s] is
``dudt_max * dt``). Infinite entries mean no limit. :meth:`InputLimits.project` maps a
trajectory onto the set by one forward pass (exactly feasible in floating point), used to remove
a QP solver's tiny violations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ilc.exceptions import ILCValueError, NonFiniteError, ShapeError


def _per_input(name: str, value: Any, m: int, default: float) -> np.ndarray:
    """A scalar or ``(m,)`` limit as a float ``(m,)`` array (``+-inf`` allowed, NaN not)."""
    if value is None:
        return np.full(m, default)
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ILCValueError(
            f"{name}: expected a number or an ({m},) array, got {type(value).__name__}", name
        ) from exc
    if np.isnan(arr).any():
        raise NonFiniteError(f"{name}: expected numbers or +-inf, got NaN", name)
    if arr.ndim == 0:
        return np.full(m, float(arr))
    if arr.shape != (m,):
        raise ShapeError(
            f"{name}: expected a scalar or shape ({m},) (n_inputs,), got {arr.shape}", name
        )
    return arr


@dataclass(frozen=True)
class InputLimits:
    """Checked limits, one entry per input.

    Attributes:
        u_min: lower amplitude limits ``(m,)`` [input units] (``-inf``: none).
        u_max: upper amplitude limits ``(m,)`` (``+inf``: none).
        du_max: rate limits ``(m,)`` [input units per sample] (``+inf``: none).
    """

    u_min: np.ndarray
    u_max: np.ndarray
    du_max: np.ndarray

    @property
    def box_inputs(self) -> np.ndarray:
        """Indices of the inputs with a finite amplitude limit."""
        return np.flatnonzero(np.isfinite(self.u_min) | np.isfinite(self.u_max))

    @property
    def rate_inputs(self) -> np.ndarray:
        """Indices of the inputs with a finite rate limit."""
        return np.flatnonzero(np.isfinite(self.du_max))

    @property
    def any(self) -> bool:
        """Whether any limit is finite."""
        return bool(self.box_inputs.size or self.rate_inputs.size)

    def violation(self, u: np.ndarray) -> float:
        """Largest violation of the limits by ``u`` ``(N, m)`` [input units] (0 when within)."""
        worst = float(np.max(np.maximum(self.u_min - u, u - self.u_max), initial=0.0))
        if u.shape[0] > 1:
            rate = np.abs(np.diff(u, axis=0)) - self.du_max
            worst = max(worst, float(np.max(rate, initial=0.0)))
        return max(worst, 0.0)

    def project(self, u: np.ndarray) -> np.ndarray:
        """A trajectory within the limits, equal to ``u`` where ``u`` is within them.

        One forward pass: ``u'_0 = clip(u_0)``, then ``u'_j`` is ``u_j`` clipped to
        ``[max(u_min, u'_{j-1} - du_max), min(u_max, u'_{j-1} + du_max)]``, a non-empty interval
        (``u'_{j-1}`` is within the amplitude limits). Meant for violations at rounding level:
        a larger one propagates along a stretch where the rate limit is active.
        """
        out = np.clip(np.asarray(u, dtype=float), self.u_min, self.u_max)
        rate = self.rate_inputs
        if rate.size == 0 or out.shape[0] < 2:
            return out
        lo_b, hi_b, d = self.u_min[rate], self.u_max[rate], self.du_max[rate]
        col = out[:, rate]
        for j in range(1, col.shape[0]):
            lo = np.maximum(lo_b, col[j - 1] - d)
            hi = np.minimum(hi_b, col[j - 1] + d)
            col[j] = np.minimum(np.maximum(col[j], lo), hi)
        out[:, rate] = col
        return out

    def __repr__(self) -> str:
        return (
            f"InputLimits(u_min={self.u_min.tolist()}, u_max={self.u_max.tolist()}, "
            f"du_max={self.du_max.tolist()})"
        )


def input_limits(u_min: Any, u_max: Any, du_max: Any, m: int) -> InputLimits:
    """Check the limits of an ``m``-input trajectory.

    Args:
        u_min: lower amplitude limit, scalar or ``(m,)`` [input units]; None or ``-inf``: none.
        u_max: upper amplitude limit, scalar or ``(m,)``; None or ``+inf``: none.
        du_max: largest ``|u_{j+1} - u_j|``, scalar or ``(m,)`` [input units per sample], > 0;
            None or ``inf``: none.
        m: input count.

    Raises:
        ShapeError: a limit neither scalar nor ``(m,)``.
        NonFiniteError: a NaN limit.
        ILCValueError: ``u_min > u_max`` somewhere, a ``du_max`` <= 0, or ``u_min = +inf``
            / ``u_max = -inf``.
    """
    lo = _per_input("u_min", u_min, m, -np.inf)
    hi = _per_input("u_max", u_max, m, np.inf)
    rate = _per_input("du_max", du_max, m, np.inf)
    if np.any(lo == np.inf):
        raise ILCValueError(f"u_min: expected finite values or -inf, got {lo.tolist()}", "u_min")
    if np.any(hi == -np.inf):
        raise ILCValueError(f"u_max: expected finite values or +inf, got {hi.tolist()}", "u_max")
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        i = int(bad[0])
        raise ILCValueError(
            f"u_min: expected u_min <= u_max for every input, got u_min[{i}] = {lo[i]:g} > "
            f"u_max[{i}] = {hi[i]:g}",
            "u_min",
        )
    if np.any(rate <= 0.0):  # 0 would freeze the input: LawSpec(du_max=0.0) refuses it too
        raise ILCValueError(f"du_max: expected values > 0, got {rate.tolist()}", "du_max")
    return InputLimits(lo, hi, rate)
