r"""A known actuator lag and transport delay in the LTV model of a trial (an option of
:func:`~twolink_pin.learning.ltv.linearize_trial` and of the model-based law).

The simulation's actuator (:class:`~twolink_pin.sim.effects.Effects`) applies the command
:math:`c` of ``delay`` samples before, through a first-order lag
:math:`\dot\tau_a = (c - \tau_a) / T_a`. A model that knows them extends the arm's state.

Lag: the lagged joints' torques :math:`\tau_L` join the continuous state
:math:`x = (q, v, \tau_L)`, before RK4 discretisation (the simulation integrates the lag in its
RK4 state too):

.. math::
    A^c = \begin{bmatrix} A_{arm} & B_{arm} E_L \\ 0 & -T_L^{-1} \end{bmatrix}, \qquad
    B^c = \begin{bmatrix} B_{arm} (I - E_L E_L^\top) \\ T_L^{-1} E_L^\top \end{bmatrix},

with :math:`E_L` the columns of the lagged joints; PD feedback acts on :math:`(q, v)` only.

Delay: after discretisation, :math:`d` buffer blocks :math:`z_i = c_{k-i}` join the state;
the arm gets :math:`z_d`, the sampled command :math:`c_k = D_k (u_k - K x_k)` enters
:math:`z_1` (:math:`D_k` zero on torques clipped at a limit), and the buffer shifts:

.. math::
    x_{k+1} = A_k x_k + B_k z_{d,k}, \quad z_{1,k+1} = D_k (u_k - K x_k), \quad
    z_{i,k+1} = z_{i-1,k}.

Before the trial the simulation's buffer and lag hold the torque that holds the arm at rest at
its start, which does not depend on the trial's input: the model's zero initial deviations are
exact.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin.exceptions import InputError

FloatArray = NDArray[np.float64]


def lag_constants(lag: ArrayLike | None, nv: int) -> FloatArray | None:
    """``lag`` as ``(nv,)`` time constants [s] (>= 0), or ``None`` when no joint lags."""
    if lag is None:
        return None
    t = np.asarray(lag, dtype=float)
    t = np.full(nv, float(t)) if t.ndim == 0 else t
    if t.shape != (nv,) or not np.all(np.isfinite(t)) or np.any(t < 0):
        raise InputError(
            f"lag: expected a scalar or ({nv},) of time constants >= 0 [s], got {lag!r}", "lag"
        )
    return t if np.any(t > 0) else None


def check_delay(delay: object) -> int:
    """``delay`` as an integer >= 0 [samples], or an :class:`InputError` naming it."""
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
        raise InputError(f"delay: expected an integer >= 0 [samples], got {delay!r}", "delay")
    return int(delay)


def add_lag(a: FloatArray, b: FloatArray, lag: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The continuous ``(A^c, B^c)`` with the lagged joints' torques in the state.

    Args:
        a: the arm's ``(N, 2 nv, 2 nv)`` continuous state matrices.
        b: its ``(N, 2 nv, nv)`` input matrices.
        lag: ``(nv,)`` time constants [s]; 0: that joint's torque is the command.

    Returns:
        ``(N, 2 nv + nl, 2 nv + nl)`` and ``(N, 2 nv + nl, nv)``, ``nl`` the lagged joints.
    """
    n, nx, nv = b.shape
    lagged = np.nonzero(lag > 0)[0]
    nl = lagged.size
    a_out = np.zeros((n, nx + nl, nx + nl))
    b_out = np.zeros((n, nx + nl, nv))
    a_out[:, :nx, :nx] = a
    a_out[:, :nx, nx:] = b[:, :, lagged]
    rows = nx + np.arange(nl)
    a_out[:, rows, rows] = -1.0 / lag[lagged]
    b_out[:, :nx] = b
    b_out[:, :nx, lagged] = 0.0
    b_out[:, rows, lagged] = 1.0 / lag[lagged]
    return a_out, b_out


def add_delay(
    ad: FloatArray,
    bd: FloatArray,
    feedback: FloatArray,
    delay: int,
    unsaturated: NDArray[np.bool_] | None,
) -> tuple[FloatArray, FloatArray]:
    """The discrete ``(A_k, B_k)`` with ``delay`` command-buffer blocks in the state.

    Args:
        ad: ``(N, nx, nx)`` discrete state matrices (arm and lag; no feedback closed yet).
        bd: ``(N, nx, nv)`` discrete input matrices from the applied command.
        feedback: ``(nv, nx)`` sampled feedback :math:`K` (zeros without feedback).
        delay: :math:`d \\ge 1` [samples].
        unsaturated: ``(N, nv)`` mask of commands not clipped at a limit, or ``None``.

    Returns:
        ``(N, nx + d nv, nx + d nv)`` and ``(N, nx + d nv, nv)``.
    """
    n, nx, nv = bd.shape
    size = nx + delay * nv
    a_out = np.zeros((n, size, size))
    b_out = np.zeros((n, size, nv))
    a_out[:, :nx, :nx] = ad
    a_out[:, :nx, size - nv :] = bd
    gate = np.ones((n, nv)) if unsaturated is None else unsaturated.astype(float)
    a_out[:, nx : nx + nv, :nx] = -gate[:, :, None] * feedback[None]
    idx = np.arange(nv)
    b_out[:, nx + idx, idx] = gate
    for i in range(1, delay):  # z_{i+1} <- z_i
        rows = nx + i * nv + idx
        a_out[:, rows, rows - nv] = 1.0
    return a_out, b_out
