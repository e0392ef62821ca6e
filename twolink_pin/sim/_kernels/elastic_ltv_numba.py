"""Compiled RK4 discretisation of the elastic-joint LTV model
(:func:`twolink_pin.learning.ltv_elastic.elastic_ltv`), using its structure.

The continuous model's rows for :math:`\\dot q` and :math:`\\dot\\theta` are copies of the
velocity rows and those for :math:`\\dot\\omega` are diagonal, so one product :math:`A Z` costs
the dense link-acceleration rows only. RK4 on the input-augmented system
:math:`(x, u)' = [[A, B], [0, 0]]\\,(x, u)` from :math:`[I\\;0]` gives :math:`[\\Phi_h\\;\\Gamma_h]`
exactly as :func:`~twolink_pin.learning.ltv.discretize_rk4`'s series do, and ``substeps`` such
steps compose to :math:`[\\Phi_h^s\\;\\sum_j \\Phi_h^j \\Gamma_h]`; the tests hold the two equal
to rounding. Imported lazily; cached on disk.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit


@njit(cache=True)
def _rates(av: Any, k: Any, de: Any, binv: Any, z: Any, out: Any) -> None:  # pragma: no cover
    """``out = A z + [0 | B]`` for the augmented columns ``z`` ``(4 nv, 5 nv)``."""
    nv = k.shape[0]
    nx, cols = z.shape
    for i in range(nv):
        row = nv + i  # v' = the link's acceleration rows: row-wise, contiguous
        for c in range(cols):
            out[row, c] = 0.0
        for m in range(nx):
            a = av[i, m]
            if a != 0.0:
                for c in range(cols):
                    out[row, c] += a * z[m, c]
        for c in range(cols):
            out[i, c] = z[nv + i, c]  # q' = v
            out[2 * nv + i, c] = z[3 * nv + i, c]  # theta' = omega
            stretch = k[i] * (z[i, c] - z[2 * nv + i, c])
            stretch += de[i] * (z[nv + i, c] - z[3 * nv + i, c])
            out[3 * nv + i, c] = binv[i] * stretch  # omega' = (tau - spring) / B
        out[3 * nv + i, nx + i] += binv[i]  # the motor torque


@njit(cache=True)
def discrete_elastic(
    lower: Any, minv: Any, k: Any, de: Any, binv: Any, h: float, substeps: int, ad: Any, bd: Any
) -> None:  # pragma: no cover - compiled
    """``ad[t], bd[t]``: the RK4 map of sample ``t`` (no feedback closed).

    Args:
        lower: the rigid arm's acceleration Jacobians ``(N, nv, 2 nv)`` (damping included).
        minv: :math:`M^{-1}` ``(N, nv, nv)``.
        k, de, binv: stiffness, gear damping, 1 / motor inertia ``(nv,)``.
        h: the RK4 step [s]; substeps: steps per sample.
        ad: ``(N, 4 nv, 4 nv)``, bd: ``(N, 4 nv, nv)``, written.
    """
    n, nv = minv.shape[0], minv.shape[1]
    nx = 4 * nv
    cols = nx + nv
    av = np.zeros((nv, nx))
    z = np.empty((nx, cols))
    stage = np.empty((nx, cols))
    acc = np.empty((nx, cols))
    rate = np.empty((nx, cols))
    for t in range(n):
        for i in range(nv):
            for j in range(nv):
                mk = minv[t, i, j] * k[j]
                md = minv[t, i, j] * de[j]
                av[i, j] = lower[t, i, j] - mk
                av[i, nv + j] = lower[t, i, nv + j] - md
                av[i, 2 * nv + j] = mk
                av[i, 3 * nv + j] = md
        z[:, :] = 0.0
        for i in range(nx):
            z[i, i] = 1.0
        for _ in range(substeps):
            _rates(av, k, de, binv, z, rate)  # k1
            acc[:, :] = rate
            for s in range(3):
                c = 0.5 * h if s < 2 else h
                for i in range(nx):
                    for j in range(cols):
                        stage[i, j] = z[i, j] + c * rate[i, j]
                _rates(av, k, de, binv, stage, rate)
                w = 2.0 if s < 2 else 1.0
                for i in range(nx):
                    for j in range(cols):
                        acc[i, j] += w * rate[i, j]
            for i in range(nx):
                for j in range(cols):
                    z[i, j] += h / 6.0 * acc[i, j]
        for i in range(nx):
            for j in range(nx):
                ad[t, i, j] = z[i, j]
            for j in range(nv):
                bd[t, i, j] = z[i, nx + j]
