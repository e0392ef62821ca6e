r"""The closed-loop LTV model of an elastic-joint arm along a trial in one compiled pass
(:func:`twolink_pin.learning.ltv_elastic.elastic_ltv`).

Per sample: the rigid arm's derivatives of the forward dynamics
(:func:`twolink_pin.sim._kernels.aba_derivatives_numba.derivatives`), the elastic model's
continuous matrices from them, RK4's map of the frozen linear system over the sample, the
sampled PD loop on the motor closed after it. No Python
runs per sample and no ``(N, nx, nx)`` temporaries are made besides the result.

The continuous model :math:`x = (q, v, \theta, \omega)` has one dense block row, the link's
acceleration :math:`\dot v = [X - M^{-1}K \;\; Y - M^{-1}D_e \;\; M^{-1}K \;\; M^{-1}D_e]\,x`;
the rows of :math:`\dot q` and :math:`\dot\theta` are copies and those of :math:`\dot\omega`
diagonal (:math:`B^{-1}(K(q - \theta) + D_e(v - \omega) + u)`), so a product :math:`A Z` costs
the dense ``(nv, 4 nv)`` block times ``Z`` (BLAS) and a few vector operations. RK4 on a linear
system is its degree-4 Taylor polynomial; in Horner form,

.. math::
    \Phi_h = I + h A Z_1,\quad \Gamma_h = h Z_1 B,\quad
    Z_1 = I + \tfrac{h}{2} A Z_2,\quad Z_2 = I + \tfrac{h}{3} A Z_3,\quad
    Z_3 = I + \tfrac{h}{4} A,

three structured products per step instead of the four of the RK4 stages, and
:math:`\Gamma_h` is columns of :math:`Z_1` scaled (:math:`B` has :math:`B^{-1}` in the rows of
:math:`\dot\omega` only); the same polynomial, equal to
:func:`~twolink_pin.learning.ltv.discretize_rk4`'s series to rounding, as the tests hold.
``substeps`` such steps compose to :math:`[\Phi_h^s\;\sum_j\Phi_h^j\Gamma_h]`.
Compiled with FMA contraction only (:data:`~twolink_pin.sim._kernels.numba_flags.REPRODUCIBLE`,
as the rigid linearisation); imported lazily; cached on disk.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from twolink_pin.sim._kernels.aba_derivatives_numba import derivatives, make_work
from twolink_pin.sim._kernels.numba_flags import REPRODUCIBLE
from twolink_pin.sim._kernels.spatial_numba import matmul


@njit(**REPRODUCIBLE)
def _step_from(
    av: Any, k: Any, de: Any, binv: Any, z: Any, c: float, dense: Any, out: Any
) -> None:  # pragma: no cover - compiled
    """``out = I + c A z`` for ``z`` ``(4 nv, 4 nv)``; ``dense`` is scratch ``(nv, 4 nv)`` for
    the link-acceleration rows ``av z``."""
    nv = k.shape[0]
    nx, cols = z.shape
    matmul(av, z, dense)
    for i in range(nv):
        q, v, th, w = i, nv + i, 2 * nv + i, 3 * nv + i
        ki, di, bi = k[i], de[i], binv[i]
        for col in range(cols):
            out[q, col] = c * z[v, col]  # q' = v
            out[v, col] = c * dense[i, col]
            out[th, col] = c * z[w, col]  # theta' = omega
            stretch = ki * (z[q, col] - z[th, col]) + di * (z[v, col] - z[w, col])
            out[w, col] = c * bi * stretch  # omega' = (spring + u) / B
    for i in range(nx):
        out[i, i] += 1.0


@njit(**REPRODUCIBLE, nogil=True)
def elastic_along(
    ints: Any, params: Any, q: Any, v: Any, tau: Any, damping: Any, k: Any, de: Any,
    binv: Any, fb: Any, dt: float, substeps: int, ad: Any, bd: Any,
) -> None:  # pragma: no cover - compiled  # fmt: skip
    """The closed-loop discrete elastic model of every sample into ``ad``, ``bd``.

    Args:
        ints: the packed model's integer table.
        params: the packed model's float vector.
        q: link positions ``(N, nv)`` [rad].
        v: link velocities ``(N, nv)`` [rad/s].
        tau: torques on the link ``(N, nv)`` [N m], before damping.
        damping: the link side's viscous damping ``(nv,)`` [N m s/rad].
        k: stiffness ``(nv,)`` [N m/rad]; de: gear damping ``(nv,)`` [N m s/rad];
        binv: 1 / motor inertia ``(nv,)`` [1/(kg m^2)].
        fb: the sampled PD matrix on the motor ``(nv, 2 nv)`` (zeros for none).
        dt: sample time [s]; substeps: RK4 steps per sample.
        ad: ``(N, 4 nv, 4 nv)``, bd: ``(N, 4 nv, nv)``, written.
    """
    n, nv = q.shape
    nx = 4 * nv
    cols = nx + nv
    work = make_work(ints.shape[0], nv)
    sol = work[11]
    ones = np.ones(nv)
    zero = np.zeros((nv, nv))
    av = np.empty((nv, nx))
    dense = np.empty((nv, nx))
    za = np.empty((nx, nx))
    zb = np.empty((nx, nx))
    step = np.empty((nx, cols))
    phi = np.empty((nx, nx))
    total = np.empty((nx, cols))
    acc = np.empty((nx, cols))
    fb_on = np.any(fb != 0.0)
    h = dt / substeps
    for t in range(n):
        derivatives(ints, params, q[t], v[t], tau[t], damping, ones, zero, zero, work)
        for i in range(nv):  # sol = [X | Y | M^-1]
            for j in range(nv):
                mk = sol[i, 2 * nv + j] * k[j]
                md = sol[i, 2 * nv + j] * de[j]
                av[i, j] = sol[i, j] - mk
                av[i, nv + j] = sol[i, nv + j] - md
                av[i, 2 * nv + j] = mk
                av[i, 3 * nv + j] = md
        za[:, :] = 0.0  # Z3 = I + h/4 A
        for i in range(nv):
            q_, v_, th, w = i, nv + i, 2 * nv + i, 3 * nv + i
            za[q_, v_] = 0.25 * h
            for j in range(nx):
                za[v_, j] = 0.25 * h * av[i, j]
            za[th, w] = 0.25 * h
            za[w, q_] = 0.25 * h * binv[i] * k[i]
            za[w, th] = -0.25 * h * binv[i] * k[i]
            za[w, v_] = 0.25 * h * binv[i] * de[i]
            za[w, w] = -0.25 * h * binv[i] * de[i]
        for i in range(nx):
            za[i, i] += 1.0
        _step_from(av, k, de, binv, za, h / 3.0, dense, zb)
        _step_from(av, k, de, binv, zb, 0.5 * h, dense, za)  # Z1
        _step_from(av, k, de, binv, za, h, dense, phi)  # Phi_h = I + h A Z1
        for i in range(nx):  # [Phi_h | Gamma_h], Gamma_h = h Z1 B: B = [0; 0; 0; B^-1]
            for col in range(nx):
                step[i, col] = phi[i, col]
            for j in range(nv):
                step[i, nx + j] = h * binv[j] * za[i, 3 * nv + j]
        total[:, :] = step
        for _ in range(substeps - 1):  # [Phi^s | sum_j Phi^j Gamma]
            matmul(phi, total, acc)
            for i in range(nx):
                for col in range(nx):
                    total[i, col] = acc[i, col]
                for col in range(nx, cols):
                    total[i, col] = acc[i, col] + step[i, col]
        if fb_on:  # A - B K on the motor's columns
            for i in range(nx):
                for m in range(nv):
                    g = total[i, nx + m]
                    if g != 0.0:
                        for col in range(2 * nv):
                            total[i, 2 * nv + col] -= g * fb[m, col]
        a_t, b_t = ad[t], bd[t]
        for i in range(nx):
            for col in range(nx):
                a_t[i, col] = total[i, col]
            for col in range(nv):
                b_t[i, col] = total[i, nx + col]
