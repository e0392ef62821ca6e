r"""Step-response characteristics, under the definitions a reader of the paper may have in mind.

The paper quotes settling times and steady-state errors without saying how they were measured.
The definitions tried here:

- ``"final"``: python-control's ``step_info`` and today's MATLAB ``stepinfo``: settled once
  :math:`|y(t) - y_\infty| < b\,|y_\infty - y_0|` for good.
- ``"peak_error"``: older MATLAB ``stepinfo`` / ``lsiminfo``: settled once
  :math:`|y(t) - y_\infty| < b \max_t |y(t) - y_\infty|` for good.
- ``"setpoint"``: settled once :math:`|y(t) - y_\infty| < b\,|r|` for good, :math:`r` the unit
  reference (an absolute band of :math:`b` rad around the final value).

The steady-state error of a unit step is :math:`|r - y_\infty|` with :math:`r = 1`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin.exceptions import InputError

FloatArray = NDArray[np.float64]
Normalisation = Literal["final", "peak_error", "setpoint"]

#: every settling-band normalisation :func:`settling_time` knows
NORMALISATIONS: tuple[Normalisation, ...] = ("final", "peak_error", "setpoint")


def step_problem(
    a: ArrayLike | None, b: ArrayLike | None, c: ArrayLike | None, t_final: float, dt: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The state space and time grid of a step experiment; eq. 8's matrices for any left None.

    Args:
        a: state matrix, shape ``(n, n)``; eq. 8's ``A`` if ``None``.
        b: input matrix, shape ``(n, m)``; eq. 8's ``B`` if ``None``.
        c: output matrix, shape ``(p, n)``; eq. 8's ``C`` if ``None``.
        t_final: horizon [s] (> 0).
        dt: sample time [s] (> 0, at most ``t_final``).

    Returns:
        ``(a, b, c, t)``: float matrices and the grid ``0, dt, ..., t_final`` [s] (rounded to
        12 decimals so that ``t`` holds the exact decimal times).

    Raises:
        InputError: a matrix of the wrong shape or with non-finite entries, or a non-positive
            or non-finite ``t_final`` / ``dt``, or ``dt > t_final``.
    """
    from twolink_pin._validation import as_matrix, as_scalar
    from twolink_pin.paper import constants as paper

    a = as_matrix("a", paper.A if a is None else a, (None, None))
    n = a.shape[0]
    a = as_matrix("a", a, (n, n))
    b = as_matrix("b", paper.B if b is None else b, (n, None))
    c = as_matrix("c", paper.C if c is None else c, (None, n))
    t_final = as_scalar("t_final", t_final, low=0.0, strict=True, error=InputError)
    dt = as_scalar("dt", dt, low=0.0, strict=True, error=InputError)
    if dt > t_final:
        raise InputError(f"dt: expected a value <= t_final = {t_final:g}, got {dt:g}", "dt")
    t = np.round(np.arange(round(t_final / dt) + 1) * dt, 12)
    return a, b, c, t


def step_response(a: FloatArray, b: FloatArray, c: FloatArray, t: FloatArray) -> FloatArray:
    r"""Exact unit-step responses of :math:`\dot x = A x + B u`, :math:`y = C x`, :math:`x(0) = 0`.

    With :math:`A = V \Lambda V^{-1}`,

    .. math::

        y(t) = C V \,\mathrm{diag}\!\left(\frac{e^{\lambda_j t} - 1}{\lambda_j}\right) V^{-1} B,

    evaluated on all of ``t`` at once (python-control's ``step_response`` steps through the grid
    in Python and is ~50 times slower on the long grids used here).

    Args:
        a: state matrix, shape ``(n, n)``, diagonalizable.
        b: input matrix, shape ``(n, m)``.
        c: output matrix, shape ``(p, n)``.
        t: sample times [s], shape ``(N,)``.

    Returns:
        Outputs, shape ``(N, p, m)``: ``[k, i, j]`` is output *i* at ``t[k]`` for a unit step on
        input *j*.

    Raises:
        InputError: if ``a`` is too close to defective for the eigenvector formula.
    """
    lam, v = np.linalg.eig(a)
    if np.linalg.cond(v) > 1e10:
        raise InputError("a: expected a diagonalizable state matrix, got a near-defective one", "a")
    w = np.linalg.solve(v, b.astype(complex))
    lt = np.outer(t, lam)
    small = np.abs(lam) < 1e-12
    phi = np.where(small, t[:, None] + 0j, np.expm1(lt) / np.where(small, 1.0, lam))
    y = np.einsum("pn,kn,nm->kpm", c @ v, phi, w)
    return np.ascontiguousarray(y.real)


