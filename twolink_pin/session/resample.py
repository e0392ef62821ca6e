"""Checking a measured trial and putting it on the ILC grid ``t_k = k dt``, ``k = 0..N-1``.

:func:`validate_trial` refuses logs that cannot be right, each with its own
:class:`~twolink_pin.exceptions.TrialLogError` naming the column and the sample (0-based):
missing or extra joints, NaN or inf, time that does not increase, a gap of more than
``max_gap`` sample periods, and a jump of ``|q|`` by more than pi between consecutive samples
(angles in degrees, or wrapped). :func:`align_trial` also refuses a log too short for the grid,
then resamples:

- **Start.** Grid sample ``k`` is log time ``t0 + k dt``. By default ``t0`` is the log's first
  timestamp, so times are relative to the first sample and any offset (a ROS clock, a log that
  starts at ``-0.004 s``) drops out. Pass ``t0`` to start the grid later in the log (a log with
  a pre-roll); the log must then start no later than ``t0`` (within half a sample period).
- **Coverage.** The log must reach ``t0 + (N-1) dt``, within half its median sample period
  (the last grid point may then be extrapolated by at most that much); samples after the grid
  are ignored.
- **On-grid logs** (``t[k] = t0 + k dt`` to ``1e-6 dt`` for ``k < N``) are taken as they are,
  bit for bit. Other logs (another rate, jitter, dropped samples) are interpolated on their raw
  times: a cubic spline by default (``method="pchip"`` for a shape-preserving one, or
  ``"linear"``).
- **Velocity.** The log's ``v`` when it has one (interpolated like ``q``); otherwise the
  derivative of a local cubic least-squares fit to the ``velocity_points`` raw samples nearest
  each grid time (a Savitzky-Golay derivative on the raw, possibly uneven, timestamps; see
  :func:`smooth_derivative`).
- **Torque.** The log's ``tau`` interpolated like ``q``, or ``None``.
- **Tool.** A tool sensor's readings (``x:<frame>``, ...: :mod:`~twolink_pin.session.tool_log`)
  checked like ``q`` and interpolated from their own times, or ``None``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline, PchipInterpolator

from twolink_pin._validation import as_scalar, as_vector
from twolink_pin.exceptions import InputError, TrialLogError
from twolink_pin.session.measured import MeasuredTrial
from twolink_pin.session.tool_log import align_tool, validate_tool

FloatArray = NDArray[np.float64]

__all__ = ["AlignedTrial", "align_trial", "smooth_derivative", "validate_trial"]

#: fewest samples a log may have (the velocity fit and the spline need a few)
MIN_SAMPLES = 4
Method = Literal["cubic", "pchip", "linear"]


@dataclass(frozen=True, eq=False)
class AlignedTrial:
    """A measured trial on the ILC grid.

    Attributes:
        t: grid times ``k dt`` [s], shape ``(N,)``.
        q: joint angles [rad], shape ``(N, n)``.
        v: joint velocities [rad/s], shape ``(N, n)``.
        tau: applied joint torques [N m], shape ``(N, n)``, or ``None`` (not logged).
        joint_names: the joints, the columns' order.
        t0: the log time of grid sample 0 [s].
        resampled: false when the log was on the grid and its samples were taken as they are.
        v_from_log: true when ``v`` comes from the log, false when it is a smoothed derivative.
        tool: a tool sensor's readings on the grid [m], shape ``(N, 3)``, or ``None``.
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    tau: FloatArray | None
    joint_names: tuple[str, ...]
    t0: float
    resampled: bool
    v_from_log: bool
    tool: FloatArray | None = None


def _where(trial: MeasuredTrial) -> str:
    return f"{trial.source}: " if trial.source else ""


def _signals(trial: MeasuredTrial) -> list[tuple[str, FloatArray]]:
    out = [("q", trial.q)]
    out += [(k, a) for k, a in (("v", trial.v), ("tau", trial.tau)) if a is not None]
    return out


