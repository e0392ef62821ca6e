"""The norm-optimal step on an LTI or LTV model: :func:`norm_optimal_step`, one entry point whose
``method=`` picks the back end.

.. math::

    du = \\arg\\min_{du} \\|e - G\\, du\\|_Q^2 + \\|du\\|_R^2 = (G^T \\bar Q G + \\bar R)^{-1}
    G^T \\bar Q\\, e,

``G`` the lifted matrix of ``z_{j+1} = A_j z_j + B_j du_j``, ``y_j = C_j z_j``, ``z_0 = 0``. A
``mask`` ``(N, p)`` leaves output samples out of the cost: ``C_j`` becomes ``D_j C_j``,
``D_j = diag(mask_j)`` (and ``e_j`` becomes ``D_j e_j``).

The back ends, named as the linearisation's ``method=`` names its own
(:func:`twolink_pin.learning.ltv.linearize_trial`: ``"auto"``, ``"numba"``, and the uncompiled
path):

- ``"numba"``: the Riccati recursion compiled (:mod:`ilc._riccati_numba`), for a constant ``C``
  ``(p, n)`` or one per sample; O(N n^3) time, O(N n m) memory, well under a microsecond per
  sample of a two-link arm. numba is imported on its first call.
- ``"riccati"``: the same recursion in NumPy (:mod:`ilc.riccati`), any ``C``; its Python loop
  costs tens of microseconds per sample.
- ``"lifted"``: the closed form above, with ``G`` formed (:func:`lifted_matrix`): O((N m)^2)
  memory, so for ``N <= LIFTED_MAX_SAMPLES`` only (short horizons and tests).
- ``"auto"`` (default): ``"numba"``.

All three give the same step to rounding (``tests/ilc/test_optimal_step.py``, on random LTV
models, masked and unmasked, against each other and the lifted closed form).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ILCValueError, NonFiniteError, ShapeError
from ilc.riccati import check_model, norm_optimal_apply, norm_optimal_gains

StepMethod = Literal["auto", "numba", "riccati", "lifted"]
STEP_METHODS: tuple[StepMethod, ...] = ("auto", "numba", "riccati", "lifted")

#: longest horizon [samples] ``method="lifted"`` accepts (it forms an ``(N p, N m)`` matrix)
LIFTED_MAX_SAMPLES = 2000


def lifted_matrix(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """The lifted matrix ``G`` ``(N p, N m)`` of an LTV model, ``vec(y) = G vec(du)``.

    Rows are ``(j, output)`` pairs and columns ``(j, input)`` pairs, both time-major:
    ``G[j p + a, k m + b] = (C_j A_{j-1} ... A_{k+1} B_k)[a, b]`` for ``j > k``, zero otherwise.

    Args:
        A: ``(N, n, n)`` state matrices.
        B: ``(N, n, m)`` input matrices.
        C: ``(N, p, n)`` output matrices.
    """
    n, nx, nu = B.shape
    ny = C.shape[1]
    # column block k holds the propagated effect of input k; stepping all blocks at once costs
    # one (n, n) @ (n, N m) product per sample
    prop = np.zeros((nx, n * nu))
    g = np.zeros((n * ny, n * nu))
    for t in range(n):
        g[t * ny : (t + 1) * ny] = C[t] @ prop
        prop = A[t] @ prop
        prop[:, t * nu : (t + 1) * nu] = B[t]
    return g


def _lifted_step(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, q: np.ndarray, r: np.ndarray, e: np.ndarray
) -> np.ndarray:
    n, nu = b.shape[0], b.shape[2]
    if n > LIFTED_MAX_SAMPLES:
        raise ILCValueError(
            f"method: 'lifted' forms a ({n * c.shape[1]}, {n * nu}) matrix; expected N <= "
            f"{LIFTED_MAX_SAMPLES}, got N = {n} (use method='auto')",
            "method",
        )
    g = lifted_matrix(a, b, c)
    gtq = (g.reshape(n, c.shape[1], n * nu).transpose(2, 0, 1) @ q).reshape(n * nu, -1)
    lhs = gtq @ g + np.kron(np.eye(n), r)
    return np.asarray(np.linalg.solve(lhs, gtq @ e.reshape(-1))).reshape(n, nu)


def norm_optimal_step(
    A: Any,
    B: Any,
    C: Any,
    Q: Any,
    R: Any,
    e: Any,
    *,
    mask: Any = None,
    method: StepMethod = "auto",
) -> np.ndarray:
    """The norm-optimal input change for error ``e`` on a (possibly time-varying) model.

    A law calling it every trial on the same LTI model should keep the Riccati gains instead
    (:func:`ilc.riccati.norm_optimal_gains`, as :class:`ilc.NormOptimal` does).

    Args:
        A: state matrix ``(n, n)`` or per sample ``(N, n, n)`` (discrete time).
        B: input matrix ``(n, m)`` or ``(N, n, m)``.
        C: output matrix ``(p, n)`` or ``(N, p, n)`` (no feedthrough).
        Q: error weight ``(p, p)``, symmetric positive semi-definite.
        R: input-change weight ``(m, m)``, symmetric positive definite.
        e: last trial's error ``(N, p)``; its length is the horizon N.
        mask: ``(N, p)`` bool, the output samples in the cost (default all).
        method: the back end, ``"auto"`` (default), ``"numba"``, ``"riccati"`` or ``"lifted"``
            (see the module docstring).

    Returns:
        ``du`` ``(N, m)`` minimising ``||e - G du||_Q^2 + ||du||_R^2``.

    Raises:
        ShapeError: a matrix, ``e`` or ``mask`` of the wrong shape (a sequence not of length N
            included).
        NonFiniteError: NaN/inf in an argument, or a model or error so large that the sweep or
            the step overflows (naming ``A``, or ``e`` when only the step does).
        ILCValueError: ``Q`` not symmetric positive semi-definite, ``R`` not symmetric positive
            definite, an unknown method, ``"lifted"`` over :data:`LIFTED_MAX_SAMPLES`
            samples.
    """
    method = v.as_choice("method", method, STEP_METHODS)  # type: ignore[assignment]
    e = v.finite_array("e", e, ndim=2)
    n = e.shape[0]
    if n == 0:
        raise ShapeError(f"e: expected at least one sample (N >= 1), got shape {e.shape}", "e")
    a, b, c, q, r = check_model(A, B, C, Q, R, n)
    if e.shape[1] != c.shape[1]:
        raise ShapeError(f"e: expected shape ({n}, {c.shape[1]}) (N, p), got {e.shape}", "e")
    m = _mask(mask, e.shape)
    if method == "auto":
        method = "numba"
    with np.errstate(all="ignore"):  # overflow is checked below and reported as an error
        if method == "numba":
            from ilc._riccati_numba import masked_riccati_step  # lazy: numba loads on first use

            c_n = c[0] if np.ndim(C) == 2 else c
            du = masked_riccati_step(a, b, c_n, np.ones(e.shape, bool) if m is None else m, q, r, e)
        else:
            if m is not None:
                c, e = m[:, :, None] * c, e * m
            back_end = _lifted_step if method == "lifted" else _riccati
            du = back_end(a, b, c, q, r, e)
        if not np.all(np.isfinite(du)):
            if method == "numba" and m is not None:
                c, e = m[:, :, None] * c, e * m
            _overflow(a, b, c, q, r, e, (A, B, C))
    return du


def _riccati(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, q: np.ndarray, r: np.ndarray, e: np.ndarray
) -> np.ndarray:
    """The NumPy back end: the sweep, then the two passes (NaN where the sweep overflowed)."""
    gains = norm_optimal_gains(a, b, c, q, r, e.shape[0])
    if not all(np.all(np.isfinite(x)) for x in (gains.K, gains.F, gains.Acl_T)):
        return np.full(gains.K.shape[:2], np.nan)
    return norm_optimal_apply(gains, e)


def _mask(mask: Any, shape: tuple[int, ...]) -> np.ndarray | None:
    """``mask`` as an ``(N, p)`` bool array, or None for all samples."""
    if mask is None:
        return None
    arr = np.asarray(mask)
    if arr.shape != shape or arr.dtype != bool:
        raise ShapeError(f"mask: expected a bool array of shape {shape}, got {arr.shape}", "mask")
    return arr


def _overflow(
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    q: np.ndarray,
    r: np.ndarray,
    e: np.ndarray,
    given: tuple[Any, ...],
) -> None:
    """Raise the :class:`NonFiniteError` of a step that overflowed: naming ``A`` when the
    error-independent sweep does, else ``e``."""
    gains = norm_optimal_gains(a, b, c, q, r, e.shape[0])
    if all(np.all(np.isfinite(x)) for x in (gains.K, gains.F, gains.Acl_T)):
        raise NonFiniteError(
            f"e: expected an error the finite Riccati gains map to a finite step, got NaN/inf "
            f"from e with entries up to {float(np.abs(e).max()):.3g}; rescale e or the model",
            "e",
        )
    peak = max(float(np.abs(np.asarray(x, dtype=float)).max(initial=0.0)) for x in given)
    raise NonFiniteError(
        f"A: expected a model whose Riccati sweep stays finite, got NaN/inf gains from A, B, "
        f"C with entries up to {peak:.3g} over N = {e.shape[0]} samples; rescale the model "
        f"(or Q, R) or shorten the horizon",
        "A",
    )