def settling_time(
    t: FloatArray,
    y: FloatArray,
    y_final: float,
    band: float = 0.02,
    relative_to: Normalisation = "final",
    reference: float = 1.0,
) -> float:
    """The first time after which ``y`` stays within the band around ``y_final``.

    Args:
        t: sample times [s], shape ``(N,)``, increasing.
        y: response at ``t``, shape ``(N,)``.
        y_final: steady-state value of the response.
        band: half-width of the band as a fraction of the normalisation [-], e.g. 0.02.
        relative_to: ``"final"``, ``"peak_error"`` or ``"setpoint"`` (see the module docstring).
        reference: the step's set-point, used by ``"setpoint"``.

    Returns:
        The settling time [s]; ``inf`` if ``y`` is still outside the band at ``t[-1]``.

    Raises:
        InputError: on a band outside (0, 1), an unknown ``relative_to`` or mismatched shapes.
    """
    if not 0.0 < band < 1.0:
        raise InputError(f"band: expected a fraction in (0, 1), got {band!r}", "band")
    if t.shape != y.shape or t.ndim != 1:
        raise InputError(f"y: expected the shape of t {t.shape}, got {y.shape}", "y")
    err = np.abs(y - y_final)
    if relative_to == "final":
        scale = abs(y_final - y[0])
    elif relative_to == "peak_error":
        scale = float(err.max())
    elif relative_to == "setpoint":
        scale = abs(reference)
    else:
        raise InputError(
            f"relative_to: expected one of {NORMALISATIONS}, got {relative_to!r}", "relative_to"
        )
    outside = np.nonzero(err >= band * scale)[0]
    if outside.size == 0:
        return float(t[0])
    last = int(outside[-1]) + 1
    return float(t[last]) if last < t.size else float("inf")


@dataclass(frozen=True)
class StepMetrics:
    """Characteristics of one step response.

    Attributes:
        settling_time_s: settling time [s] (python-control ``step_info``, band ``band``).
        band: settling band as a fraction of :math:`|y_\\infty|` [-].
        overshoot_pct: peak above the final value, in percent of it [%].
        steady_state_value: final value :math:`y_\\infty` (DC gain times the step) [rad].
        steady_state_error: :math:`|r - y_\\infty|` for the unit set-point ``r = 1`` [-].
        peak: largest :math:`|y|` [rad].
        peak_time_s: time of the peak [s].
        rise_time_s: 10 % to 90 % rise time [s].
    """

    settling_time_s: float
    band: float
    overshoot_pct: float
    steady_state_value: float
    steady_state_error: float
    peak: float
    peak_time_s: float
    rise_time_s: float

    def as_dict(self) -> dict[str, float]:
        """The fields as a plain ``dict`` (for JSON)."""
        return asdict(self)


def step_metrics(
    t: FloatArray, y: FloatArray, y_final: float, band: float = 0.02, reference: float = 1.0
) -> StepMetrics:
    """Characteristics of a step response by python-control's ``step_info``.

    Args:
        t: sample times [s], shape ``(N,)``.
        y: response, shape ``(N,)``.
        y_final: steady-state value (the DC gain for a unit step).
        band: settling band as a fraction of :math:`|y_\\infty|` [-].
        reference: the set-point the steady-state error is measured against.

    Returns:
        The :class:`StepMetrics`.
    """
    import control as ct

    if not 0.0 < band < 1.0:
        raise InputError(f"band: expected a fraction in (0, 1), got {band!r}", "band")
    info = ct.step_info(y, t, yfinal=y_final, SettlingTimeThreshold=band)
    return StepMetrics(
        settling_time_s=float(info["SettlingTime"]),
        band=band,
        overshoot_pct=float(info["Overshoot"]),
        steady_state_value=float(y_final),
        steady_state_error=float(abs(reference - y_final)),
        peak=float(info["Peak"]),
        peak_time_s=float(info["PeakTime"]),
        rise_time_s=float(info["RiseTime"]),
    )
