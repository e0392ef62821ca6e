r"""From recorded signals to the points where the torque equation is written.

The torque equation :math:`\tau = Y(q, \dot q, \ddot q)\,\pi` needs accelerations, which
differentiating noisy positions twice amplifies (at 1 kHz, 1e-4 rad of noise on ``q`` gives
about 250 rad/s^2 of noise on a second difference). So both sides are low-passed with the
same zero-phase filter :math:`F` (a 4th-order Butterworth run forwards and backwards:
no delay, magnitude :math:`|H|^2`) before the regressor is formed:

.. math::

    F[\tau] \approx Y(F[q], \tfrac{d}{dt} F[q], \tfrac{d^2}{dt^2} F[q])\,\pi,

exact for the linear terms and, for the nonlinear ones, to the motion's content near the
cutoff. Derivatives of the filtered positions are central differences, written at the point
the torque belongs to: with a **held** torque (``tau[k]`` over :math:`[t_k, t_{k+1})`), the
interval's midpoint :math:`t_k + \Delta t/2`,

.. math::

    q_{k+\frac12} = \tfrac12(q_k + q_{k+1}), \quad
    \dot q_{k+\frac12} = \frac{q_{k+1} - q_k}{\Delta t}, \quad
    \ddot q_{k+\frac12} = \frac{q_{k+2} - q_{k+1} - q_k + q_{k-1}}{2 \Delta t^2},

all second-order accurate, since the equation holds at every instant of the interval; with a
**sampled** torque, the sample itself. Given velocities replace the first differences (and
their differences the accelerations); given accelerations are used as they are. The filter's
start-up and end transients are cut (``EDGE_PERIODS`` cutoff periods at each end), and the
band-limited result is decimated to about four samples per cutoff period (``decimation``),
which keeps its information while cutting the regressor evaluations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, sosfiltfilt

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError
from twolink_pin.identification.trials import TrialData

#: Butterworth order of the zero-phase low-pass (run twice: order 8 in magnitude)
FILTER_ORDER = 4

#: default cutoff [Hz]: this, or a tenth of the sample rate if that is lower (see the module doc)
DEFAULT_CUTOFF = 3.0

#: cutoff periods cut at each end of a filtered trial (the filter's start-up and end
#: transients: after a kink in the torque at t = 0 they decay below 1e-6 of it in about 4)
EDGE_PERIODS = 4.0


@dataclass(frozen=True)
class Samples:
    """Points of one trial where the torque equation is written (all ``(n, nv)``).

    Attributes:
        q: positions [rad].
        v: velocities [rad/s].
        a: accelerations [rad/s^2].
        tau: filtered applied torques [N m].
    """

    q: FloatArray
    v: FloatArray
    a: FloatArray
    tau: FloatArray


def default_cutoff(dt: float) -> float:
    """The default cutoff [Hz] for sample time ``dt`` [s]: ``min(3, 0.1 / dt)``."""
    return min(DEFAULT_CUTOFF, 0.1 / dt)


def default_decimation(cutoff: float | None, dt: float) -> int:
    """About four samples per cutoff period: ``max(1, floor(1 / (4 cutoff dt)))``; 1 unfiltered."""
    if cutoff is None:
        return 1
    return max(1, math.floor(1.0 / (4.0 * cutoff * dt)))


def correlation_lag(cutoff: float | None, dt: float, decimation: int) -> int:
    """Lags over which filtered residuals stay correlated: two cutoff periods (>= 2 points);
    4 points unfiltered (the difference stencils' span)."""
    if cutoff is None:
        return 4
    return max(2, math.ceil(2.0 / (cutoff * dt * decimation)))


def check_cutoff(cutoff: float | None, trial: TrialData) -> int:
    """Samples to cut at each end of ``trial`` filtered at ``cutoff`` [Hz] (0 unfiltered).

    Raises:
        InputError: a cutoff at or above Nyquist, or a trial too short for it.
    """
    if cutoff is None:
        return 0
    nyquist = 0.5 / trial.dt
    if not 0.0 < cutoff < nyquist:
        raise InputError(
            f"cutoff: expected a frequency in (0, {nyquist:g}) Hz (below Nyquist for dt = "
            f"{trial.dt:g} s), got {cutoff:g}",
            "cutoff",
        )
    edge = math.ceil(EDGE_PERIODS / (cutoff * trial.dt))
    if trial.q.shape[0] < 2 * edge + 8:
        raise InputError(
            f"trials: a trial of {trial.q.shape[0]} samples is too short to filter at "
            f"{cutoff:g} Hz (needs at least {2 * edge + 8}); record longer or raise cutoff",
            "trials",
        )
    return edge


def prepare(trial: TrialData, cutoff: float | None, decimation: int) -> Samples:
    """Filter, differentiate, trim and decimate one trial.

    Args:
        trial: the recorded signals.
        cutoff: low-pass cutoff [Hz], below the Nyquist frequency ``0.5 / dt``; ``None`` for
            no filter (exact data).
        decimation: keep every ``decimation``-th point, >= 1.

    Returns:
        The :class:`Samples`.

    Raises:
        InputError: a cutoff at or above Nyquist, or a trial too short to filter.
    """
    dt = trial.dt
    q, tau, v, a = trial.q, trial.tau, trial.v, trial.a
    edge = check_cutoff(cutoff, trial)
    if cutoff is not None:
        sos = butter(FILTER_ORDER, cutoff, fs=1.0 / dt, output="sos")
        q, tau = sosfiltfilt(sos, q, axis=0), sosfiltfilt(sos, tau, axis=0)
        v = None if v is None else sosfiltfilt(sos, v, axis=0)
        a = None if a is None else sosfiltfilt(sos, a, axis=0)
    q_pt, v_pt, a_pt, tau_pt = _held(q, tau, v, dt) if trial.held else _sampled(q, tau, v, a, dt)
    stop = q_pt.shape[0] - edge
    sel = slice(edge, max(stop, edge), decimation)
    return Samples(q=q_pt[sel], v=v_pt[sel], a=a_pt[sel], tau=tau_pt[sel])


def _held(
    q: FloatArray, tau: FloatArray, v: FloatArray | None, dt: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Midpoints of intervals 1 .. N-2 (the 4-point acceleration needs both neighbours)."""
    q_mid = 0.5 * (q[1:] + q[:-1])
    if v is None:
        v_mid = np.diff(q, axis=0) / dt
        a_mid = (q[3:] - q[2:-1] - q[1:-2] + q[:-3]) / (2.0 * dt * dt)
    else:
        v_mid = 0.5 * (v[1:] + v[:-1])
        a_mid = (np.diff(v, axis=0) / dt)[1:-1]
    inner = slice(1, q_mid.shape[0] - 1)
    return q_mid[inner], v_mid[inner], a_mid, tau[inner]


def _sampled(
    q: FloatArray, tau: FloatArray, v: FloatArray | None, a: FloatArray | None, dt: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Samples 1 .. N-1 (central differences need both neighbours)."""
    inner = slice(1, q.shape[0] - 1)
    v_pt = (q[2:] - q[:-2]) / (2.0 * dt) if v is None else v[inner]
    if a is not None:
        a_pt = a[inner]
    elif v is not None:
        a_pt = (v[2:] - v[:-2]) / (2.0 * dt)
    else:
        a_pt = (q[2:] - 2.0 * q[1:-1] + q[:-2]) / (dt * dt)
    return q[inner], v_pt, a_pt, tau[inner]