def validate_trial(
    trial: MeasuredTrial,
    joint_names: Sequence[str] | None = None,
    *,
    max_gap: float = 5.0,
    q_limits: tuple[ArrayLike, ArrayLike] | None = None,
) -> MeasuredTrial:
    """Check a measured trial's joints and values.

    Args:
        trial: the log.
        joint_names: the robot's joints; ``None`` accepts the log's.
        max_gap: the largest step between consecutive timestamps, in median sample periods
            (a 3-sample dropout is a step of 4).
        q_limits: ``(lower, upper)`` joint angles [rad], each ``(n,)`` in ``joint_names``
            order (e.g. the URDF's limits, widened by a tolerance); ``None`` checks none.

    Returns:
        The trial, its columns in ``joint_names`` order.

    Raises:
        TrialLogError: missing or extra joints (listed); a non-finite value (column and
            sample); time that does not increase (sample); a gap longer than ``max_gap``
            periods (samples and times); a jump of ``|q|`` by more than pi (column and samples);
            an angle outside ``q_limits`` (column and sample).
    """
    if not isinstance(trial, MeasuredTrial):
        raise InputError(f"trial: expected a MeasuredTrial, got {type(trial).__name__}", "trial")
    max_gap = as_scalar("max_gap", max_gap, low=1.0, strict=True)
    if joint_names is not None:
        trial = trial.reordered(joint_names)
    where, t = _where(trial), trial.t
    for kind, arr in [("t", t[:, None]), *_signals(trial)]:
        bad = ~np.isfinite(arr)
        if bad.any():
            k, j = (int(i) for i in np.argwhere(bad)[0])
            column = "t" if kind == "t" else f"{kind}:{trial.joint_names[j]}"
            raise TrialLogError(
                f"{where}{column}: non-finite value {arr[k, j]} at sample {k}",
                "trial",
                column=column,
                sample=k,
            )
    validate_tool(trial, where)
    if q_limits is not None:
        _check_limits(trial, q_limits)
    if t.size < 2:
        return trial
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise TrialLogError(
            f"{where}t: time does not increase at sample {k} (t={t[k]:.9g} s after "
            f"t={t[k - 1]:.9g} s at sample {k - 1})",
            "trial",
            column="t",
            sample=k,
        )
    period = float(np.median(steps))
    if (steps > max_gap * period).any():
        k = int(np.argmax(steps > max_gap * period)) + 1
        raise TrialLogError(
            f"{where}t: a gap of {steps[k - 1]:.6g} s between samples {k - 1} and {k} "
            f"(t={t[k - 1]:.9g} to {t[k]:.9g} s), more than max_gap={max_gap:g} sample periods "
            f"of {period:.6g} s: samples were lost",
            "trial",
            column="t",
            sample=k,
        )
    jumps = np.abs(np.diff(trial.q, axis=0)) > np.pi
    if jumps.any():
        k, j = (int(i) for i in np.argwhere(jumps)[0])
        column = f"q:{trial.joint_names[j]}"
        raise TrialLogError(
            f"{where}{column}: jumps by {trial.q[k + 1, j] - trial.q[k, j]:.6g} rad between "
            f"samples {k} and {k + 1} (t={t[k + 1]:.9g} s), more than pi: are the angles in "
            "degrees, or wrapped to [-pi, pi)? expected radians, continuous",
            "trial",
            column=column,
            sample=k + 1,
        )
    return trial


def _check_limits(trial: MeasuredTrial, q_limits: tuple[ArrayLike, ArrayLike]) -> None:
    lower, upper = (as_vector(f"q_limits[{i}]", b, trial.n_joints) for i, b in enumerate(q_limits))
    outside = (trial.q < lower) | (trial.q > upper)
    if outside.any():
        k, j = (int(i) for i in np.argwhere(outside)[0])
        column = f"q:{trial.joint_names[j]}"
        raise TrialLogError(
            f"{_where(trial)}{column}: {trial.q[k, j]:.6g} rad at sample {k} is outside the "
            f"joint's limits [{lower[j]:.6g}, {upper[j]:.6g}] rad: are the angles in degrees? "
            "expected radians",
            "trial",
            column=column,
            sample=k,
        )


