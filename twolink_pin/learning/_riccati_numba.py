"""A compiled (numba) twin of :func:`ilc.riccati.norm_optimal_step` for LTV models.

The same backward Riccati recursion and forward pass (see :mod:`ilc.riccati` for the
equations), with the masked output weight of
:func:`twolink_pin.learning.model_based.ltv_norm_optimal_step`:
output sample ``t`` enters the cost through ``C_t = D_t C``, ``D_t = diag(mask_t)``. The Python
loop costs tens of microseconds per sample in NumPy call overhead; compiled with explicit loops
and a small Cholesky solve (``S_t`` is symmetric positive definite), a sample of the two-link
arm costs well under a microsecond, so the step no longer dominates a model-based update.
Imported lazily (numba is loaded on the first call; the kernel is cached on disk). Tests hold
it equal to :func:`ilc.riccati.norm_optimal_step` and to the lifted solution.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit


@njit(cache=True)
def _cholesky_solve(s: Any, rhs: Any, out: Any, work: Any) -> None:  # pragma: no cover
    """``out = s^-1 rhs`` for a small SPD ``s`` (Cholesky factor in ``work``)."""
    m = s.shape[0]
    for i in range(m):
        for k in range(i + 1):
            acc = s[i, k]
            for p in range(k):
                acc -= work[i, p] * work[k, p]
            work[i, k] = math.sqrt(acc) if i == k else acc / work[k, k]
    for c in range(rhs.shape[1]):
        for i in range(m):  # forward: L y = rhs
            acc = rhs[i, c]
            for p in range(i):
                acc -= work[i, p] * out[p, c]
            out[i, c] = acc / work[i, i]
        for i in range(m - 1, -1, -1):  # backward: L^T x = y
            acc = out[i, c]
            for p in range(i + 1, m):
                acc -= work[p, i] * out[p, c]
            out[i, c] = acc / work[i, i]


@njit(cache=True)
def _step(
    a: Any, b: Any, c: Any, mask: Any, q: Any, r: Any, e: Any
) -> Any:  # pragma: no cover - compiled
    n, nx = a.shape[0], a.shape[1]
    nu, ny = b.shape[2], c.shape[0]
    gains = np.empty((n, nu, nx))
    ff = np.empty((n, nu))
    p = np.zeros((nx, nx))
    s = np.zeros(nx)
    pb = np.empty((nx, nu))
    sm = np.empty((nu, nu))
    rhs = np.empty((nu, nx + 1))
    sol = np.empty((nu, nx + 1))
    chol = np.zeros((nu, nu))
    acl = np.empty((nx, nx))
    t = np.empty((nx, nx))
    s_new = np.empty(nx)
    cj = np.empty((ny, nx))
    cq = np.empty((nx, ny))
    for j in range(n - 1, -1, -1):
        aj, bj = a[j], b[j]
        for i in range(nx):  # pb = P B
            for k in range(nu):
                acc = 0.0
                for m in range(nx):
                    acc += p[i, m] * bj[m, k]
                pb[i, k] = acc
        for i in range(nu):  # S = R + B^T P B; rhs = [B^T P A | B^T s]
            for k in range(nu):
                acc = r[i, k]
                for m in range(nx):
                    acc += bj[m, i] * pb[m, k]
                sm[i, k] = acc
            for k in range(nx):
                acc = 0.0
                for m in range(nx):
                    acc += pb[m, i] * aj[m, k]
                rhs[i, k] = acc
            acc = 0.0
            for m in range(nx):
                acc += bj[m, i] * s[m]
            rhs[i, nx] = acc
        _cholesky_solve(sm, rhs, sol, chol)
        for i in range(nu):
            for k in range(nx):
                gains[j, i, k] = sol[i, k]
            ff[j, i] = sol[i, nx]
        for i in range(nx):  # A_cl = A - B K
            for k in range(nx):
                acc = aj[i, k]
                for m in range(nu):
                    acc -= bj[i, m] * sol[m, k]
                acl[i, k] = acc
        for i in range(ny):  # C_j = D_j C; cq = C_j^T Q
            for k in range(nx):
                cj[i, k] = c[i, k] if mask[j, i] else 0.0
        for i in range(nx):
            for k in range(ny):
                acc = 0.0
                for m in range(ny):
                    acc += cj[m, i] * q[m, k]
                cq[i, k] = acc
        for i in range(nx):  # T = P A_cl
            for k in range(nx):
                acc = 0.0
                for m in range(nx):
                    acc += p[i, m] * acl[m, k]
                t[i, k] = acc
        for i in range(nx):  # P = C_j^T Q C_j + A^T T; s = C_j^T Q e_j + A_cl^T s
            for k in range(nx):
                acc = 0.0
                for m in range(nx):
                    acc += aj[m, i] * t[m, k]
                for m in range(ny):
                    acc += cq[i, m] * cj[m, k]
                p[i, k] = acc
            acc = 0.0
            for m in range(ny):
                if mask[j, m]:
                    acc += cq[i, m] * e[j, m]
            for m in range(nx):
                acc += acl[m, i] * s[m]
            s_new[i] = acc
        for i in range(nx):
            s[i] = s_new[i]
            for k in range(i):
                sym = 0.5 * (p[i, k] + p[k, i])
                p[i, k] = sym
                p[k, i] = sym
    du = np.empty((n, nu))
    z = np.zeros(nx)
    z_new = np.empty(nx)
    for j in range(n):
        for i in range(nu):
            acc = ff[j, i]
            for k in range(nx):
                acc -= gains[j, i, k] * z[k]
            du[j, i] = acc
        for i in range(nx):
            acc = 0.0
            for k in range(nx):
                acc += a[j, i, k] * z[k]
            for k in range(nu):
                acc += b[j, i, k] * du[j, k]
            z_new[i] = acc
        for i in range(nx):
            z[i] = z_new[i]
    return du


def masked_riccati_step(
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    mask: np.ndarray,
    q: np.ndarray,
    r: np.ndarray,
    e: np.ndarray,
) -> np.ndarray:
    """The norm-optimal input change on an LTV model, compiled.

    Args:
        a: ``(N, nx, nx)`` state matrices.
        b: ``(N, nx, nu)`` input matrices.
        c: ``(ny, nx)`` output matrix.
        mask: ``(N, ny)`` bool, the output samples in the cost.
        q: ``(ny, ny)`` error weight (PSD).
        r: ``(nu, nu)`` input-change weight (PD).
        e: ``(N, ny)`` error of the last trial.

    Returns:
        ``du`` of shape ``(N, nu)``.
    """
    f = np.ascontiguousarray
    return np.asarray(
        _step(f(a, float), f(b, float), f(c, float), f(mask, bool), f(q, float), f(r, float),
              f(e, float))
    )  # fmt: skip
