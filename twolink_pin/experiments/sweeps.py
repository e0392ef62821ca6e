"""Robustness sweeps: one ILC set-up over many true arms, against one model arm.

:func:`sweep` draws ``samples`` true arms uniformly from parameter ranges (Monte Carlo, seeded:
the same arms for every law, so laws are compared on the same draws), runs every law on every
arm, and reports per law the fraction of runs that converged, the trials they took to reach the
tolerance and the final RMS error (:class:`SweepResult`: a table, JSON, a plot).

Runs go through any :class:`concurrent.futures.Executor`: by default a process pool over the
local cores (forked on Linux, so a plain script works; its workers exit if this process dies:
:mod:`~twolink_pin.experiments.sweep_pool`); a Dask cluster's ``client.get_executor()`` works the
same and gives the same numbers. At most a few runs per worker are submitted at a time, several
per task on a cluster (:mod:`~twolink_pin.experiments.run_stream`). A run
that raises is reported as ``status="failed"`` with its law, parameters and error while the
others complete; each finished run is appended to a ``journal`` as it arrives
(:mod:`~twolink_pin.experiments.sweep_journal`), so a stopped sweep loses only the runs in flight
and ``resume=True`` runs only the others, with the same result.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from twolink_pin._io import atomic_write_text
from twolink_pin._validation import as_int, as_seed
from twolink_pin.exceptions import ExecutorLost, InputError
from twolink_pin.experiments.run_stream import stream_runs
from twolink_pin.experiments.setup import ILCSetup, LawSpec
from twolink_pin.experiments.sweep_journal import Journal, sweep_key
from twolink_pin.experiments.sweep_pool import (
    MAIN_GUARD_HINT,
    bootstrap_failure,
    check_not_bootstrapping,
    default_executor,
)
from twolink_pin.experiments.sweep_report import error_unit, plot_sweep, summarize, table
from twolink_pin.model.edits import check_names, parse_key


def check_ranges(ranges: Mapping[str, Sequence[float]]) -> dict[str, tuple[float, float]]:
    """Validated ``{name: (low, high)}``; ``low == high`` holds a parameter fixed.

    Names are edit keys (:mod:`twolink_pin.model.edits`), e.g. ``"m1"`` on the paper's
    arm, ``"payload@tool0"`` or ``"forearm_link.mass*"``; whether the robot has the links and
    frames they name is checked by :func:`sweep` (:func:`~twolink_pin.model.edits.
    check_names`).

    Raises:
        InputError: an unknown parameter, a non-finite bound, or ``low > high``.
    """
    out: dict[str, tuple[float, float]] = {}
    for name, bounds in ranges.items():
        parse_key(name, "ranges")
        if isinstance(bounds, (int, float)):
            bounds = (bounds, bounds)
        if len(bounds) != 2 or not all(math.isfinite(float(b)) for b in bounds):
            raise InputError(f"ranges[{name!r}]: expected finite (min, max), got {bounds!r}", name)
        low, high = float(bounds[0]), float(bounds[1])
        if low > high:
            raise InputError(
                f"ranges[{name!r}]: expected min <= max, got min {low:g} > max {high:g}", name
            )
        out[name] = (low, high)
    return out


def parse_range(text: str, name: str = "range") -> tuple[float, float]:
    """``"1.0:1.5"`` -> ``(1.0, 1.5)``; ``"1.2"`` -> ``(1.2, 1.2)``.

    Raises:
        InputError: not ``MIN:MAX`` finite numbers, or ``MIN > MAX``.
    """
    parts = text.split(":")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"--{name}: expected MIN:MAX numbers, got {text!r}", name) from None
    if len(values) not in (1, 2) or not all(math.isfinite(v) for v in values):
        raise InputError(f"--{name}: expected MIN:MAX numbers, got {text!r}", name)
    low, high = values[0], values[-1]
    if low > high:
        raise InputError(f"--{name}: expected MIN <= MAX, got {text!r} ({low:g} > {high:g})", name)
    return low, high


def sample_arms(
    ranges: Mapping[str, Sequence[float]], samples: int, seed: int | None = 0
) -> list[dict[str, float]]:
    """``samples`` parameter sets drawn uniformly from ``ranges`` (names in sorted order).

    Args:
        ranges: ``{name: (low, high)}`` of edit keys (see :func:`check_ranges`).
        samples: number of arms, >= 1.
        seed: seed of ``numpy.random.default_rng``.

    Returns:
        One ``{name: value}`` per arm.
    """
    checked = check_ranges(ranges)
    samples = as_int("samples", samples, minimum=1)
    rng = np.random.default_rng(as_seed("seed", seed))
    columns = {k: rng.uniform(*checked[k], size=samples) for k in sorted(checked)}
    return [{k: float(col[i]) for k, col in columns.items()} for i in range(samples)]


@dataclass
class Outcome:
    """One run of a sweep.

    Attributes:
        law: the law's name.
        index: the arm's index in the draw.
        params: the true arm's parameters.
        status: ``"converged"``, ``"max_trials"``, ``"diverged"`` or ``"failed"`` (raised).
        rms_error: RMS error per trial [rad; m on a prismatic joint, or the tool's per axis
            for a task-space law].
        max_error: max error per trial (the same unit).
        trials_to_tol: trials until the RMS error was below the tolerance, or ``None``.
        error: the exception of a failed run.
        wall_time_s: the run's wall time [s].
        tool_rms_mm: on a tool path (``setup.tool``), the tool's RMS distance to the path per
            trial [mm], from the true arm's link side (as ``twolink-ilc run`` reports it);
            empty otherwise.
        tool_max_mm: the same, the largest distance per trial [mm].
    """

    law: str
    index: int
    params: dict[str, float]
    status: str
    rms_error: list[float] = field(default_factory=list)
    max_error: list[float] = field(default_factory=list)
    trials_to_tol: int | None = None
    error: str | None = None
    wall_time_s: float = 0.0
    tool_rms_mm: list[float] = field(default_factory=list)
    tool_max_mm: list[float] = field(default_factory=list)

    @property
    def final_rms(self) -> float | None:
        """RMS error of the last trial [rad], ``None`` for a failed run."""
        return self.rms_error[-1] if self.rms_error else None


def run_one(setup: ILCSetup, index: int) -> Outcome:
    """Run ``setup`` (its true arm and law) and summarise it; the task a sweep distributes.
    On a tool path the tool errors of every trial are kept too
    (:class:`~twolink_pin.experiments.task_setup.ToolErrors`)."""
    from twolink_pin.experiments.task_setup import ToolErrors

    start = time.perf_counter()
    experiment = setup.resolve()
    tool = ToolErrors(setup, experiment.true_arm.model)
    result = experiment.run(tool if setup.tool is not None else None)
    rms = [float(x) for x in result.rms_error]
    below = [k for k, r in enumerate(rms) if r < setup.tol]
    return Outcome(
        law=setup.law.name, index=index, params=dict(setup.true_params), status=result.status,
        rms_error=rms, max_error=[float(x) for x in result.max_error],
        trials_to_tol=below[0] + 1 if below else None, wall_time_s=time.perf_counter() - start,
        tool_rms_mm=tool.rms[: len(rms)], tool_max_mm=tool.max[: len(rms)],
    )  # fmt: skip


@dataclass
class SweepResult:
    """Every run of a sweep, and its per-law summary.

    Attributes:
        setup: the base set-up (model arm, plant, reference, horizon...).
        laws: the law specifications, by name.
        ranges: the parameter ranges.
        samples: arms drawn.
        seed: the draw's seed.
        outcomes: one :class:`Outcome` per (law, arm), sorted by law then arm.
        resumed: how many of them came from the journal (``resume=True``), not from a run.
    """

    setup: ILCSetup
    laws: dict[str, LawSpec]
    ranges: dict[str, tuple[float, float]]
    samples: int
    seed: int | None
    outcomes: list[Outcome]
    resumed: int = 0

    def summary(self) -> dict[str, dict[str, Any]]:
        """Per law: runs, failures, fraction converged, trials to tolerance, final RMS."""
        return summarize(self.outcomes, list(self.laws))

    def failures(self) -> list[Outcome]:
        """The runs that raised, with their parameters and errors."""
        return [o for o in self.outcomes if o.status == "failed"]

    def units(self) -> dict[str, str]:
        """The unit of each law's ILC error: ``"rad"``, ``"m"`` (prismatic joints only, or a
        task-space law's tool position) or ``"rad or m"``
        (:func:`~twolink_pin.experiments.sweep_report.error_unit`)."""
        model = self.setup.model_arm().model
        return {name: error_unit(name, model) for name in self.laws}

    def table(self) -> str:
        """The summary as a fixed-width text table."""
        return table(self.summary(), self.setup.tol, self.units())

    def to_dict(self) -> dict[str, Any]:
        """Everything, JSON-ready."""
        base = self.setup.to_dict()
        base.pop("law")
        return {
            "setup": base,
            "laws": {name: asdict(spec) for name, spec in self.laws.items()},
            "ranges": {k: list(v) for k, v in self.ranges.items()},
            "samples": self.samples,
            "seed": self.seed,
            "summary": self.summary(),
            "outcomes": [asdict(o) for o in self.outcomes],
        }

    def to_json(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_dict` to ``path``."""
        return atomic_write_text(path, json.dumps(self.to_dict(), indent=2) + "\n")

    def plot(self, path: str | os.PathLike[str]) -> Path:
        """RMS error against trial of every run, one panel per law (a PNG)."""
        units = set(self.units().values())
        unit = units.pop() if len(units) == 1 else "rad or m"
        return plot_sweep(self.outcomes, list(self.laws), self.setup.tol, Path(path), unit)


