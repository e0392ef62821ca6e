r"""How much memory an ILC run needs, estimated before anything is allocated, and its budget.

:func:`ilc.run` copies the reference and the first input, keeps every trial's ``u``, ``y`` and
``e`` (stacked once more at the end), and the law's :meth:`~ilc.LearningLaw.setup` may build
lifted matrices of ``(N p) x (N m)`` entries (:class:`ilc.NormOptimal`'s lifted method,
:class:`ilc.ModelInverse`). With ``N`` samples, ``m`` inputs, ``p`` outputs, ``n`` plant states
and ``K = max_trials``:

.. math::

    \text{bytes} \approx 8 N \big(8 (m + p) + n + 2 K (m + 2 p)\big)
        + \text{law.setup\_bytes}(N, m, p, n)

(the first term: the run's working copies and the plant's state trajectory; the second the
trial record, every trial assumed recorded). Measured with ``tracemalloc`` (peak of a run on a
two-state LinearPlant, m = p = 1, 5 trials): PType at N = 10^6 266 MB vs 384 MB estimated,
NormOptimal lifted at N = 1500 90 vs 109 MB, Riccati at N = 2 10^4 6.0 vs 10.6 MB,
ModelInverse at N = 1000 48 vs 60 MB, Gradient at N = 10^4 2.7 vs 3.8 MB. The interpreter and
the libraries are not counted. :func:`check_run_size` refuses a run over the
budget with both numbers, naming the argument whose term is the largest (``plant`` for the
samples, ``max_trials`` for the record, ``law`` for its matrices).

The budget (:func:`memory_budget`) is half the machine's memory (the smaller of the physical
memory and the cgroup limit) unless the environment variable ``TWOLINK_ILC_MEMORY_BUDGET``
sets it: bytes, or a number with ``K``, ``M``, ``G`` or ``T`` (powers of 1024), e.g. ``8G``.
The same rules (and variable) hold for the ``twolink_pin`` experiments, which use these
functions.
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path
from typing import Any

from ilc.exceptions import ILCValueError, MemoryBudgetError

__all__ = [
    "BUDGET_ENV",
    "BUDGET_FRACTION",
    "check_run_size",
    "format_size",
    "machine_memory",
    "memory_budget",
    "parse_size",
    "run_bytes",
]

#: environment variable that overrides the default budget
BUDGET_ENV = "TWOLINK_ILC_MEMORY_BUDGET"
#: default budget: this fraction of :func:`machine_memory`
BUDGET_FRACTION = 0.5
#: budget when the machine's memory is unknown [bytes]
FALLBACK_BUDGET = 4 * 2**30
#: working copies per sample and signal (reference, input, output, error, masks, the law's) [-]
WORK_COPIES = 8
_UNITS = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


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
        ILCValueError: not such a size, or not > 0 (named ``name``).
    """
    body = text.strip().upper().removesuffix("B").removesuffix("I")
    unit = body[-1:] if body[-1:] in _UNITS else ""
    try:
        value = float(body[: len(body) - len(unit)]) * _UNITS[unit]
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 1):
        raise ILCValueError(
            f"{name}: expected a size in bytes, e.g. 8G or 500M (K, M, G, T: powers of 1024), "
            f"got {text!r}",
            name,
        )
    return int(value)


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


def memory_budget() -> tuple[int, str]:
    """``(budget [bytes], where it comes from)``, e.g. ``(13_500_000_000, "half of this
    machine's 25.2 GiB")``.

    Raises:
        ILCValueError: :data:`BUDGET_ENV` is set to something that is not a size.
    """
    env = os.environ.get(BUDGET_ENV, "").strip()
    if env:
        return parse_size(env), f"{BUDGET_ENV}={env}"
    total = machine_memory()
    if total is None:  # pragma: no cover - every Linux has sysconf
        return FALLBACK_BUDGET, f"the default for a machine of unknown memory; set {BUDGET_ENV}"
    return int(total * BUDGET_FRACTION), f"half of this machine's {format_size(total)}"


def run_bytes(n: int, m: int, p: int, states: int, max_trials: int) -> tuple[float, float]:
    """``(working bytes, trial-record bytes)`` of :func:`ilc.run` without the law's own
    matrices (see the module docstring); floats, so an absurd size stays finite or ``inf``."""
    work = 8.0 * float(n) * (WORK_COPIES * (m + p) + states)
    record = 8.0 * float(n) * 2.0 * float(max_trials) * (m + 2 * p)
    return work, record


def check_run_size(plant: Any, law: Any, max_trials: int, max_bytes: float | None = None) -> None:
    """Raise unless :func:`ilc.run` of ``law`` on ``plant`` for ``max_trials`` trials fits the
    memory budget; called before anything of the run's size is allocated.

    Args:
        plant: the :class:`ilc.Plant` (``n_samples``, ``n_inputs``, ``n_outputs``; the
            ``n_states`` of a state-space plant, when it has them).
        law: the :class:`ilc.LearningLaw` (its :meth:`~ilc.LearningLaw.setup_bytes`).
        max_trials: trials at most (all assumed recorded).
        max_bytes: the budget [bytes]; ``None``: :func:`memory_budget`.

    Raises:
        MemoryBudgetError: the estimate is over the budget (``argument``: ``plant``,
            ``max_trials`` or ``law``, whichever asks for the most; ``needed`` and ``budget``
            in bytes).
        ILCValueError: ``max_bytes`` not > 0, or :data:`BUDGET_ENV` not a size.
    """
    if max_bytes is None:
        budget, source = memory_budget()
    else:
        if isinstance(max_bytes, bool) or not isinstance(max_bytes, (int, float)):
            raise ILCValueError(f"max_bytes: expected a number > 0, got {max_bytes!r}", "max_bytes")
        if not max_bytes > 0:
            raise ILCValueError(f"max_bytes: expected a number > 0, got {max_bytes!r}", "max_bytes")
        budget, source = int(min(max_bytes, 2.0**62)), "max_bytes"
    n, m, p = int(plant.n_samples), int(plant.n_inputs), int(plant.n_outputs)
    states = getattr(plant, "n_states", 0)
    states = states if isinstance(states, int) and not isinstance(states, bool) else 0
    work, record = run_bytes(n, m, p, states, max_trials)
    own = float(law.setup_bytes(n, m, p, states))
    need = work + record + own
    if need <= budget:
        return
    argument = max((work, "plant"), (record, "max_trials"), (own, "law"))[1]
    advice = {
        "plant": "use fewer samples (plant.with_samples(N), a shorter horizon or a larger dt)",
        "max_trials": "use fewer max_trials (every trial's u, y and e are kept)",
        "law": f"use a law without lifted matrices for N = {n} (e.g. NormOptimal(method="
        "'riccati') or ilc.Gradient)",
    }[argument]
    raise MemoryBudgetError(
        f"{argument}: ilc.run needs about {format_size(need)} for N = {n} samples (m = {m}, "
        f"p = {p}) and max_trials = {max_trials} (working arrays {format_size(work)}, trial "
        f"record {format_size(record)}, the law's matrices {format_size(own)}), over the "
        f"memory budget of {format_size(budget)} ({source}); {advice}, or raise the budget "
        f"(max_bytes, or the environment variable {BUDGET_ENV}, e.g. 16G)",
        argument,
        needed=need,
        budget=budget,
    )