def smooth_derivative(
    t: FloatArray, y: FloatArray, t_eval: FloatArray, *, points: int = 11, degree: int = 3
) -> FloatArray:
    r"""The derivative of local polynomial least-squares fits, on uneven timestamps.

    For each ``t_eval[i]``, a polynomial of ``degree`` is fitted to the ``points`` samples
    nearest to it (a window centred on the nearest sample, shifted inwards at the ends), and
    its slope at ``t_eval[i]`` is returned:

    .. math::
        \hat y'(\tau) = c_1, \quad
        c = \arg\min_c \sum_{m \in W(\tau)} \Big(y_m - \sum_{d=0}^{D} c_d (t_m - \tau)^d\Big)^2

    On an even grid with the window centred this is the Savitzky-Golay derivative.

    Args:
        t: sample times [s], shape ``(K,)``, increasing.
        y: samples, shape ``(K, n)``.
        t_eval: where to evaluate [s], shape ``(M,)``.
        points: samples in each fit (capped at ``K``); at least ``degree + 1``.
        degree: polynomial degree.

    Returns:
        The derivative, shape ``(M, n)`` [units of ``y`` per s].
    """
    k_total = t.shape[0]
    m = min(int(points), k_total)
    if m < degree + 1:
        raise InputError(f"points: expected at least degree + 1 = {degree + 1}, got {m}", "points")
    right = np.clip(np.searchsorted(t, t_eval), 1, k_total - 1)
    nearest = np.where(t_eval - t[right - 1] <= t[right] - t_eval, right - 1, right)
    start = np.clip(nearest - m // 2, 0, k_total - m)
    window = start[:, None] + np.arange(m)  # (M, m)
    s = t[window] - t_eval[:, None]
    scale = np.maximum(np.abs(s).max(axis=1), np.finfo(float).tiny)
    design = (s / scale[:, None])[..., None] ** np.arange(degree + 1)  # (M, m, D+1)
    slope_row = np.linalg.pinv(design)[:, 1, :]  # (M, m): weights giving c_1
    return np.einsum("im,imj->ij", slope_row, y[window]) / scale[:, None]


def _interpolate(t: FloatArray, y: FloatArray, te: FloatArray, method: Method) -> FloatArray:
    if method == "cubic":
        return np.asarray(CubicSpline(t, y, axis=0)(te), dtype=np.float64)
    if method == "pchip":
        return np.asarray(PchipInterpolator(t, y, axis=0)(te), dtype=np.float64)
    return np.stack([np.interp(te, t, col) for col in y.T], axis=1)


#: what a time column 1000x, 10^6x or 10^9x too large per second looks like
_UNITS = ((1e9, "nanoseconds"), (1e6, "microseconds"), (1e3, "milliseconds"))


def _check_time_unit(where: str, step: float, span: float, dt: float, need: float) -> None:
    """Refuse a log whose median step and span are both ~1000x (or more) the session's: its
    time column is in milliseconds (microseconds, nanoseconds), not seconds."""
    ratio = step / dt
    if ratio < 300.0 or span < 300.0 * need:
        return
    factor, unit = next((f, u) for f, u in _UNITS if ratio >= 0.3 * f)
    raise TrialLogError(
        f"{where}t: the log's time step is {step:.6g} (median), {ratio:.3g}x the session's "
        f"dt={dt:g} s, and it spans {span:.6g}: the time column looks like {unit}, not seconds; "
        f"divide it by {factor:g}",
        "trial",
        column="t",
    )


def align_trial(
    trial: MeasuredTrial,
    dt: float,
    N: int,
    joint_names: Sequence[str] | None = None,
    *,
    t0: float | None = None,
    method: Method = "cubic",
    max_gap: float = 5.0,
    q_limits: tuple[ArrayLike, ArrayLike] | None = None,
    velocity_points: int = 11,
) -> AlignedTrial:
    """Validate a measured trial and put it on the grid ``t_k = t0 + k dt``, ``k = 0..N-1``.

    Args:
        trial: the log.
        dt: the ILC sample time [s].
        N: the number of grid samples.
        joint_names: the robot's joints, the output columns' order; ``None`` keeps the log's.
        t0: the log time of grid sample 0 [s]; ``None`` takes the log's first timestamp.
        method: interpolation on the raw times: ``"cubic"`` spline, ``"pchip"`` or ``"linear"``.
        max_gap: the largest timestamp step accepted, in median sample periods.
        q_limits: ``(lower, upper)`` joint angles [rad] the log must stay within, or ``None``.
        velocity_points: samples in each local fit when ``v`` is derived from ``q``.

    Returns:
        The trial on the grid (see :class:`AlignedTrial`).

    Raises:
        TrialLogError: as :func:`validate_trial`; also a log that starts after ``t0`` or ends
            before ``t0 + (N-1) dt`` (the message gives both durations), has fewer than 4
            samples, or whose time step and span are both 1000x or more the grid's (a time
            column in milliseconds or microseconds: the message names the unit).
        InputError: ``dt``, ``N``, ``t0`` or ``method`` out of range.
    """
    dt = as_scalar("dt", dt, low=0.0, strict=True)
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or N < 1:
        raise InputError(f"N: expected a positive integer, got {N!r}", "N")
    if method not in ("cubic", "pchip", "linear"):
        raise InputError(f"method: expected 'cubic', 'pchip' or 'linear', got {method!r}", "method")
    trial = validate_trial(trial, joint_names, max_gap=max_gap, q_limits=q_limits)
    where, t, n_samples = _where(trial), trial.t, trial.n_samples
    need = (int(N) - 1) * dt
    if n_samples < MIN_SAMPLES:
        raise TrialLogError(
            f"{where}t: the log is too short: it has {n_samples} samples, at least "
            f"{MIN_SAMPLES} are needed (the grid needs {need:.6g} s)",
            "trial",
            column="t",
            sample=max(n_samples - 1, 0),
        )
    step = float(np.median(np.diff(t)))
    _check_time_unit(where, step, float(t[-1] - t[0]), dt, need)
    slack = 0.5 * step
    start = float(t[0]) if t0 is None else as_scalar("t0", t0)
    if t[0] > start + slack:
        raise TrialLogError(
            f"{where}t: the log starts at t={t[0]:.9g} s, after the grid's start t0={start:.9g} s",
            "trial",
            column="t",
            sample=0,
        )
    if t[-1] < start + need - slack:
        raise TrialLogError(
            f"{where}t: the log is too short for the grid: it covers {t[-1] - start:.6g} s from "
            f"t0={start:.9g} s (samples 0..{n_samples - 1}), the grid needs {need:.6g} s "
            f"(N={int(N)} samples at dt={dt:g} s)",
            "trial",
            column="t",
            sample=n_samples - 1,
        )
    grid = np.arange(int(N), dtype=np.float64) * dt
    te = start + grid
    on_grid = n_samples >= N and bool(np.all(np.abs(t[: int(N)] - te) <= 1e-6 * dt))

    def resample(arr: FloatArray) -> FloatArray:
        if on_grid:
            return np.array(arr[: int(N)], dtype=np.float64)
        return _interpolate(t, arr, te, method)

    q = resample(trial.q)
    if trial.v is not None:
        v = resample(trial.v)
    else:
        v = smooth_derivative(t, trial.q, te, points=velocity_points)
    tau = None if trial.tau is None else resample(trial.tau)
    tool = align_tool(trial, te, where, lambda ts, y, at: _interpolate(ts, y, at, method))
    return AlignedTrial(grid, q, v, tau, trial.joint_names, start, not on_grid,
                        trial.v is not None, tool)  # fmt: skip
