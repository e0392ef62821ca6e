r"""The open-loop unit-step response of the paper's eq. 8.

The paper: "The linearized robot system is a stable system with high overshoot and setting time
which is equal to 35.1s and steady state error which is equal to 83% for link 1, and a setting
time which is equal to 28s and steady state error which is equal to 32% for link 2" ("setting"
sic). It does not say which input is
stepped, nor how settling is measured, so two step experiments are run:

- ``"diagonal"``: a unit step on torque *i*, read on link *i* (the (i, i) panel of MATLAB's
  ``step(sys)``; the channel the paper's per-link PID loops close);
- ``"both"``: a unit step on both torques at once, read on each link.

and the settling time is measured under every band / normalisation of
:mod:`~twolink_pin.paper.step_metrics` (:func:`settling_hypotheses`). The steady-state
error is :math:`|1 - y_\infty|`, :math:`y_\infty = (-C A^{-1} B\,u)_i`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from twolink_pin.paper import constants as paper
from twolink_pin.paper.step_metrics import (
    NORMALISATIONS,
    StepMetrics,
    settling_time,
    step_metrics,
    step_problem,
    step_response,
)

FloatArray = NDArray[np.float64]

#: the two step experiments, by name
CHANNELS = ("diagonal", "both")
#: settling bands tried [-]
BANDS = (0.02, 0.05)


@dataclass(frozen=True)
class OpenLoopResult:
    """Open-loop step responses of a two-input, two-output plant and their characteristics.

    Attributes:
        t: sample times [s], shape ``(N,)``.
        y: channel name -> outputs [rad], shape ``(N, 2)`` (column *i* is link *i*).
        y_final: channel name -> steady-state outputs [rad], shape ``(2,)``.
        metrics: channel name -> per-link :class:`StepMetrics` at the default band.
        dc_gain: :math:`-C A^{-1} B` [rad/(N m)], shape ``(2, 2)``.
        poles: eigenvalues of ``A`` [1/s].
    """

    t: FloatArray
    y: dict[str, FloatArray]
    y_final: dict[str, FloatArray]
    metrics: dict[str, tuple[StepMetrics, StepMetrics]]
    dc_gain: FloatArray
    poles: NDArray[np.complex128] = field(repr=False)


def open_loop(
    a: FloatArray | None = None,
    b: FloatArray | None = None,
    c: FloatArray | None = None,
    band: float = 0.02,
    t_final: float = 200.0,
    dt: float = 0.01,
) -> OpenLoopResult:
    """Unit-step responses of ``(a, b, c)`` (eq. 8 by default) on each torque and on both.

    Args:
        a: state matrix, shape ``(n, n)``; eq. 8's ``A`` if ``None``.
        b: input matrix, shape ``(n, 2)``.
        c: output matrix, shape ``(2, n)``.
        band: settling band of the reported :class:`StepMetrics` [-].
        t_final: simulated horizon [s]; long enough for the slowest mode to settle.
        dt: sample time of the simulated response [s] (the settling-time resolution).

    Returns:
        The :class:`OpenLoopResult`.
    """
    a, b, c, t = step_problem(a, b, c, t_final, dt)
    out = step_response(a, b, c, t)  # (N, n_out, n_in)
    dc = np.asarray(c @ np.linalg.solve(-a, b))
    y = {"diagonal": np.stack([out[:, 0, 0], out[:, 1, 1]], axis=1), "both": out.sum(axis=2)}
    y_final = {"diagonal": np.diag(dc).copy(), "both": dc.sum(axis=1)}
    metrics = {
        ch: (
            step_metrics(t, y[ch][:, 0], float(y_final[ch][0]), band),
            step_metrics(t, y[ch][:, 1], float(y_final[ch][1]), band),
        )
        for ch in CHANNELS
    }
    poles = np.asarray(np.linalg.eigvals(a), dtype=complex)
    return OpenLoopResult(t, y, y_final, metrics, dc, poles)


def settling_hypotheses(
    result: OpenLoopResult,
    target: tuple[float, float] = paper.OPEN_LOOP_SETTLING_TIME_S,
    tolerance: float = 0.5,
) -> list[dict[str, Any]]:
    """Settling times of both links under every channel, band and normalisation tried.

    Args:
        result: the open-loop responses.
        target: the paper's settling times (link 1, link 2) [s].
        tolerance: how close a value must be to count as reproducing the paper's [s].

    Returns:
        One row per definition: ``channel``, ``band``, ``relative_to``, ``link1_s``,
        ``link2_s``, ``link1_matches``, ``link2_matches`` (within ``tolerance``).
    """
    rows: list[dict[str, Any]] = []
    for ch in CHANNELS:
        for band in BANDS:
            for norm in NORMALISATIONS:
                ts = [
                    settling_time(
                        result.t, result.y[ch][:, i], float(result.y_final[ch][i]), band, norm
                    )
                    for i in range(2)
                ]
                rows.append(
                    {
                        "channel": ch,
                        "band": band,
                        "relative_to": norm,
                        "link1_s": ts[0],
                        "link2_s": ts[1],
                        "link1_matches": abs(ts[0] - target[0]) <= tolerance,
                        "link2_matches": abs(ts[1] - target[1]) <= tolerance,
                    }
                )
    return rows


def paper_bands(
    result: OpenLoopResult,
    target: tuple[float, float] = paper.OPEN_LOOP_SETTLING_TIME_S,
    channel: str = "diagonal",
    bands: FloatArray | None = None,
) -> dict[str, dict[str, float]]:
    """Per link, the settling band (relative to the final value) that comes closest to the paper.

    Args:
        result: the open-loop responses.
        target: the paper's settling times (link 1, link 2) [s].
        channel: the step experiment, ``"diagonal"`` or ``"both"``.
        bands: bands to scan [-]; 0.5 % to 20 % in steps of 0.1 % by default.

    Returns:
        ``{"link1": {"band": b, "settling_time_s": t, "other_link_s": t2}, "link2": ...}``: the
        band of the scan whose settling time is nearest the paper's, that time, and the other
        link's settling time at the same band.
    """
    grid = np.round(np.arange(0.005, 0.2001, 0.001), 6) if bands is None else np.asarray(bands)
    times = np.array(
        [
            [
                settling_time(
                    result.t, result.y[channel][:, i], float(result.y_final[channel][i]), b
                )
                for b in grid
            ]
            for i in range(2)
        ]
    )
    out: dict[str, dict[str, float]] = {}
    for i, link in enumerate(("link1", "link2")):
        k = int(np.argmin(np.abs(times[i] - target[i])))
        out[link] = {
            "band": float(grid[k]),
            "settling_time_s": float(times[i, k]),
            "other_link_s": float(times[1 - i, k]),
        }
    return out
