r"""The paper's "PID" baseline: integral-only control of eq. 8, one loop per link.

The paper uses :math:`k_p = k_d = 0` and :math:`k_i = 0.201` (link 1), :math:`0.0878` (link 2),
and states settling times of 114.6 s and 65.5 s with zero steady-state error. It does not say
whether each gain closes a single-input loop on its link's own channel or both close together on
the coupled plant, so both are computed:

- ``"siso"``: :math:`T_i = \frac{k_i G_{ii}/s}{1 + k_i G_{ii}/s}`, :math:`G_{ii}` the channel
  from torque *i* to link *i*;
- ``"mimo"``: :math:`T = (I + G K)^{-1} G K`, :math:`K = \mathrm{diag}(k_1, k_2)/s`, and link
  *i*'s response to a unit step on its own reference (the (i, i) entry of :math:`T`).

Settling is python-control's ``step_info`` (MATLAB ``stepinfo``): the band is a fraction of the
final value, 2 % by default; 5 % is also reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from twolink_pin.paper import constants as paper
from twolink_pin.paper.step_metrics import (
    StepMetrics,
    step_metrics,
    step_problem,
    step_response,
)

FloatArray = NDArray[np.float64]

#: loop structures, by name
LOOPS = ("siso", "mimo")


@dataclass(frozen=True)
class PidResult:
    """Closed-loop step responses of the integral-only controller.

    Attributes:
        t: sample times [s], shape ``(N,)``.
        y: loop name -> link outputs [rad], shape ``(N, 2)`` (column *i*: link *i*'s response to
            a unit step on its own reference).
        metrics: ``(loop, band)`` -> per-link :class:`StepMetrics`.
        gains: integral gains ``(k_i1, k_i2)`` [N m/(rad s)].
        stable: loop name -> whether every closed-loop pole is in the open left half plane.
    """

    t: FloatArray
    y: dict[str, FloatArray]
    metrics: dict[tuple[str, float], tuple[StepMetrics, StepMetrics]]
    gains: tuple[float, float]
    stable: dict[str, bool]


def _integral_loop(
    a: FloatArray, b: FloatArray, c: FloatArray, k: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""State space of the plant under :math:`u = K \int (r - y)\,dt`, from ``r`` to ``y``.

    .. math::

        \begin{bmatrix}\dot x \\ \dot z\end{bmatrix} =
        \begin{bmatrix} A & B K \\ -C & 0 \end{bmatrix}
        \begin{bmatrix} x \\ z \end{bmatrix} +
        \begin{bmatrix} 0 \\ I \end{bmatrix} r, \qquad y = [C \;\; 0]\,[x; z]
    """
    n, p = a.shape[0], c.shape[0]
    a_cl = np.block([[a, b @ k], [-c, np.zeros((p, p))]])
    b_cl = np.vstack([np.zeros((n, p)), np.eye(p)])
    c_cl = np.hstack([c, np.zeros((p, p))])
    return a_cl, b_cl, c_cl


def integral_control(
    a: FloatArray | None = None,
    b: FloatArray | None = None,
    c: FloatArray | None = None,
    ki: tuple[float, float] | None = None,
    bands: tuple[float, ...] = (0.02, 0.05),
    t_final: float = 400.0,
    dt: float = 0.01,
) -> PidResult:
    """Unit-step responses of the integral loops on ``(a, b, c)`` (eq. 8 by default).

    Args:
        a: state matrix, shape ``(n, n)``; eq. 8's ``A`` if ``None``.
        b: input matrix, shape ``(n, 2)``.
        c: output matrix, shape ``(2, n)``.
        ki: integral gains per link [N m/(rad s)]; the paper's if ``None``.
        bands: settling bands to report [-].
        t_final: simulated horizon [s].
        dt: sample time of the simulated responses [s].

    Returns:
        The :class:`PidResult`.
    """
    a, b, c, t = step_problem(a, b, c, t_final, dt)
    if ki is None:
        ki = (paper.PID_GAINS[0][1], paper.PID_GAINS[1][1])
    loops = {
        "siso": [_integral_loop(a, b[:, [i]], c[[i], :], np.array([[ki[i]]])) for i in range(2)],
        "mimo": [_integral_loop(a, b, c, np.diag(ki))],
    }
    y: dict[str, FloatArray] = {}
    y_final: dict[str, FloatArray] = {}
    stable: dict[str, bool] = {}
    for name, systems in loops.items():
        ys, finals, ok = [], [], True
        for i in range(2):
            a_cl, b_cl, c_cl = systems[i if name == "siso" else 0]
            j = 0 if name == "siso" else i
            ys.append(step_response(a_cl, b_cl[:, [j]], c_cl[[j], :], t)[:, 0, 0])
            finals.append(float((c_cl[[j], :] @ np.linalg.solve(-a_cl, b_cl[:, [j]]))[0, 0]))
            ok = ok and bool(np.all(np.linalg.eigvals(a_cl).real < 0))
        y[name], y_final[name], stable[name] = np.stack(ys, axis=1), np.array(finals), ok
    metrics = {
        (loop, band): (
            step_metrics(t, y[loop][:, 0], float(y_final[loop][0]), band),
            step_metrics(t, y[loop][:, 1], float(y_final[loop][1]), band),
        )
        for loop in LOOPS
        for band in bands
    }
    return PidResult(t, y, metrics, (float(ki[0]), float(ki[1])), stable)
