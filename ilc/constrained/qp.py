"""The sparse QP of one constrained norm-optimal step, states as variables: :func:`build_qp`.

For the (possibly time-varying) model ``z_{j+1} = A_j z_j + B_j du_j``, ``z_0 = 0`` (the
deviation from the last trial), output change ``C_j z_j + D_j du_j``, last error ``e`` and input
``u`` ``(N, m)``, the step ``du`` solves

.. math::

    \\min_{z, du}\\ \\tfrac12 \\sum_{j=0}^{N-1}
        \\|e_j - C_j z_j - D_j du_j\\|_Q^2 + \\|du_j\\|_R^2
    \\quad\\text{s.t.}\\quad z_0 = 0,\\ z_{j+1} = A_j z_j + B_j du_j,

    u_{\\min} \\le u_j + du_j \\le u_{\\max},\\qquad
    |(u_{j+1} + du_{j+1}) - (u_j + du_j)| \\le \\Delta u_{\\max},

which is the lifted ``||e - G du||_Q^2 + ||du||_R^2`` (halved) with the limits on the next input
``u + du``. The variable vector holds one block ``[z_j, du_j]`` (``n + m`` entries) per sample,
so the Hessian is block diagonal, the dynamics are block bidiagonal and the limits touch one or
two neighbouring blocks: every matrix has O(N (n + m)^2) non-zeros and the KKT system is banded
(no N x N matrix is ever formed). Rows are built only for inputs with a finite limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ShapeError
from ilc.limits import InputLimits
from ilc.riccati import _sequence


@dataclass(frozen=True)
class QPModel:
    """The checked model and weights: per-sample ``(N, ., .)`` sequences and ``(p, p)``, ``(m, m)``.

    Attributes:
        A: ``(N, n, n)``; B: ``(N, n, m)``; C: ``(N, p, n)``; D: ``(N, p, m)``.
        Q: error weight ``(p, p)``; R: input-change weight ``(m, m)``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Q: np.ndarray
    R: np.ndarray

    @property
    def shape(self) -> tuple[int, int, int, int]:
        """``(N, n, m, p)``."""
        n_samples, nx, m = self.B.shape
        return n_samples, nx, m, int(self.C.shape[1])


def _weight(name: str, value: Any, size: int, definite: bool) -> np.ndarray:
    """A weight: scalar (times identity), ``(size,)`` diagonal or symmetric ``(size, size)``."""
    arr = v.finite_array(name, value)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(size)
    elif arr.ndim == 1 and arr.shape == (size,):
        arr = np.diag(arr)
    if arr.shape != (size, size):
        raise ShapeError(
            f"{name}: expected a scalar, shape ({size},) or ({size}, {size}), got {arr.shape}",
            name,
        )
    if not np.allclose(arr, arr.T):
        raise v.ILCValueError(f"{name}: expected a symmetric matrix", name)
    arr = 0.5 * (arr + arr.T)
    low = float(np.linalg.eigvalsh(arr).min())
    if (definite and not low > 0.0) or low < -1e-12 * max(1.0, float(np.abs(arr).max())):
        kind = "positive-definite" if definite else "positive semi-definite"
        raise v.ILCValueError(f"{name}: expected a {kind} weight, got min eig {low:.3g}", name)
    return arr


def qp_model(A: Any, B: Any, C: Any, Q: Any, R: Any, n_samples: int, D: Any = None) -> QPModel:
    """Check and broadcast an LTI or LTV model (as :func:`ilc.norm_optimal_step` takes it).

    Args:
        A: ``(n, n)`` or per sample ``(N, n, n)`` (discrete time).
        B: ``(n, m)`` or ``(N, n, m)``.
        C: ``(p, n)`` or ``(N, p, n)``.
        Q: error weight: scalar, ``(p,)`` or ``(p, p)``, positive semi-definite.
        R: input-change weight: scalar, ``(m,)`` or ``(m, m)``, positive definite.
        n_samples: horizon N.
        D: feedthrough ``(p, m)`` or ``(N, p, m)``; None for zero.

    Raises:
        ShapeError: inconsistent shapes (a sequence not of length N included).
        NonFiniteError: NaN/inf entries.
        ILCValueError: a weight that is not symmetric (semi-)definite.
    """
    n = v.as_int("n_samples", n_samples, minimum=1)
    a = v.finite_array("A", A)
    nx = a.shape[-1] if a.ndim in (2, 3) else 0
    a = _sequence("A", a, n, nx, nx)
    b = _sequence("B", B, n, nx, None)
    c = _sequence("C", C, n, None, nx)
    m, p = b.shape[2], c.shape[1]
    d = np.zeros((1, p, m)) if D is None else None
    d = np.broadcast_to(d, (n, p, m)) if d is not None else _sequence("D", D, n, p, m)
    q = _weight("Q", Q, p, definite=False)
    r = _weight("R", R, m, definite=True)
    return QPModel(a, b, c, d, q, r)


