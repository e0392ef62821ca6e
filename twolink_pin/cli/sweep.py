"""``twolink-ilc sweep``: robustness of ILC laws over many true arms, against one model arm.

Examples::

    twolink-ilc sweep --laws model-based,pd --m1 1.0:1.5 --m2 1.0:1.5 --payload 0:0.3 \\
        --samples 32 --seed 0 --out results/sweep
    twolink-ilc sweep --robot ur5_robot --vary payload=0:2@tool0 \\
        --vary forearm_link.mass*=0.8:1.2 --samples 32
    twolink-ilc sweep ... --resume      # after a kill: the same command, plus --resume

draws ``--samples`` true arms uniformly from the ranges (seeded), runs every law on each with
the experiment options of ``twolink-ilc run`` and writes into ``--out``: ``runs.jsonl`` (the
journal: a header naming the sweep, then one line per finished run, written as runs arrive;
:mod:`~twolink_pin.experiments.sweep_journal`), then, when every run is in, ``table.txt`` (also
printed), ``sweep.png`` (RMS error against trial) and last ``sweep.json`` (the summary and every
run). ``--vary KEY=MIN:MAX`` (repeatable) takes any edit key of ``--true``
(``payload=MIN:MAX@FRAME``, ``LINK.mass*=MIN:MAX``, ...); on the paper arm ``--m1 MIN:MAX`` etc.
work too, and without any range the sweep uses ``--m1 1.0:1.5 --m2 1.0:1.5 --payload 0:0.3``;
other robots need a ``--vary``. ``--tool FRAME --path SPEC|FILE`` make the tool path the
reference of every run, as for ``twolink-ilc run``: each run's ``tool_rms_mm`` and
``tool_max_mm`` per trial go into the journal and ``sweep.json``, and the table gains the
median and max of the last trial's tool RMS. Runs use ``--workers`` local processes
(default: all cores), which exit if the sweep dies, or with ``--dask ADDRESS`` the workers of a
Dask cluster
(:mod:`twolink_pin.cli._cluster`): the journal, ``--resume`` and the outputs are the same; a
worker lost costs only its runs, a scheduler lost ends the sweep with one line, and
``--resume`` (here, on another cluster or locally) finishes it.

Before any run, every option is checked: the robot, the names the ranges edit, the true arm at
both ends of every range (a negative payload would fail every run drawn there), the law options
(:mod:`twolink_pin.cli._law_options`), the memory the runs and their records need against the
budget (:mod:`~twolink_pin.experiments.memory_budget`: half the machine's memory, or
``TWOLINK_ILC_MEMORY_BUDGET``), the model arm's PD loop and ``--out``.

Stopped at any point (``SIGKILL`` included), the directory still describes one sweep, with no
file half-written (:mod:`~twolink_pin.experiments.sweep_outputs`): the previous outputs are removed
before the new journal starts, and ``sweep.json`` is written last. ``--resume`` keeps the runs
already in the journal (same seeds and arms) and runs only the others, for the same
``sweep.json`` as an uninterrupted sweep (wall times aside); a journal of a sweep with other
options is refused, saying what differs. Temporary files a kill left are removed by the next
sweep; ``.sweep.lock`` keeps two sweeps out of one directory. Exit status 0; 1 on a bad option;
2 if any run failed.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

from twolink_pin._validation import as_seed
from twolink_pin.cli._cluster import (
    add_dask_argument,
    check_dask_argument,
    cluster_executor,
    lost_message,
)
from twolink_pin.cli._common import (
    FLAGS,
    add_effects_argument,
    add_out_argument,
    add_setup_arguments,
    add_tool_arguments,
    check_count,
    check_out_dir,
    check_setup_arguments,
    flag_errors,
    parse_list,
    refuse_transfer,
    report,
    setup_from_args,
)
from twolink_pin.cli._experiment import resolve_experiment
from twolink_pin.exceptions import ExecutorLost, InputError

DEFAULT_OUT = Path("results") / "sweep"
#: ranges used when none is given
DEFAULT_RANGES = {"m1": (1.0, 1.5), "m2": (1.0, 1.5), "payload": (0.0, 0.3)}


def add_parser(subparsers: Any) -> None:
    """Register the ``sweep`` sub-command."""
    from twolink_pin.experiments.setup import ARM_KEYS

    p = subparsers.add_parser(
        "sweep",
        help="Monte Carlo robustness sweep of ILC laws over true-arm parameters",
        description="Run ILC laws on many true arms drawn from parameter ranges, all learning "
        "with one model arm; report per law the fraction converged, trials to tolerance and "
        "final RMS error.",
    )
    p.add_argument("--laws", default="model-based,pd",
                   help="comma-separated law names (default model-based,pd)")  # fmt: skip
    p.add_argument("--vary", action="append", default=[], metavar="KEY=MIN:MAX",
                   help="range of one edit of the true arm (repeatable), e.g. "
                   "payload=0:2@tool0 or forearm_link.mass*=0.8:1.2")  # fmt: skip
    for key in ARM_KEYS:
        p.add_argument(f"--{key}", default=None, metavar="MIN:MAX",
                       help=f"paper arm: range of the true arm's {key} (or one value)")  # fmt: skip
    p.add_argument("--samples", type=int, default=32, help="true arms drawn (default 32)")
    p.add_argument("--seed", type=int, default=0, help="seed of the draw (default 0)")
    p.add_argument("--trials", type=int, default=10, help="maximum trials per run (default 10)")
    p.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    add_dask_argument(p)
    add_out_argument(p, DEFAULT_OUT)
    p.add_argument("--resume", action="store_true",
                   help="keep the runs already in DIR/runs.jsonl (the same sweep: refused "
                   "otherwise) and run only the others")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_setup_arguments(p)
    add_effects_argument(p)
    add_tool_arguments(p)
    p.set_defaults(func=run)


def _check_range_ends(
    base: Any, ranges: dict[str, tuple[float, float]], flags: dict[str, str]
) -> None:
    """Build the true arm at both ends of each range: a value the arm refuses (a negative
    payload, a zero mass) would fail every run drawn near it, so it is refused here."""
    from twolink_pin.exceptions import ModelError

    for key, (low, high) in ranges.items():
        for end, value in (("min", low), ("max", high)):
            try:
                base.with_true({key: value}).arms()
            except (InputError, ModelError, ArithmeticError) as exc:
                flag = flags[key]
                why = f"it overflows: {exc.args[-1]}" if isinstance(exc, ArithmeticError) else exc
                raise InputError(
                    f"{flag}: the range's {end} {value:g} gives no valid true arm ({why}); "
                    "every run drawn there would fail",
                    flag,
                ) from None


def run(args: argparse.Namespace) -> int:
    """Handler of ``twolink-ilc sweep``."""
    from twolink_pin.experiments.setup import ARM_KEYS, LAWS, LawSpec
    from twolink_pin.experiments.size_check import check_sweep_size
    from twolink_pin.experiments.sweep_journal import Journal, sweep_key
    from twolink_pin.experiments.sweep_outputs import (
        JOURNAL,
        clean_temporaries,
        clear_outputs,
        sweep_lock,
        write_outputs,
    )
    from twolink_pin.experiments.sweep_pool import process_pool
    from twolink_pin.experiments.sweeps import check_ranges, parse_range, sweep
    from twolink_pin.model.edits import check_names, parse_vary

    refuse_transfer(args, "sweep")
    names = parse_list(args.laws)
    unknown = [name for name in names if name not in LAWS]
    if unknown or not names:
        got = unknown[0] if unknown else args.laws
        raise InputError(f"--laws: expected names from {', '.join(LAWS)}, got {got!r}", "--laws")
    ranges = {k: parse_range(getattr(args, k), k) for k in ARM_KEYS if getattr(args, k)}
    flags = {k: f"--{k}" for k in ranges}
    for text in args.vary:
        key, bounds = parse_vary(text)
        ranges[key], flags[key] = bounds, f"--vary {key}"
    check_count("--workers", args.workers)
    check_dask_argument(args)
    check_count("--samples", args.samples)
    as_seed("--seed", args.seed)
    check_setup_arguments(args, names)
    base = setup_from_args(args, names[0], {})
    if not ranges and base.robot != "paper":
        raise InputError(
            f"--vary: expected at least one range for robot {base.robot} (e.g. --vary "
            "payload=0:2@FRAME or --vary LINK.mass*=0.8:1.2)",
            "--vary",
        )
    if not ranges:
        ranges = dict(DEFAULT_RANGES)
        flags = {k: f"--{k}" for k in ranges}
    laws = [LawSpec(**{**vars(base.law), "name": name, "task_model": base.law.task_model
                       if name == "model-based-task" else "auto"}) for name in names]  # fmt: skip
    for spec in laws:
        spec.check_plant(base.plant)  # a law the plant cannot run fails here, before any run
    check_names(base.robot, list(ranges), base.locked_joints, "--vary")
    workers = args.workers or os.cpu_count() or 1
    with flag_errors():  # what cannot fit in memory, before the reference is built
        nv = base.model_arm().nv
        for spec in laws:
            replace(base, law=spec).check_size(nv, FLAGS)
        check_sweep_size(
            base, nv, runs=args.samples * len(laws), keys=len(ranges), workers=workers,
            laws=names, names=FLAGS,
        )  # fmt: skip
    experiment = resolve_experiment(base, names, check_feedback=False)
    _check_range_ends(base, ranges, flags)
    with flag_errors():  # the loop unstable on the model arm: every run would fail
        base.check_feedback(
            experiment.model_arm, model=experiment.model_arm, reference=experiment.reference,
            gains=(experiment.kp, experiment.kd),
        )  # fmt: skip
    out = check_out_dir(args.out)
    specs = {spec.name: spec for spec in laws}
    journal_key = sweep_key(base, specs, check_ranges(ranges), args.samples, args.seed)
    with sweep_lock(out, "--out"), _resume_errors():
        if args.resume:
            Journal.check(out / JOURNAL, journal_key)  # refused before anything in DIR changes
        clean_temporaries(out)
        clear_outputs(out)  # never the new journal beside an older sweep's outputs
        with contextlib.ExitStack() as stack:
            executor = stack.enter_context(cluster_executor(args, "sweep"))
            if executor is None and args.workers is not None:
                executor = process_pool(args.workers)
                stack.callback(executor.shutdown, cancel_futures=True)
            try:
                result = sweep(
                    base, ranges, laws=laws, samples=args.samples, seed=args.seed,
                    executor=executor, progress=not args.no_progress, journal=out / JOURNAL,
                    resume=args.resume,
                )  # fmt: skip
            except ExecutorLost as exc:
                done = len((out / JOURNAL).read_text(encoding="utf-8").splitlines()) - 1
                total = args.samples * len(laws)
                raise lost_message(exc, done, total, out / JOURNAL) from None
        text = write_outputs(result, out)
    print(text)
    if args.resume:
        report(
            "sweep", f"resumed: {result.resumed} of {len(result.outcomes)} runs were in {JOURNAL}"
        )
    for o in result.failures():
        print(f"failed: {o.law} arm {o.index} {o.params}: {o.error}", file=sys.stderr)
    print(f"wrote {args.out}/table.txt, sweep.png, sweep.json, {JOURNAL}")
    return 2 if result.failures() else 0


@contextlib.contextmanager
def _resume_errors() -> Iterator[None]:
    """``resume: ...`` errors of the journal, as ``--resume: ...``."""
    try:
        yield
    except InputError as exc:
        if exc.argument != "resume":
            raise
        raise InputError("--resume" + str(exc).removeprefix("resume"), "--resume") from None
