"""Whether the compiled kernels are in numba's on-disk cache, for the line a first run prints.

numba compiles the kernels on their first call and caches them next to their modules
(``__pycache__/<module>.<function>-<line>.py<ver>.nbi``, or under ``NUMBA_CACHE_DIR``); on a
new machine that takes about 20 s, during which a command would otherwise say nothing.
:func:`kernels_cached` looks for the rollout kernel's index file without importing numba.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["NOTICE", "kernels_cached"]

#: the line printed (on a terminal) before the first compile
NOTICE = "compiling the simulation kernels, once per machine (about 20 s)"


def kernels_cached() -> bool:
    """Whether numba's cache holds the rollout kernel (``rk4_numba.rollout``)."""
    pattern = "rk4_numba.rollout-*.nbi"
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        return any(Path(root).rglob(pattern))
    return any((Path(__file__).resolve().parent / "__pycache__").glob(pattern))
