"""Sample time and zero-order-hold discretisation of a continuous LTI system (private).

.. math::

    A_d = e^{A\\, dt}, \\qquad B_d = \\int_0^{dt} e^{A s}\\, ds\\, B,
    \\qquad \\begin{bmatrix} A_d & B_d \\\\ 0 & I \\end{bmatrix}
    = \\exp\\left(\\begin{bmatrix} A & B \\\\ 0 & 0 \\end{bmatrix} dt\\right).

Both refuse what would leave the floating-point range (:class:`ilc.NonFiniteError`, no
warning): a sample time outside :data:`DT_RANGE`, or a system that grows past 1e308 in one
sample.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import NonFiniteError

#: Sample times [s] accepted: within it ``dt^2`` and ``1 / dt^2`` are normal floats, so the
#: lifted products (``G^T G`` ~ ``dt^2``) and difference quotients (``e / dt``) stay in range.
DT_RANGE = (1e-150, 1e150)


def sample_time(dt: Any) -> float:
    """A sample time [s]: a finite number > 0 within :data:`DT_RANGE`.

    Raises:
        ILCValueError: not a finite number > 0.
        NonFiniteError: outside :data:`DT_RANGE`.
    """
    x = v.positive("dt", dt)
    if not DT_RANGE[0] <= x <= DT_RANGE[1]:
        raise NonFiniteError(
            f"dt: expected a sample time in [{DT_RANGE[0]:g}, {DT_RANGE[1]:g}] s (beyond it "
            f"dt^2 or 1/dt^2, used by the lifted laws and the difference quotients, leaves the "
            f"floating-point range), got {x:g}",
            "dt",
        )
    return x


def discretise(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold ``(A_d, B_d)`` of ``(A, B)`` at ``dt`` [s], by one matrix exponential.

    Raises:
        NonFiniteError: ``e^{A dt}`` overflows (naming ``dt`` when it is further from 1 s in
            orders of magnitude than ``max |A|`` is from 1, else ``A``); no warning is issued.
    """
    n, m = b.shape
    blk = np.zeros((n + m, n + m))
    with np.errstate(all="ignore"):
        blk[:n, :n], blk[:n, n:] = a * dt, b * dt
    import scipy.linalg  # lazy: keeps `import ilc` cheap

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # overflow is reported below, as an error
        e = scipy.linalg.expm(blk) if np.all(np.isfinite(blk)) else np.full_like(blk, np.nan)
    if not np.all(np.isfinite(e)):
        peak = max(float(np.abs(a).max(initial=0.0)), float(np.abs(b).max(initial=0.0)))
        blame = "dt" if abs(np.log10(dt)) > np.log10(max(peak, 1.0)) else "A"
        raise NonFiniteError(
            f"{blame}: expected a finite zero-order-hold discretisation e^(A dt), got NaN/inf "
            f"for max |A|, |B| = {peak:.3g} and dt = {dt:g} s (the continuous system grows "
            f"by more than 1e308 in one sample); use a smaller dt or a stable A",
            blame,
        )
    return e[:n, :n], e[:n, n:]