@dataclass(frozen=True)
class SparseQP:
    """``min 1/2 w^T P w + q^T w`` s.t. ``A_eq w = b_eq``, ``low <= G w <= high``; CSC, O(N) nnz.

    Attributes:
        P: Hessian, upper triangle only, ``(V, V)`` with ``V = N (n + m)``.
        q: linear term ``(V,)``.
        A_eq: dynamics ``(N n, V)``; b_eq: ``(N n,)`` (zeros).
        G: limit rows ``(n_in, V)``; low, high: their bounds ``(n_in,)`` (``+-inf`` where
            one-sided).
        shape: ``(N, n, m, p)``.
        rows: ``(n_in, 3)`` int, per limit row: sample j, input i, and 1 for a rate row (on
            ``du_{j+1} - du_j``) or 0 for an amplitude row (on ``du_j``).
        du_scale: ``(m,)`` the variables' input unit: the QP's ``du_j`` variable is the input
            change divided by it (:mod:`ilc.constrained.problem`; ones when unscaled).
    """

    P: Any
    q: np.ndarray
    A_eq: Any
    b_eq: np.ndarray
    G: Any
    low: np.ndarray
    high: np.ndarray
    shape: tuple[int, int, int, int]
    rows: np.ndarray
    du_scale: np.ndarray

    @property
    def n_variables(self) -> int:
        """``V = N (n + m)``."""
        n_samples, nx, m, _ = self.shape
        return n_samples * (nx + m)

    def du(self, w: np.ndarray) -> np.ndarray:
        """The input change ``(N, m)`` [input units] held in a solution ``w``."""
        n_samples, nx, m, _ = self.shape
        return np.asarray(w).reshape(n_samples, nx + m)[:, nx:] * self.du_scale

    def states(self, w: np.ndarray) -> np.ndarray:
        """The state deviation ``z`` ``(N, n)`` held in a solution ``w``."""
        n_samples, nx, m, _ = self.shape
        return np.asarray(w).reshape(n_samples, nx + m)[:, :nx].copy()


def _block_diag(blocks: np.ndarray) -> Any:
    """CSC block-diagonal matrix of ``(N, k, k)`` blocks, upper triangles only, zeros dropped."""
    import scipy.sparse as sp  # lazy: keeps `import ilc` cheap

    n, k, _ = blocks.shape
    off = (np.arange(n) * k)[:, None, None]
    rows = np.broadcast_to(off + np.arange(k)[None, :, None], blocks.shape)
    cols = np.broadcast_to(off + np.arange(k)[None, None, :], blocks.shape)
    keep = (rows <= cols) & (blocks != 0.0)
    mat = sp.coo_matrix((blocks[keep], (rows[keep], cols[keep])), shape=(n * k, n * k))
    return mat.tocsc()


def _coo(parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]], shape: tuple[int, int]) -> Any:
    import scipy.sparse as sp  # lazy: keeps `import ilc` cheap

    full = [np.broadcast_arrays(d, r, c) for d, r, c in parts]
    data = np.concatenate([f[0].ravel() for f in full])
    rows = np.concatenate([f[1].ravel() for f in full])
    cols = np.concatenate([f[2].ravel() for f in full])
    keep = data != 0.0
    return sp.coo_matrix((data[keep], (rows[keep], cols[keep])), shape=shape).tocsc()


def limit_rows(n_samples: int, limits: InputLimits) -> np.ndarray:
    """``(n_in, 3)`` int: sample, input and kind (0 amplitude, 1 rate) of every limit row."""
    j = np.arange(n_samples)
    box, rate = limits.box_inputs, limits.rate_inputs
    parts = [np.zeros((0, 3), dtype=int)]
    if box.size:
        jj, ii = np.meshgrid(j, box, indexing="ij")
        parts.append(np.stack([jj.ravel(), ii.ravel(), np.zeros(jj.size, int)], axis=1))
    if rate.size and n_samples > 1:
        jj, ii = np.meshgrid(j[:-1], rate, indexing="ij")
        parts.append(np.stack([jj.ravel(), ii.ravel(), np.ones(jj.size, int)], axis=1))
    return np.concatenate(parts)


