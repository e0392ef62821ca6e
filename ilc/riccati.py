"""Norm-optimal ILC without the lifted matrix: the finite-horizon Riccati recursion.

The norm-optimal input change ``du`` minimises, for the model
``z_{j+1} = A_j z_j + B_j du_j``, ``z_0 = 0`` (deviation from the last trial),

.. math::

    J(du) = \\sum_{j=0}^{N-1} (\\varepsilon_j - C_j z_j)^T Q (\\varepsilon_j - C_j z_j)
            + du_j^T R\\, du_j,

with ``epsilon = e_k``, which equals the lifted ``||e_k - G du||_Q^2 + ||du||_R^2``. With
``V_j(z) = z^T P_j z - 2 s_j^T z + c``, ``P_N = 0``, ``s_N = 0``:

.. math::

    S_j = R + B_j^T P_{j+1} B_j,\\quad K_j = S_j^{-1} B_j^T P_{j+1} A_j,\\quad
    P_j = C_j^T Q C_j + A_j^T P_{j+1} (A_j - B_j K_j),

    s_j = C_j^T Q \\varepsilon_j + (A_j - B_j K_j)^T s_{j+1},\\qquad
    du_j = -K_j z_j + S_j^{-1} B_j^T s_{j+1}.

O(N n^3) time and O(N n (n + m)) memory: no N x N matrix is formed. The backward sweep for
``P_j``, ``K_j`` does not depend on the error, so :func:`norm_optimal_gains` runs it once and
:func:`norm_optimal_apply` does the two O(N n^2) passes of each update. This is the NumPy back end
(``method="riccati"``) of :func:`ilc.norm_optimal_step`; its compiled twin is
:mod:`ilc._riccati_numba` (``method="numba"``).

Time-varying (LTV) models, e.g. a linearization along a trajectory, pass per-sample matrices
``A_j`` ``(N, n, n)``, ``B_j`` ``(N, n, m)``, ``C_j`` ``(N, p, n)`` (any of them; the others
may stay constant 2-D matrices); sample j of each is used at ``t_j``. The shapes are checked
(:class:`ilc.ShapeError` naming the argument, e.g. a sequence of the wrong length).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ILCValueError, ShapeError


def _finite(name: str, mat: Any) -> np.ndarray:
    """``mat`` checked finite; a float64 array is used as given (no copy: the model of a long
    horizon is large, and nothing here writes to it)."""
    if isinstance(mat, np.ndarray) and mat.dtype == np.float64 and np.isfinite(mat).all():
        return mat
    return v.finite_array(name, mat)


def _sequence(name: str, mat: Any, n: int, rows: int | None, cols: int | None) -> np.ndarray:
    """``mat`` ``(rows, cols)`` or ``(n, rows, cols)`` as a checked ``(n, rows, cols)`` array."""
    arr = _finite(name, mat)
    shape = arr.shape[-2:] if arr.ndim in (2, 3) else ()
    ok = (
        len(shape) == 2
        and (rows is None or shape[0] == rows)
        and (cols is None or shape[1] == cols)
        and (arr.ndim == 2 or arr.shape[0] == n)
    )
    if not ok:
        want = f"({rows or 'r'}, {cols or 'c'})"
        raise ShapeError(
            f"{name}: expected shape {want} or ({n}, {want[1:-1]}) (one per sample), "
            f"got {arr.shape}",
            name,
        )
    return np.broadcast_to(arr, (n, *shape)) if arr.ndim == 2 else arr


def check_model(
    A: Any, B: Any, C: Any, Q: Any, R: Any, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The checked model ``(A_j, B_j, C_j)`` as ``(N, ., .)`` sequences, and ``Q``, ``R``
    (the shapes and weights :func:`norm_optimal_gains` and :func:`ilc.norm_optimal_step` take)."""
    a = _finite("A", A)
    nx = a.shape[-1] if a.ndim in (2, 3) else 0  # the state count; shapes checked next
    a = _sequence("A", a, n, nx, nx)
    b = _sequence("B", B, n, nx, None)
    c = _sequence("C", C, n, None, nx)
    q = v.matrix("Q", Q, (c.shape[1], c.shape[1]))
    r = v.matrix("R", R, (b.shape[2], b.shape[2]))
    v.as_weight("Q", q, definite=False)  # checked, used as given
    v.as_weight("R", r)
    return a, b, c, q, r


