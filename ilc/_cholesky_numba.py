"""The one compiled (numba) Cholesky factor and solve, for small symmetric positive definite
matrices: :func:`cholesky`, :func:`solve` (columns of a matrix), :func:`solve_vector`.

Called from other compiled functions: the norm-optimal step's ``S_j = R + B_j^T P_{j+1} B_j``
(:mod:`ilc._riccati_numba`), and in :mod:`twolink_pin` the mass matrix of the rollout's forward
dynamics and of the dynamics derivatives. It lives in :mod:`ilc` because :mod:`ilc` may import
neither :mod:`twolink_pin` nor Pinocchio, while :mod:`twolink_pin` may import :mod:`ilc`.

Flags, chosen for accuracy first: the NumPy error model (a zero or negative pivot gives NaN or
inf, which the callers' finiteness checks report, never a Python exception from compiled
code), and of the fast-math set only FMA contraction (``contract``): a fused multiply-add rounds
once where a multiply then an add rounds twice, and contraction alone gave the same bits from a
fresh compile and from numba's on-disk cache (see ``twolink_pin.sim._kernels.numba_flags``).
No ``arcp`` (a division is not replaced by a reciprocal times), no ``reassoc`` (the sums run in
the order written), so the factor does not depend on how numba compiled its caller. The callee's
flags apply to the callee wherever it is inlined: the rollout's kernel keeps its own fast math.
Measured against the three copies it replaced (the rollout's had the whole fast-math set),
``python benchmarks/bench_trees.py --old OLD --pairs 9 --repeats 7``, new/old median of the
per-pair ratios: rollout 0.93 (paper arm) and 0.87 (UR5), model-based update 1.00 and 1.03: no
cost. Allocates nothing.

A caller compiled with ``cache=True`` in another file keeps its cached copy when only this file
changes (numba's cache does not follow calls across files): after editing it, clear the
``__pycache__`` ``*.nbi``/``*.nbc`` files of the callers.
"""

from __future__ import annotations

import math
from typing import Any

from numba import njit

#: numba options of the three functions (see the module docstring)
FLAGS: dict[str, Any] = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}}


@njit(**FLAGS)
def cholesky(a: Any) -> None:  # pragma: no cover - compiled
    """The lower Cholesky factor of the SPD ``a`` ``(n, n)``, in place (the strict upper part
    is left as is); a pivot that is not positive gives NaN from there on."""
    n = a.shape[0]
    for j in range(n):
        d = a[j, j]
        for k in range(j):
            d -= a[j, k] * a[j, k]
        d = math.sqrt(d) if d > 0.0 else math.nan
        a[j, j] = d
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s / d


@njit(**FLAGS)
def solve(factor: Any, x: Any, start: int, stop: int) -> None:  # pragma: no cover - compiled
    """Columns ``start:stop`` of ``x`` ``(n, k)`` overwritten by ``M^-1 x``, ``factor`` the
    lower Cholesky factor of ``M`` (:func:`cholesky`); row-oriented, so the inner loops run
    along the rows of ``x``."""
    n = factor.shape[0]
    for i in range(n):  # forward: L y = x
        for p in range(i):
            f = factor[i, p]
            for c in range(start, stop):
                x[i, c] -= f * x[p, c]
        d = factor[i, i]
        for c in range(start, stop):
            x[i, c] /= d
    for i in range(n - 1, -1, -1):  # backward: L^T z = y
        for p in range(i + 1, n):
            f = factor[p, i]
            for c in range(start, stop):
                x[i, c] -= f * x[p, c]
        d = factor[i, i]
        for c in range(start, stop):
            x[i, c] /= d


@njit(**FLAGS)
def solve_vector(factor: Any, x: Any) -> None:  # pragma: no cover - compiled
    """``x`` ``(n,)`` overwritten by ``M^-1 x``, ``factor`` the lower Cholesky factor of ``M``."""
    n = factor.shape[0]
    for i in range(n):
        s = x[i]
        for k in range(i):
            s -= factor[i, k] * x[k]
        x[i] = s / factor[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= factor[k, i] * x[k]
        x[i] = s / factor[i, i]
