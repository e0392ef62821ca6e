r"""The closed-loop LTV model of a trial in one compiled pass (numba): what
:func:`~twolink_pin.learning.ltv.linearize_trial` computes, for models the compiled rollout
takes (:func:`twolink_pin.sim._kernels.packed_model.pack_model`).

Per sample: the derivatives of the forward dynamics
(:func:`twolink_pin.sim._kernels.aba_derivatives_numba.derivatives`, saturated torques' columns
dropped, a continuous-time feedback closed there), RK4's map of the frozen linear system over
the sample, and a sampled feedback closed after it:

.. math::
    \Phi_h = I + hA\,Z_1, \quad \Gamma_h = h\,Z_1 B, \qquad
    Z_1 = I + \tfrac{hA}{2}\Big(I + \tfrac{hA}{3}\big(I + \tfrac{hA}{4}\big)\Big),

the series of :func:`~twolink_pin.learning.ltv.discretize_rk4` in Horner form, each product
with :math:`A = [0\; I;\; X\; Y]` costing half a dense one (its top block row is a copy) and
made by :func:`~twolink_pin.sim._kernels.spatial_numba.matmul` (BLAS, loops for the smallest). No
Python runs per sample and no ``(N, nx, nx)`` temporaries are made besides the result.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from twolink_pin.sim._kernels.aba_derivatives_numba import derivatives, make_work
from twolink_pin.sim._kernels.numba_flags import REPRODUCIBLE
from twolink_pin.sim._kernels.spatial_numba import matmul


@njit(**REPRODUCIBLE)
def _a_times(xy: Any, z: Any, c: float, out: Any) -> None:  # pragma: no cover - compiled
    """``out = I + c A z`` for ``A = [0 I; X Y]``, ``xy = [X | Y]``."""
    nv = xy.shape[0]
    nx = 2 * nv
    matmul(xy, z, out[nv:])
    for r in range(nv):
        for col in range(nx):
            out[r, col] = c * z[nv + r, col]
            out[nv + r, col] *= c
    for r in range(nx):
        out[r, r] += 1.0


@njit(**REPRODUCIBLE)
def rk4_map(sol: Any, h: float, z: Any, phi: Any, gamma: Any) -> None:  # pragma: no cover
    """RK4's one-step map ``(phi, gamma)`` of ``x' = A x + B u`` with ``A = [0 I; X Y]``,
    ``B = [0; Bv]`` (``sol = [X | Y | Bv]``); ``z`` is scratch (:func:`rk4_scratch`)."""
    nv = sol.shape[0]
    nx = 2 * nv
    z1, z2, xy, yy, bv, right = z
    for r in range(nv):
        for col in range(2 * nv):
            xy[r, col] = sol[r, col]
        for col in range(nv):
            yy[r, col] = sol[r, nv + col]
            bv[r, col] = sol[r, 2 * nv + col]
    # Z2 = I + hA/3 Z3, Z3 = I + hA/4 = [I, h/4 I; h/4 X, I + h/4 Y], so that
    # A Z3 = [h/4 X, I + h/4 Y; X + h/4 Y X, h/4 X + Y + h/4 Y Y]: only Y [X Y] to multiply
    c3, c4 = h / 3.0, 0.25 * h
    matmul(yy, xy, z2[nv:])
    for r in range(nv):
        for col in range(nv):
            x, y = xy[r, col], xy[r, nv + col]
            z2[r, col] = c3 * c4 * x
            z2[r, nv + col] = c3 * c4 * y
            z2[nv + r, col] = c3 * (x + c4 * z2[nv + r, col])
            z2[nv + r, nv + col] = c3 * (c4 * x + y + c4 * z2[nv + r, nv + col])
        z2[r, nv + r] += c3
    for r in range(nx):
        z2[r, r] += 1.0
    _a_times(xy, z2, 0.5 * h, z1)  # Z1 = I + hA/2 Z2
    _a_times(xy, z1, h, phi)  # Phi = I + hA Z1
    for r in range(nx):  # Gamma = h Z1 [0; Bv]
        for col in range(nv):
            right[r, col] = h * z1[r, nv + col]
    matmul(right, bv, gamma)


@njit(**REPRODUCIBLE)
def rk4_scratch(nv: int) -> Any:  # pragma: no cover - compiled
    """Scratch arrays of :func:`rk4_map`."""
    nx = 2 * nv
    return (
        np.empty((nx, nx)),
        np.empty((nx, nx)),
        np.empty((nv, nx)),
        np.empty((nv, nv)),
        np.empty((nv, nv)),
        np.empty((nx, nv)),
    )


@njit(**REPRODUCIBLE, nogil=True)
def discrete_along(
    ints: Any, params: Any, q: Any, v: Any, tau: Any, damping: Any, keep: Any, fb: Any,
    fb_cols: Any, continuous: bool, dt: float, substeps: int, ad: Any, bd: Any,
) -> None:  # pragma: no cover - compiled  # fmt: skip
    """The closed-loop discrete model of every sample into ``ad (N, nx, nx)``, ``bd (N, nx, nv)``.

    Args:
        ints: the packed model's integer table.
        params: the packed model's float vector.
        q: joint positions ``(N, nv)`` [rad].
        v: joint velocities ``(N, nv)`` [rad/s].
        tau: applied torques ``(N, nv)`` [N m], before damping.
        damping: viscous damping ``(nv,)`` [N m s/rad].
        keep: ``(N, nv)`` 1.0 where the torque acts, 0.0 where it is saturated.
        fb: the feedback matrix ``K`` ``(nv, 2 nv)`` (zeros for none).
        fb_cols: ``(nv, m)`` int64, the columns of each row of ``K`` that may be nonzero
            (padded with -1): a PD matrix has two per row.
        continuous: ``K`` closed inside the dynamics (else after the discretisation).
        dt: sample time [s].
        substeps: RK4 steps per sample.
        ad: output state matrices.
        bd: output input matrices.
    """
    n, nv = q.shape
    nx = 2 * nv
    work = make_work(ints.shape[0], nv)
    sol = work[11]
    kq = np.zeros((nv, nv))
    kv = np.zeros((nv, nv))
    if continuous:
        kq[:, :] = fb[:, :nv]
        kv[:, :] = fb[:, nv:]
    sampled = not continuous and np.any(fb_cols >= 0)
    z = rk4_scratch(nv)
    phi = np.empty((nx, nx))
    gamma = np.empty((nx, nv))
    acc_a = np.empty((nx, nx))
    acc_b = np.empty((nx, nv))
    h = dt / substeps
    for t in range(n):
        derivatives(ints, params, q[t], v[t], tau[t], damping, keep[t], kq, kv, work)
        rk4_map(sol, h, z, phi, gamma)
        a_t, b_t = ad[t], bd[t]
        a_t[:, :] = phi
        b_t[:, :] = gamma
        for _ in range(substeps - 1):  # A = Phi^s, B = sum_j Phi^j Gamma
            matmul(phi, b_t, acc_b)
            matmul(phi, a_t, acc_a)
            for r in range(nx):
                for col in range(nv):
                    b_t[r, col] = acc_b[r, col] + gamma[r, col]
                for col in range(nx):
                    a_t[r, col] = acc_a[r, col]
        if sampled:  # A - B K, over the nonzero entries of K
            for k in range(nv):
                for m in range(fb_cols.shape[1]):
                    col = fb_cols[k, m]
                    if col >= 0:
                        g = fb[k, col]
                        for r in range(nx):
                            a_t[r, col] -= b_t[r, k] * g
