"""Refuse experiments that cannot fit in memory, naming the estimate, the budget and the knob.

:meth:`ILCSetup.check_size <twolink_pin.experiments.setup.ILCSetup.check_size>` (a run) and
:func:`check_sweep_size` (a sweep: its workers' runs and the runs it keeps) compare the
estimates of :mod:`twolink_pin.experiments.memory_budget` with its budget. Each message names the
argument to change; ``names`` maps the arguments to what the caller calls them (the CLI passes
its flags, so ``twolink-ilc run --dt 1e-7`` is told to raise ``--dt``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Protocol

from twolink_pin.exceptions import InputError
from twolink_pin.experiments.memory_budget import (
    BUDGET_ENV,
    WORKER_BYTES,
    format_size,
    memory_budget,
    run_bytes,
    sweep_record_bytes,
)

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.experiments.law_spec import LawSpec


class SizedExperiment(Protocol):
    """What a size check reads of an experiment (:class:`~twolink_pin.ILCSetup` is one)."""

    @property
    def horizon(self) -> float: ...

    @property
    def dt(self) -> float: ...

    @property
    def trials(self) -> int: ...

    @property
    def law(self) -> LawSpec: ...


__all__ = ["check_grid", "check_run_size", "check_sweep_size"]

#: the set-up's defaults, against which the argument that grew the run most is found
_DEFAULTS = {"horizon": 8.0, "dt": 1e-3, "trials": 10}


def _samples(n: float) -> str:
    return f"{n:,.0f}" if n < 1e7 else f"{n:.3g}"


def check_grid(horizon: float, dt: float) -> None:
    """Raise unless ``horizon`` and ``dt`` are finite numbers whose ratio (the samples per
    trial) is finite too.

    Raises:
        InputError: naming ``dt`` (and ``horizon``).
    """
    for name, x in (("horizon", horizon), ("dt", dt)):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise InputError(
                f"{name}: expected a finite number [s], got {x!r} (horizon, dt = {horizon!r}, "
                f"{dt!r})",
                name,
            )
    if dt > 0 and not math.isfinite(horizon / dt):
        raise InputError(
            f"dt: horizon / dt = {horizon:g} s / {dt:g} s is not a finite number of samples; "
            "raise dt or shorten horizon",
            "dt",
        )


def _over(need: float, budget: int, source: str) -> str:
    return (
        f"needs about {format_size(need)}, over the memory budget of {format_size(budget)} "
        f"({source}; set {BUDGET_ENV}, e.g. to 16G, to change it)"
    )


def check_run_size(
    setup: SizedExperiment, nv: int, names: Mapping[str, str] | None = None
) -> float:
    """Raise if one run of ``setup`` on an arm of ``nv`` joints exceeds the memory budget.

    Args:
        setup: the experiment.
        nv: joints of the arm.
        names: display names of ``dt``, ``horizon``, ``trials`` (default: the same).

    Returns:
        The estimate [bytes].

    Raises:
        InputError: over the budget; the message starts with (and ``argument`` is) whichever
            of ``dt``, ``horizon`` or ``trials`` grew the run most against the defaults.
    """
    name = {k: k for k in _DEFAULTS} | dict(names or {})
    n = setup.horizon / setup.dt
    need = run_bytes(n, nv, setup.trials, setup.law.name)
    budget, source = memory_budget()
    if need <= budget:
        return need
    growth = {
        "dt": _DEFAULTS["dt"] / setup.dt,
        "horizon": setup.horizon / _DEFAULTS["horizon"],
        "trials": setup.trials / _DEFAULTS["trials"],
    }
    blame = max(growth, key=growth.__getitem__)
    if blame == "trials":
        per_trial = run_bytes(n, nv, 1, setup.law.name) - run_bytes(n, nv, 0, setup.law.name)
        fit = (budget - run_bytes(n, nv, 0, setup.law.name)) / per_trial
        fix = (
            f"at most about {max(int(fit), 0):,} trials fit: lower {name['trials']} (or raise "
            f"{name['dt']}, or shorten {name['horizon']})"
        )
    else:
        fit = budget / (need / n)
        fix = (
            f"at most about {_samples(fit)} samples fit: raise {name['dt']} or shorten "
            f"{name['horizon']} (or lower {name['trials']})"
        )
    raise InputError(
        f"{name[blame]}: a run of N = {name['horizon']} / {name['dt']} = {setup.horizon:g} s / "
        f"{setup.dt:g} s = {_samples(n)} samples on {nv} joints, {setup.trials} trials of law "
        f"{setup.law.name!r}, {_over(need, budget, source)}; {fix}",
        name[blame],
    )


def check_sweep_size(
    setup: SizedExperiment,
    nv: int,
    *,
    runs: int,
    keys: int,
    workers: int,
    laws: list[str],
    names: Mapping[str, str] | None = None,
) -> float:
    """Raise if a sweep of ``runs`` runs, ``workers`` at a time, exceeds the memory budget.

    The sweep's process keeps every finished run (:func:`~twolink_pin.experiments.memory_budget.
    sweep_record_bytes`) and its workers each hold one run of the largest law
    (:func:`~twolink_pin.experiments.memory_budget.run_bytes`) besides their own
    :data:`~twolink_pin.experiments.memory_budget.WORKER_BYTES`.

    Args:
        setup: the base experiment.
        nv: joints of the arm.
        runs: runs in all (samples times laws).
        keys: parameters drawn per arm.
        workers: runs at a time (0: runs go elsewhere, e.g. a cluster, and only the records
            count).
        laws: the law names.
        names: display names of ``samples``, ``workers``, ``trials``, ``dt``, ``horizon``.

    Returns:
        The estimate [bytes].

    Raises:
        InputError: over the budget, naming ``samples`` (the records dominate) or ``workers``.
    """
    name = {k: k for k in ("samples", "workers", *_DEFAULTS)} | dict(names or {})
    n = setup.horizon / setup.dt
    per_run = max(run_bytes(n, nv, setup.trials, law) for law in laws) + WORKER_BYTES
    records = sweep_record_bytes(runs, setup.trials, keys)
    need = records + workers * per_run
    budget, source = memory_budget()
    if need <= budget:
        return need
    if records >= workers * per_run:
        per = sweep_record_bytes(1, setup.trials, keys)
        raise InputError(
            f"{name['samples']}: {runs:,} runs ({len(laws)} law{'s' * (len(laws) > 1)}) of "
            f"{setup.trials} trials "
            f"each, kept for the summary, {_over(need, budget, source)}; at most about "
            f"{max(int((budget - workers * per_run) / per), 0):,} runs fit: lower "
            f"{name['samples']} or {name['trials']}",
            name["samples"],
        )
    raise InputError(
        f"{name['workers']}: a sweep of {workers} workers each running N = {_samples(n)} "
        f"samples on {nv} joints ({format_size(per_run)} per worker and run) "
        f"{_over(need, budget, source)}; use fewer "
        f"{name['workers']}, or shorter runs ({name['dt']}, {name['horizon']}, "
        f"{name['trials']})",
        name["workers"],
    )