def _specs(laws: Iterable[str | LawSpec]) -> dict[str, LawSpec]:
    specs: dict[str, LawSpec] = {}
    for law in laws:
        spec = law if isinstance(law, LawSpec) else LawSpec(str(law))
        specs[spec.name] = spec
    if not specs:
        raise InputError("laws: expected at least one law, got none", "laws")
    return specs


def sweep(
    setup: ILCSetup,
    ranges: Mapping[str, Sequence[float]],
    *,
    laws: Iterable[str | LawSpec] = ("model-based", "pd"),
    samples: int = 32,
    seed: int | None = 0,
    executor: Executor | None = None,
    progress: bool = True,
    journal: str | os.PathLike[str] | None = None,
    resume: bool = False,
) -> SweepResult:
    """Run every law of ``laws`` on ``samples`` true arms drawn from ``ranges``.

    Args:
        setup: the base set-up; its ``true_params`` are updated by each draw, its model arm,
            plant, reference, feedback, trials and tolerance are kept.
        ranges: ``{name: (min, max)}`` of edit keys (:mod:`~twolink_pin.model.edits`),
            e.g. ``{"m1": (1.0, 1.5), "payload": (0.0, 0.3)}`` on the paper's arm or
            ``{"payload@tool0": (0.0, 2.0), "forearm_link.mass*": (0.8, 1.2)}`` on a UR5.
        laws: law names or :class:`~twolink_pin.experiments.setup.LawSpec` objects.
        samples: arms drawn, >= 1.
        seed: seed of the draw.
        executor: any ``concurrent.futures.Executor`` (e.g. a Dask ``client.get_executor()``);
            default a process pool over the local cores, shut down afterwards. On Linux it
            forks (a plain script works); elsewhere, or when this process runs other threads,
            its workers re-import the main script, so call :func:`sweep` under
            ``if __name__ == "__main__":`` (without it a :class:`RuntimeError` says so).
        progress: show a tqdm progress bar.
        journal: the JSON-lines journal (:mod:`~twolink_pin.experiments.sweep_journal`): started
            afresh (a header naming the sweep), then each finished run appended as it arrives.
        resume: with ``journal``, keep the runs already in it (same sweep, same arms: refused
            otherwise) and run only the others; the result is that of an uninterrupted sweep.

    Returns:
        The :class:`SweepResult`.

    Raises:
        InputError: bad ranges (unknown parameter, a link or frame the robot lacks, min > max),
            samples, seed or laws; more runs than fit in memory (``argument="samples"``,
            :func:`~twolink_pin.experiments.size_check.check_sweep_size`); ``resume`` without a
            journal, or with the journal of another sweep (``argument="resume"``).
        RuntimeError: the default pool's workers could not start (a script without a
            ``__main__`` guard on a platform where the pool cannot fork).
        ExecutorLost: the executor can run nothing more (a Dask scheduler gone: the journal
            has every run finished until then).
    """
    from tqdm.auto import tqdm

    from twolink_pin.experiments.size_check import check_sweep_size

    checked = check_ranges(ranges)
    check_names(setup.robot, list(checked), setup.locked_joints, "ranges")
    specs = _specs(laws)
    samples = as_int("samples", samples, minimum=1)
    check_sweep_size(
        setup, setup.model_arm().nv, runs=samples * len(specs), keys=len(checked), workers=0,
        laws=list(specs),
    )  # fmt: skip
    if resume and journal is None:
        raise InputError("resume: expected a journal to resume from, got journal=None", "resume")
    arms = sample_arms(checked, samples, seed)
    outcomes: list[Outcome] = []
    sink: Journal | None = None
    if journal is not None:
        key = sweep_key(setup, specs, checked, samples, seed)
        if resume:
            sink, runs = Journal.resume(journal, key, arms, list(specs))
            outcomes = [_outcome(run) for run in runs]
        else:
            sink = Journal.start(journal, key)
    done = {(o.law, o.index) for o in outcomes}
    todo = [
        (spec, i, p)
        for spec in specs.values()
        for i, p in enumerate(arms)
        if (spec.name, i) not in done
    ]

    def args_of(task: tuple[LawSpec, int, dict[str, float]]) -> tuple[ILCSetup, int]:
        return replace(setup, law=task[0]).with_true(task[2]), task[1]

    own = executor is None
    if own:
        check_not_bootstrapping()
    pool = default_executor() if executor is None else executor
    fresh: list[Outcome] = []
    total = len(specs) * samples
    try:
        with tqdm(total=total, initial=len(done), desc="sweep", unit="run",
                  disable=not progress) as bar:  # fmt: skip
            for (spec, i, params), future in stream_runs(pool, run_one, todo, args_of):
                try:
                    outcome = future.result()
                except ExecutorLost:  # nothing more can run: the journal keeps the others
                    raise
                except Exception as exc:  # a failed run is reported, the others go on
                    outcome = Outcome(spec.name, i, dict(params), "failed", error=repr(exc))
                fresh.append(outcome)
                if sink is not None:
                    sink.append({**asdict(outcome), "seed": seed})
                bar.update(1)
    finally:
        if sink is not None:
            sink.close()
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    if own and bootstrap_failure(fresh):
        raise RuntimeError(f"{MAIN_GUARD_HINT}; first error: {fresh[0].error}")
    resumed = len(outcomes)
    outcomes += fresh
    order = {name: k for k, name in enumerate(specs)}
    outcomes.sort(key=lambda o: (order[o.law], o.index))
    return SweepResult(setup, specs, checked, samples, seed, outcomes, resumed)


def _outcome(run: Mapping[str, Any]) -> Outcome:
    """The :class:`Outcome` of a journal line (its extra ``seed`` dropped)."""
    names = {f.name for f in fields(Outcome)}
    return Outcome(**{k: v for k, v in run.items() if k in names})
