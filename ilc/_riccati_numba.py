r"""The compiled (numba) back end of :func:`ilc.norm_optimal_step` (``method="numba"``).

The backward Riccati recursion and forward pass of :mod:`ilc.riccati` (see it for the
equations), with a masked output weight: output sample ``t`` enters the cost through ``D_t C_t``,
``D_t = diag(mask_t)``, ``C_t`` one output matrix or one per sample. The NumPy loop costs tens
of microseconds per sample in call overhead; compiled with explicit loops and the shared small
Cholesky solve (:mod:`ilc._cholesky_numba`; ``S_t`` is symmetric positive definite), a sample
of the two-link arm costs well under a microsecond, so the step no longer dominates a
model-based update. Beyond the two-link arm's state (``nx > 4``) the backward pass's matrix
products go to BLAS (``np.dot`` inside numba: 3-4x faster than loops at 6-7 joints) in an
equivalent form with fewer products,
:math:`\tilde P = P - P B L`, :math:`P \leftarrow C_t^T Q C_t + A^T \tilde P A`, with :math:`L =
S^{-1} (P B)^T` applied to :math:`A z` (:math:`K = L A`). Imported lazily by
:mod:`ilc.optimal_step` (numba is loaded on the first call; the kernel is cached on disk). It
checks nothing: the entry point does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from ilc._cholesky_numba import cholesky, solve


@njit(cache=True)
def _output_weight(c: Any, mask_j: Any, q: Any, cq: Any, cqc: Any) -> None:  # pragma: no cover
    """``cq = C_j^T Q`` and ``cqc = C_j^T Q C_j`` for ``C_j = D_j C``, ``D_j = diag(mask_j)``
    (``c`` the sample's output matrix)."""
    ny, nx = c.shape
    for i in range(nx):
        for k in range(ny):
            acc = 0.0
            for m in range(ny):
                if mask_j[m]:
                    acc += c[m, i] * q[m, k]
            cq[i, k] = acc if mask_j[k] else 0.0
    for i in range(nx):
        for k in range(nx):
            acc = 0.0
            for m in range(ny):
                acc += cq[i, m] * c[m, k]
            cqc[i, k] = acc


#: up to this state dimension the backward pass runs in loops (the two-link arm: nx = 4), above it
#: its matrix products go to BLAS, whose call costs more than such small products
LOOPS_UP_TO = 4


@njit(cache=True)
def _backward_loops(
    a: Any, b: Any, c: Any, mask: Any, q: Any, r: Any, e: Any, gains: Any, ff: Any
) -> None:  # pragma: no cover - compiled
    """The backward pass in loops: ``gains[j] = K_j = S^-1 B^T P A`` (the gain on ``z_j``)."""
    n, nx = a.shape[0], a.shape[1]
    nu, ny = b.shape[2], c.shape[1]
    p = np.zeros((nx, nx))
    s = np.zeros(nx)
    pb = np.empty((nx, nu))
    sm = np.empty((nu, nu))
    rhs = np.empty((nu, nx + 1))
    sol = np.empty((nu, nx + 1))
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
        sol[:, :] = rhs
        cholesky(sm)
        solve(sm, sol, 0, nx + 1)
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
                cj[i, k] = c[j if c.shape[0] > 1 else 0, i, k] if mask[j, i] else 0.0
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


@njit(cache=True)
def _backward_blas(
    a: Any, b: Any, c: Any, mask: Any, q: Any, r: Any, e: Any, gains: Any, ff: Any
) -> None:  # pragma: no cover - compiled
    """The backward pass with BLAS products: ``gains[j] = L_j = S^-1 (P B)^T`` (the gain on
    ``A_j z_j``: ``K_j = L_j A_j``), ``P~ = P - P B L``, ``P = C_j^T Q C_j + A^T P~ A``."""
    n, nx = a.shape[0], a.shape[1]
    nu, ny = b.shape[2], c.shape[1]
    per_sample = c.shape[0] > 1
    p = np.zeros((nx, nx))
    s = np.zeros(nx)
    sol = np.empty((nu, nx + 1))  # [(P B)^T | B^T s], then S^-1 of it: [L | ff]
    pbt = np.empty((nu, nx))  # (P B)^T = B^T P
    sm = np.empty((nu, nu))
    t = np.empty((nx, nx))
    corr = np.empty((nx, nx))
    s_t = np.empty(nx)
    cq_all = np.empty((nx, ny))
    cqc_all = np.empty((nx, nx))
    cq = np.empty((nx, ny))
    cqc = np.empty((nx, nx))
    _output_weight(c[0], np.ones(ny, dtype=np.bool_), q, cq_all, cqc_all)
    for j in range(n - 1, -1, -1):
        aj, bj = a[j], b[j]
        np.dot(bj.T, p, pbt)  # (P B)^T = B^T P, P symmetric
        np.dot(pbt, bj, sm)  # S = R + B^T P B
        for i in range(nu):
            acc = 0.0
            for m in range(nx):
                acc += bj[m, i] * s[m]
            sol[i, nx] = acc
            for k in range(nu):
                sm[i, k] += r[i, k]
            for k in range(nx):
                sol[i, k] = pbt[i, k]
        cholesky(sm)
        solve(sm, sol, 0, nx + 1)
        for i in range(nu):
            for k in range(nx):
                gains[j, i, k] = sol[i, k]
            ff[j, i] = sol[i, nx]
        np.dot(pbt.T, gains[j], corr)  # P~ = P - P B L; s~ = s - P B ff
        for i in range(nx):
            acc = s[i]
            for m in range(nu):
                acc -= pbt[m, i] * sol[m, nx]
            s_t[i] = acc
            for k in range(nx):
                p[i, k] -= corr[i, k]
        np.dot(p, aj, t)  # T = P~ A
        np.dot(aj.T, t, p)  # P = A^T T + C_j^T Q C_j (symmetrised)
        full = True
        for i in range(ny):
            full = full and mask[j, i]
        if full and not per_sample:
            cq_j, cqc_j = cq_all, cqc_all
        else:
            _output_weight(c[j if per_sample else 0], mask[j], q, cq, cqc)
            cq_j, cqc_j = cq, cqc
        for i in range(nx):
            for k in range(i + 1):
                sym = 0.5 * (p[i, k] + p[k, i]) + cqc_j[i, k]
                p[i, k] = sym
                p[k, i] = sym
        for i in range(nx):  # s = C_j^T Q e_j + A^T s~
            acc = 0.0
            for m in range(ny):
                acc += cq_j[i, m] * e[j, m]
            s[i] = acc
        for m in range(nx):
            f = s_t[m]
            for i in range(nx):
                s[i] += aj[m, i] * f


@njit(cache=True)
def _step(
    a: Any, b: Any, c: Any, mask: Any, q: Any, r: Any, e: Any
) -> Any:  # pragma: no cover - compiled
    n, nx = a.shape[0], a.shape[1]
    nu = b.shape[2]
    gains = np.empty((n, nu, nx))
    ff = np.empty((n, nu))
    on_az = nx > LOOPS_UP_TO
    if on_az:
        _backward_blas(a, b, c, mask, q, r, e, gains, ff)
    else:
        _backward_loops(a, b, c, mask, q, r, e, gains, ff)
    du = np.empty((n, nu))
    z = np.zeros(nx)
    az = np.empty(nx)
    for j in range(n):  # du_j = ff_j - K_j z_j, z_{j+1} = A_j z_j + B_j du_j
        aj, bj = a[j], b[j]
        for i in range(nx):
            acc = 0.0
            for k in range(nx):
                acc += aj[i, k] * z[k]
            az[i] = acc
        for i in range(nu):
            acc = ff[j, i]
            for k in range(nx):
                acc -= gains[j, i, k] * (az[k] if on_az else z[k])
            du[j, i] = acc
        for i in range(nx):
            acc = az[i]
            for k in range(nu):
                acc += bj[i, k] * du[j, k]
            z[i] = acc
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
        c: ``(ny, nx)`` output matrix, or one per sample ``(N, ny, nx)``.
        mask: ``(N, ny)`` bool, the output samples in the cost.
        q: ``(ny, ny)`` error weight (PSD).
        r: ``(nu, nu)`` input-change weight (PD).
        e: ``(N, ny)`` error of the last trial.

    Returns:
        ``du`` of shape ``(N, nu)``.
    """
    f = np.ascontiguousarray
    c = c[None] if np.ndim(c) == 2 else c
    return np.asarray(
        _step(f(a, float), f(b, float), f(c, float), f(mask, bool), f(q, float), f(r, float),
              f(e, float))
    )  # fmt: skip
