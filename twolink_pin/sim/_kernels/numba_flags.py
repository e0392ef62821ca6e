"""numba options shared by the compiled kernels (the rollout's and the linearisation's).

:data:`FASTMATH` is the kernels' fast-math set: contraction into FMA, reciprocal and
reassociation, signed zeros ignored; never ``nnan``/``ninf`` (divergence is detected by
non-finite values). :data:`ALLOC` (caching, the NumPy error model: a division by zero gives
inf or NaN, no exception branch, and that set) is for kernels that allocate; :data:`NO_ALLOC`
for functions that allocate nothing and only read and
write arrays they are given: the same, and it switches off numba's reference
counting of the arrays they touch where this numba has the switch (``_nrt``); the counting is
an atomic operation per array view and cost about a sixth of the time of the forward dynamics
of a 6-7 joint arm. Imported by the kernels only (it imports numba's target options).
"""

from __future__ import annotations

from typing import Any

FASTMATH = {"contract", "arcp", "nsz", "reassoc"}


def _no_refcount() -> dict[str, Any]:
    """``{"_nrt": False}`` where numba's CPU target has the option, else ``{}``."""
    try:
        from numba.core.cpu import CPUTargetOptions
    except ImportError:  # pragma: no cover - another numba layout
        return {}
    return {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}


#: options of :func:`numba.njit` for kernels that allocate: cached, NumPy error model, fast math
ALLOC: dict[str, Any] = {"cache": True, "error_model": "numpy", "fastmath": FASTMATH}

#: options of :func:`numba.njit` for functions that allocate nothing
NO_ALLOC: dict[str, Any] = {
    "cache": True, "error_model": "numpy", "fastmath": FASTMATH, **_no_refcount(),
}  # fmt: skip
