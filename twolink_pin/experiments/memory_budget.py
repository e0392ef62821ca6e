r"""How much memory an experiment needs, estimated before it runs, and the budget it must fit.

An ILC run keeps every trial (:func:`ilc.run` records ``u``, ``y`` and ``e``, ``(N, nv)`` each),
the plant rolls out ``(N + 1, nv)`` trajectories, and the model-based law linearises the model
arm along each trial into ``(N, 2 nv, 2 nv)`` matrices. All of it grows with the samples per
trial ``N = horizon / dt``, so a tiny ``dt`` or a huge horizon asks for more memory than the
machine has: :func:`run_bytes` estimates it from ``N``, ``nv``, the trials and the law, so the
run can be refused with the estimate instead of dying in a ``MemoryError`` minutes later.

.. math::

    \text{bytes} \approx N \big(n_v (200 + 64 K) + c_\text{law}\, n_v^2\big)
        + [\text{lifted}]\; 40\,(N n_v)^2,

with ``K`` the trials, :math:`c_\text{law}` 400 B for ``model-based`` (the LTV model, its RK4
discretisation and the Riccati step), 320 B for ``norm-optimal`` (its Riccati gains) and 0 for
p/d/pd, and the lifted term for ``norm-optimal`` where :class:`ilc.NormOptimal` factors the
lifted ``G`` (``N nv <= 2000``). The coefficients bound what was measured (peak of
``tracemalloc`` and of the resident set, the paper arm and a UR5, N from 1000 to 200000) by
a margin of 1.1 to 2; the interpreter and the libraries take some 0.3 GiB more, not counted.
A sweep keeps every finished run too (:func:`sweep_record_bytes`), and each of its worker
processes takes :data:`WORKER_BYTES` of its own.

The budget (:func:`memory_budget`) is half the machine's memory (the smaller of the physical
memory and the cgroup limit) unless the environment variable ``TWOLINK_ILC_MEMORY_BUDGET``
sets it: bytes, or a number with ``K``, ``M``, ``G`` or ``T`` (powers of 1024), e.g. ``8G``.
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path

from twolink_pin.exceptions import InputError

__all__ = [
    "BUDGET_ENV",
    "BUDGET_FRACTION",
    "WORKER_BYTES",
    "format_size",
    "machine_memory",
    "memory_budget",
    "parse_size",
    "run_bytes",
    "sweep_record_bytes",
]

#: environment variable that overrides the default budget
BUDGET_ENV = "TWOLINK_ILC_MEMORY_BUDGET"
#: default budget: this fraction of :func:`machine_memory`
BUDGET_FRACTION = 0.5
#: budget when the machine's memory is unknown [bytes]
FALLBACK_BUDGET = 4 * 2**30
#: per sample and joint: rollout buffers, reference, working arrays [bytes]
BASE_BYTES = 200
#: per sample, joint and trial: ``u``, ``y``, ``e`` recorded, copied once at the end [bytes]
TRIAL_BYTES = 64
#: per sample and nv^2, by law: the model-based LTV model, the norm-optimal Riccati gains [bytes]
LAW_BYTES = {"model-based": 400, "norm-optimal": 320}
#: private memory of one pool worker before it runs anything [bytes] (measured: 75 MiB forked,
#: the interpreter, NumPy, Pinocchio and the compiled kernels loaded)
WORKER_BYTES = 128 * 2**20
#: ``ilc.NormOptimal`` factors the lifted ``G`` when ``N nv`` is at most this ...
LIFTED_MAX = 2000
#: ... with about this many bytes per entry of ``G`` (G, G^T Q, the normal matrix, its factor)
LIFTED_BYTES = 40
_UNITS = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


def run_bytes(n_samples: float, nv: int, trials: int, law: str) -> float:
    """Estimated peak memory of one ILC run [bytes] (see the module docstring).

    Args:
        n_samples: samples per trial ``N`` (a float, so an absurd ``horizon / dt`` stays finite
            or ``inf`` instead of overflowing).
        nv: joints of the arm.
        trials: maximum trials (all assumed recorded).
        law: the law's name (``"p"``, ``"d"``, ``"pd"``, ``"norm-optimal"``, ``"model-based"``).
    """
    n = float(n_samples)
    per_sample = nv * (BASE_BYTES + TRIAL_BYTES * float(trials)) + LAW_BYTES.get(law, 0) * nv**2
    total = n * per_sample
    if law == "norm-optimal" and n * nv <= LIFTED_MAX:
        total += LIFTED_BYTES * (n * nv) ** 2
    return total


def sweep_record_bytes(runs: float, trials: int, keys: int) -> float:
    """Estimated memory a sweep's process keeps for ``runs`` finished runs [bytes].

    Each run is an :class:`~twolink_pin.experiments.sweeps.Outcome` (two lists of ``trials``
    floats, the drawn ``keys`` parameters), held three times at the end (the outcomes, their
    ``sweep.json`` dictionary and its indented text): about ``5000 + 350 trials + 300 keys``
    bytes (measured with ``tracemalloc``: 4.9 KB at 2 trials and 1 key, 7.9 KB at 10 and 3,
    21 KB at 50 and 6).
    """
    return float(runs) * (5000.0 + 350.0 * float(trials) + 300.0 * float(keys))


def machine_memory() -> int | None:
    """The memory this process may use [bytes]: physical memory, or the cgroup limit if lower;
    ``None`` when unknown."""
    sizes: list[int] = []
    with contextlib.suppress(AttributeError, OSError, ValueError):  # not POSIX: unknown
        sizes.append(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    for limit in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(limit).read_text().strip()
        except OSError:
            continue
        if text.isdigit() and 0 < int(text) < 2**62:
            sizes.append(int(text))
    sizes = [s for s in sizes if s > 0]
    return min(sizes) if sizes else None


def parse_size(text: str, name: str = BUDGET_ENV) -> int:
    """``"8G"`` -> ``8 * 2**30``: bytes, or a number with ``K``, ``M``, ``G``, ``T`` (powers of
    1024; a trailing ``B`` or ``iB`` is allowed).

    Raises:
        InputError: not such a size, or not > 0 (named ``name``).
    """
    body = text.strip().upper().removesuffix("B").removesuffix("I")
    unit = body[-1:] if body[-1:] in _UNITS else ""
    try:
        value = float(body[: len(body) - len(unit)]) * _UNITS[unit]
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 1):
        raise InputError(
            f"{name}: expected a size in bytes, e.g. 8G or 500M (K, M, G, T: powers of 1024), "
            f"got {text!r}",
            name,
        )
    return int(value)


def memory_budget() -> tuple[int, str]:
    """``(budget [bytes], where it comes from)``, e.g. ``(13_500_000_000, "half of this
    machine's 25.2 GiB")``.

    Raises:
        InputError: :data:`BUDGET_ENV` is set to something that is not a size.
    """
    env = os.environ.get(BUDGET_ENV, "").strip()
    if env:
        return parse_size(env), f"{BUDGET_ENV}={env}"
    total = machine_memory()
    if total is None:  # pragma: no cover - every Linux has sysconf
        return FALLBACK_BUDGET, f"the default for a machine of unknown memory; set {BUDGET_ENV}"
    return int(total * BUDGET_FRACTION), f"half of this machine's {format_size(total)}"


def format_size(n_bytes: float) -> str:
    """``1.5 * 2**30`` -> ``"1.5 GiB"`` (``"1e+300 bytes"`` beyond the units; ``inf`` as ``"an
    unbounded amount"``)."""
    if not math.isfinite(n_bytes):
        return "an unbounded amount"
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n_bytes >= size:
            value = n_bytes / size
            if unit == "TiB" and value >= 1e4:
                return f"{n_bytes:.3g} bytes"
            return f"{value:.3g} {unit}"
    return f"{n_bytes:.0f} bytes"