@dataclass(frozen=True)
class RiccatiGains:
    """The error-independent part of the recursion, per sample j (O(N n (n + m)) memory).

    Attributes:
        K: feedback gains ``K_j`` ``(N, m, n)``.
        F: feedforward maps ``S_j^{-1} B_j^T`` ``(N, m, n)`` (applied to ``s_{j+1}``).
        Acl_T: ``(A_j - B_j K_j)^T`` ``(N, n, n)``.
        CtQ: ``C_j^T Q`` ``(N, n, p)``.
        A: ``A_j`` ``(N, n, n)``; B: ``B_j`` ``(N, n, m)``.
    """

    K: np.ndarray
    F: np.ndarray
    Acl_T: np.ndarray
    CtQ: np.ndarray
    A: np.ndarray
    B: np.ndarray


def norm_optimal_gains(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    n_samples: int,
    r_name: str = "R",
) -> RiccatiGains:
    """Backward Riccati sweep for ``P_j``, ``K_j``: done once per model and weights.

    Args:
        A, B, C, Q, R: the model (LTI or per sample, no feedthrough) and weights, as
            :func:`ilc.norm_optimal_step` takes them.
        n_samples: horizon N.
        r_name: what the caller calls ``R``, for the message of a singular ``S_j``.

    Returns:
        The :class:`RiccatiGains`; NaN gains from the first sample where the sweep overflows
        (the caller checks them), no warning.

    Raises:
        ShapeError: a matrix of the wrong shape (a per-sample sequence not of length N included).
        NonFiniteError: NaN/inf in an argument.
        ILCValueError: ``Q`` not symmetric positive semi-definite, ``R`` not symmetric positive
            definite, or ``R`` so small against ``B_j^T P_{j+1} B_j`` that ``S_j`` is singular.
    """
    n = v.as_int("n_samples", n_samples, minimum=1)
    a, b, c, Q, R = check_model(A, B, C, Q, R, n)
    nx, m = b.shape[1], b.shape[2]
    k_all = np.empty((n, m, nx))
    f_all = np.empty((n, m, nx))
    acl_t = np.empty((n, nx, nx))
    ctq = np.einsum("jpn,pq->jnq", c, Q)
    p_next = np.zeros((nx, nx))
    for j in range(n - 1, -1, -1):
        aj, bj = a[j], b[j]
        pb = p_next @ bj
        s_j = R + bj.T @ pb
        if not (np.all(np.isfinite(s_j)) and np.all(np.isfinite(pb))):  # the sweep overflowed
            k_all[: j + 1], f_all[: j + 1], acl_t[: j + 1] = np.nan, np.nan, np.nan
            break
        try:
            sol = np.linalg.solve(s_j, np.concatenate([pb.T @ aj, bj.T], axis=1))
        except np.linalg.LinAlgError as exc:
            raise ILCValueError(
                f"{r_name}: expected an input weight that keeps S_j = R + B_j^T P_(j+1) B_j "
                f"invertible, got a singular S_j at sample {j} (R too small against the "
                f"model's gains); use a larger {r_name}",
                r_name,
            ) from exc
        k_all[j], f_all[j] = sol[:, :nx], sol[:, nx:]
        acl = aj - bj @ k_all[j]
        acl_t[j] = acl.T
        p_next = ctq[j] @ c[j] + aj.T @ p_next @ acl
        p_next = 0.5 * (p_next + p_next.T)
    return RiccatiGains(k_all, f_all, acl_t, ctq, np.asarray(a), np.asarray(b))


def norm_optimal_apply(gains: RiccatiGains, e: np.ndarray) -> np.ndarray:
    """The input change for error ``e`` ``(N, p)`` from precomputed gains: O(N n^2) per call."""
    n = e.shape[0]
    cqe = np.einsum("jnp,jp->jn", gains.CtQ, e)  # C_j^T Q e_j
    ff = np.empty((n, gains.K.shape[1]))
    s_next = np.zeros(gains.K.shape[2])
    f, acl_t = gains.F, gains.Acl_T
    for j in range(n - 1, -1, -1):
        ff[j] = f[j] @ s_next
        s_next = cqe[j] + acl_t[j] @ s_next
    du = np.empty_like(ff)
    z = np.zeros(gains.K.shape[2])
    k, a, b = gains.K, gains.A, gains.B
    for j in range(n):
        du[j] = ff[j] - k[j] @ z
        z = a[j] @ z + b[j] @ du[j]
    return du
