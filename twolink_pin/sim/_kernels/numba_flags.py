"""numba options shared by the compiled kernels (the rollout's and the linearisation's).

:func:`kernel_options` makes them: cached, the NumPy error model (a division by zero gives inf or
NaN, no exception branch), and either the rollout's fast-math set :data:`FASTMATH` (contraction
into FMA, reciprocals, reassociation, signed zeros ignored; never ``nnan``/``ninf``: divergence
is detected by non-finite values) or FMA contraction alone (:data:`FMA`). With the whole set the
last bits of a result depend on how numba compiled the function, and a fresh compile and numba's
on-disk cache do not always agree: a UR5 rollout differs in the last bits between the first
process on a machine and the later ones. The linearisation kernels are compiled with :data:`FMA`
only (:data:`REPRODUCIBLE`, :data:`REPRODUCIBLE_NO_ALLOC`), which gave the same bits fresh and
from the cache (the Riccati step has no fast math at all), so that a model-based run gives the
same bits in every process: a sweep on a process pool equals the same sweep on threads, as
``tests/experiments/test_sweep.py`` requires, also on a cold cache.

A function that allocates nothing and only reads and writes arrays it is given is compiled
without numba's reference counting where this numba has the switch (``_nrt``): the counting is
an atomic operation per array view and cost about a sixth of the time of the forward dynamics
of a 6-7 joint arm (:data:`FAST_NO_ALLOC`, :data:`REPRODUCIBLE_NO_ALLOC`). Imported by the
kernels only (it imports numba's target options).
"""

from __future__ import annotations

from typing import Any

FASTMATH = {"contract", "arcp", "nsz", "reassoc"}
#: fused multiply-add contraction only
FMA = {"contract"}


def _no_refcount() -> dict[str, Any]:
    """``{"_nrt": False}`` where numba's CPU target has the option, else ``{}``."""
    try:
        from numba.core.cpu import CPUTargetOptions
    except ImportError:  # pragma: no cover - another numba layout
        return {}
    return {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}


def kernel_options(*, allocates: bool, fast_math: bool) -> dict[str, Any]:
    """Options of :func:`numba.njit`: cached, the NumPy error model, :data:`FASTMATH` or
    :data:`FMA`, and no reference counting for a function that allocates nothing."""
    options: dict[str, Any] = {"cache": True, "error_model": "numpy"}
    options["fastmath"] = FASTMATH if fast_math else FMA
    return options if allocates else {**options, **_no_refcount()}


#: the rollout's forward dynamics: fast math, no allocation
FAST_NO_ALLOC = kernel_options(allocates=False, fast_math=True)
#: kernels whose results must not depend on how numba compiled them (fresh or from its cache):
#: FMA only; ``REPRODUCIBLE_NO_ALLOC`` for those that allocate nothing
REPRODUCIBLE = kernel_options(allocates=True, fast_math=False)
REPRODUCIBLE_NO_ALLOC = kernel_options(allocates=False, fast_math=False)
