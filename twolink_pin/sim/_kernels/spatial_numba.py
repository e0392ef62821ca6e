r"""Spatial algebra for the compiled dynamics derivatives (numba), on 6-tuples in Pinocchio's
order (linear part first): an inertia or an inertia rate times a motion, the motion and force
cross products, dot products, subtree sums, and the small matrix product :func:`matmul` (BLAS
from 4 x 4 up, loops below, where BLAS's call costs more).

An inertia about the world origin is 10 numbers ``(m, h, I_o)`` (mass, first moment
:math:`h = m c`, rotational inertia :math:`I_o` as ``xx yy zz xy xz yz``):
:math:`I (v, \omega) = (m v - h \times \omega,\; h \times v + I_o \omega)`. Its rate along the
body's motion :math:`(v, \omega)` is again of that form with zero mass, 9 numbers
``(hdot, Idot)``: :math:`\dot h = m v + \omega \times h`, :math:`\dot I_o = [\omega] I_o -
I_o [\omega] - (v h^T + h v^T) + 2 (v \cdot h) 1`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from twolink_pin.sim._kernels.numba_flags import REPRODUCIBLE, REPRODUCIBLE_NO_ALLOC


@njit(**REPRODUCIBLE_NO_ALLOC)
def inertia_times(p: Any, x0: Any, x1: Any, x2: Any, x3: Any, x4: Any, x5: Any) -> Any:
    """``I x`` for the inertia ``p`` (m, h, I_o): ``(m xl - h x xw, h x xl + I_o xw)``."""
    m, h0, h1, h2 = p[0], p[1], p[2], p[3]
    ixx, iyy, izz, ixy, ixz, iyz = p[4], p[5], p[6], p[7], p[8], p[9]
    return (
        m * x0 - (h1 * x5 - h2 * x4),
        m * x1 - (h2 * x3 - h0 * x5),
        m * x2 - (h0 * x4 - h1 * x3),
        h1 * x2 - h2 * x1 + ixx * x3 + ixy * x4 + ixz * x5,
        h2 * x0 - h0 * x2 + ixy * x3 + iyy * x4 + iyz * x5,
        h0 * x1 - h1 * x0 + ixz * x3 + iyz * x4 + izz * x5,
    )


@njit(**REPRODUCIBLE_NO_ALLOC)
def rate_times(p: Any, x0: Any, x1: Any, x2: Any, x3: Any, x4: Any, x5: Any) -> Any:
    """``Idot x`` for an inertia rate ``p`` (hdot, Idot): an inertia with zero mass."""
    h0, h1, h2 = p[0], p[1], p[2]
    ixx, iyy, izz, ixy, ixz, iyz = p[3], p[4], p[5], p[6], p[7], p[8]
    return (
        -(h1 * x5 - h2 * x4),
        -(h2 * x3 - h0 * x5),
        -(h0 * x4 - h1 * x3),
        h1 * x2 - h2 * x1 + ixx * x3 + ixy * x4 + ixz * x5,
        h2 * x0 - h0 * x2 + ixy * x3 + iyy * x4 + iyz * x5,
        h0 * x1 - h1 * x0 + ixz * x3 + iyz * x4 + izz * x5,
    )


@njit(**REPRODUCIBLE_NO_ALLOC)
def cross_force(m: Any, f: Any) -> Any:
    """``m x* f`` for a motion ``m`` and a force ``f`` (6-tuples): ``(w x fl, w x fa + v x fl)``."""
    v0, v1, v2, w0, w1, w2 = m
    f0, f1, f2, t0, t1, t2 = f
    return (
        w1 * f2 - w2 * f1,
        w2 * f0 - w0 * f2,
        w0 * f1 - w1 * f0,
        w1 * t2 - w2 * t1 + v1 * f2 - v2 * f1,
        w2 * t0 - w0 * t2 + v2 * f0 - v0 * f2,
        w0 * t1 - w1 * t0 + v0 * f1 - v1 * f0,
    )


@njit(**REPRODUCIBLE_NO_ALLOC)
def cross_motion(m: Any, n: Any) -> Any:
    """``m x n`` for motions (6-tuples): ``(w x nv + v x nw, w x nw)``."""
    v0, v1, v2, w0, w1, w2 = m
    a0, a1, a2, b0, b1, b2 = n
    return (
        w1 * a2 - w2 * a1 + v1 * b2 - v2 * b1,
        w2 * a0 - w0 * a2 + v2 * b0 - v0 * b2,
        w0 * a1 - w1 * a0 + v0 * b1 - v1 * b0,
        w1 * b2 - w2 * b1,
        w2 * b0 - w0 * b2,
        w0 * b1 - w1 * b0,
    )


@njit(**REPRODUCIBLE_NO_ALLOC)
def dot(a: Any, b: Any) -> Any:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@njit(**REPRODUCIBLE_NO_ALLOC)
def row6(x: Any, k: int, off: int = 0) -> Any:
    return (x[k, off], x[k, off + 1], x[k, off + 2], x[k, off + 3], x[k, off + 4], x[k, off + 5])


@njit(**REPRODUCIBLE_NO_ALLOC)
def sum_up(ints: Any, x: Any, start: int, stop: int) -> None:  # pragma: no cover - compiled
    """Columns ``start:stop`` of ``x`` summed over each subtree (children come after parents)."""
    for k in range(ints.shape[0] - 1, -1, -1):
        par = ints[k, 0]
        if par >= 0:
            for r in range(start, stop):
                x[par, r] += x[k, r]


#: below this many multiply-adds a matrix product runs in loops, above it by BLAS (``np.dot``)
BLAS_FROM = 64


@njit(**REPRODUCIBLE)
def matmul(a: Any, b: Any, out: Any) -> None:  # pragma: no cover - compiled
    """``out = a @ b`` for small matrices of any layout (``out`` C-contiguous, distinct)."""
    rows, inner, cols = a.shape[0], a.shape[1], b.shape[1]
    if rows * inner * cols > BLAS_FROM:
        np.dot(a, b, out)
        return
    for r in range(rows):
        for c in range(cols):
            out[r, c] = 0.0
        for k in range(inner):
            f = a[r, k]
            for c in range(cols):
                out[r, c] += f * b[k, c]