def build_matrices(model: QPModel, limits: InputLimits) -> tuple[Any, Any, Any]:
    """``(P, A_eq, G)`` of the QP: they depend on the model and limits, not on ``e`` or ``u``."""
    n_samples, nx, m, _ = model.shape
    k = nx + m
    cd = np.concatenate([model.C, model.D], axis=2)  # (N, p, n + m)
    h = np.matmul(cd.transpose(0, 2, 1), np.matmul(model.Q, cd))  # (C D)^T Q (C D) per sample
    h[:, nx:, nx:] += model.R
    p_mat = _block_diag(h)
    # dynamics: row block j: z_j - A_{j-1} z_{j-1} - B_{j-1} du_{j-1} = 0 (j = 0: z_0 = 0)
    j = np.arange(n_samples)
    r_i = (j[:, None] * nx + np.arange(nx)[None, :])[:, :, None]  # (N, n, 1)
    eye = (np.ones((n_samples, nx, 1)), r_i, j[:, None, None] * k + np.arange(nx)[None, :, None])
    prev = (j[1:, None, None] - 1) * k
    a_part = (-model.A[:-1], r_i[1:], prev + np.arange(nx)[None, None, :])
    b_part = (-model.B[:-1], r_i[1:], prev + nx + np.arange(m)[None, None, :])
    a_eq = _coo([eye, a_part, b_part], (n_samples * nx, n_samples * k))
    g_rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    row = 0
    box = limits.box_inputs
    if box.size:
        rr = row + np.arange(n_samples * box.size)
        cc = (j[:, None] * k + nx + box[None, :]).ravel()
        g_rows.append((np.ones(rr.size), rr, cc))
        row += rr.size
    rate = limits.rate_inputs
    if rate.size and n_samples > 1:
        cnt = (n_samples - 1) * rate.size
        rr = row + np.arange(cnt)
        c1 = (j[1:, None] * k + nx + rate[None, :]).ravel()
        g_rows += [(np.ones(cnt), rr, c1), (-np.ones(cnt), rr, c1 - k)]
        row += cnt
    if g_rows:
        g_mat = _coo(g_rows, (row, n_samples * k))
    else:
        import scipy.sparse as sp  # lazy: keeps `import ilc` cheap

        g_mat = sp.csc_matrix((0, n_samples * k))
    return p_mat, a_eq, g_mat


def build_vectors(
    model: QPModel, limits: InputLimits, e: np.ndarray, u: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q, low, high)``: the linear term from the error ``e`` and the limit bounds from ``u``."""
    n_samples = model.shape[0]
    cd = np.concatenate([model.C, model.D], axis=2)
    q = -np.matmul(cd.transpose(0, 2, 1), (e @ model.Q)[:, :, None])[:, :, 0].reshape(-1)
    lows, highs = [], []
    box = limits.box_inputs
    if box.size:
        lows.append((limits.u_min[box][None, :] - u[:, box]).ravel())
        highs.append((limits.u_max[box][None, :] - u[:, box]).ravel())
    rate = limits.rate_inputs
    if rate.size and n_samples > 1:
        step = (u[1:, rate] - u[:-1, rate]).ravel()
        dmax = np.tile(limits.du_max[rate], n_samples - 1)
        lows.append(-dmax - step)
        highs.append(dmax - step)
    low = np.concatenate(lows) if lows else np.zeros(0)
    high = np.concatenate(highs) if highs else np.zeros(0)
    return q, low, high


def build_qp(model: QPModel, limits: InputLimits, e: np.ndarray, u: np.ndarray) -> SparseQP:
    """The whole QP of one step (:func:`build_matrices` and :func:`build_vectors`).

    Args:
        model: the checked model (:func:`qp_model`).
        limits: the input limits (:func:`ilc.limits.input_limits`).
        e: last trial's error ``(N, p)``.
        u: last trial's input ``(N, m)``.
    """
    p_mat, a_eq, g_mat = build_matrices(model, limits)
    q, low, high = build_vectors(model, limits, e, u)
    rows = limit_rows(model.shape[0], limits)
    zero = np.zeros(a_eq.shape[0])
    ones = np.ones(model.shape[2])
    return SparseQP(p_mat, q, a_eq, zero, g_mat, low, high, model.shape, rows, ones)
