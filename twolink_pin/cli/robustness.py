"""``twolink-ilc robustness``: which ILC law survives which effect of the true arm.

Example::

    twolink-ilc robustness --laws model-based,model-based-constrained,pd \\
        --effects friction,lag,delay,quantization,noise,initial-state,limits \\
        --samples 1 --trials 10 --seed 0 --out results/robustness

runs every law under the rigid arm (``none``), each effect alone and all together, on
``--samples`` seeded variations (:mod:`twolink_pin.experiments.robustness`), and writes into
``--out``: ``robustness.md`` (the markdown table, also printed), ``robustness.json`` (the
summary and every run) and ``robustness.png`` (a heat map of the final true RMS). Runs go to
``--workers`` local processes or, with ``--dask ADDRESS``, to a Dask cluster
(:mod:`twolink_pin.cli._cluster`). The default
horizon is 2 s (``--horizon``) and the tolerance 1e-4 rad. Every option is checked before any
run; exit status 0, 1 on a bad option, 2 if any run failed.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import Any

from twolink_pin._validation import as_seed
from twolink_pin.cli._cluster import add_dask_argument, check_dask_argument, cluster_executor
from twolink_pin.cli._common import (
    add_out_argument,
    add_setup_arguments,
    check_count,
    check_number,
    check_out_dir,
    check_setup_arguments,
    flag_errors,
    parse_list,
    refuse_transfer,
    setup_from_args,
)
from twolink_pin.cli._experiment import resolve_experiment
from twolink_pin.exceptions import ExecutorLost, InputError

DEFAULT_OUT = Path("results") / "robustness"
DEFAULT_LAWS = "model-based,model-based-constrained,pd"


def add_parser(subparsers: Any) -> None:
    """Register the ``robustness`` sub-command."""
    from twolink_pin.experiments.robustness import EFFECTS

    p = subparsers.add_parser(
        "robustness",
        help="every ILC law under every effect of the true arm (friction, lag, delay, ...)",
        description="Run ILC laws with the true arm carrying each effect alone and all "
        "together; report the final true RMS error, trials to tolerance, converged or not, "
        "and the largest torque against the actuator limit.",
    )
    p.add_argument("--laws", default=DEFAULT_LAWS, help=f"comma-separated (default {DEFAULT_LAWS})")
    p.add_argument("--effects", default=",".join(EFFECTS),
                   help=f"comma-separated from {','.join(EFFECTS)} (default all)")  # fmt: skip
    p.add_argument("--samples", type=int, default=1, help="seeded variations per case (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the variations (default 0)")
    p.add_argument("--trials", type=int, default=10, help="trials per run K (default 10)")
    p.add_argument("--coulomb", type=float, default=0.5, help="Coulomb friction [N m] (0.5)")
    p.add_argument("--lag", type=float, default=5e-3, help="actuator lag [s] (default 0.005)")
    p.add_argument("--delay", type=int, default=1, help="command delay [samples] (default 1)")
    p.add_argument("--counts", type=float, default=2.0**16, help="encoder counts/rev (65536)")
    p.add_argument("--noise", type=float, default=1e-4, help="angle noise [rad] (1e-4)")
    p.add_argument("--q-sigma", type=float, default=1e-3, help="initial-angle spread [rad]")
    p.add_argument("--limit-fraction", type=float, default=0.8,
                   help="actuator limit / peak inverse-dynamics torque (default 0.8)")  # fmt: skip
    p.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    add_dask_argument(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_out_argument(p, DEFAULT_OUT)
    add_setup_arguments(p)
    p.set_defaults(func=run, horizon=2.0, tol=1e-4)


def run(args: argparse.Namespace) -> int:
    """Handler of ``twolink-ilc robustness``."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from twolink_pin.experiments.robustness import (
        EffectLevels,
        check_effects,
        check_laws,
        robustness,
    )

    try:
        laws = check_laws(parse_list(args.laws))
    except InputError as exc:
        raise InputError(f"--laws: {exc}", "--laws") from None
    try:
        effects = check_effects(parse_list(args.effects))
    except InputError as exc:
        raise InputError(f"--effects: {exc}", "--effects") from None
    check_count("--workers", args.workers)
    check_dask_argument(args)
    check_count("--samples", args.samples)
    check_count("--trials", args.trials)
    check_count("--delay", args.delay, low=0)
    as_seed("--seed", args.seed)
    for flag, value in (("--coulomb", args.coulomb), ("--lag", args.lag),
                        ("--noise", args.noise), ("--q-sigma", args.q_sigma)):  # fmt: skip
        check_number(flag, value)
    check_number("--counts", args.counts, strict=True)
    check_number("--limit-fraction", args.limit_fraction, strict=True)
    if args.lag and args.lag < args.dt:
        raise InputError(f"--lag: expected 0 or >= --dt {args.dt:g} s, got {args.lag:g}", "--lag")
    check_setup_arguments(args, laws)
    refuse_transfer(args, "robustness")
    base = setup_from_args(args, laws[0], {})
    for name in laws:
        with flag_errors():
            base.law.__class__(name=name).check_plant(base.plant)
    experiment = resolve_experiment(base, laws, check_feedback=False)
    with flag_errors():  # the sampled loop on the model arm, as every case runs it
        base.check_feedback(
            experiment.model_arm, model=experiment.model_arm, reference=experiment.reference,
            gains=(experiment.kp, experiment.kd),
        )  # fmt: skip
    check_out_dir(args.out)
    try:
        levels = EffectLevels(
            coulomb=args.coulomb, lag=args.lag, delay=args.delay, counts=args.counts,
            noise=args.noise, q_sigma=args.q_sigma, limit_fraction=args.limit_fraction,
        )  # fmt: skip
    except InputError as exc:  # e.g. q_sigma: ... -> --q-sigma: ...
        flag = "--" + str(exc.argument).replace("_", "-")
        raise InputError(f"{flag}{str(exc)[len(str(exc.argument)) :]}", flag) from None
    with contextlib.ExitStack() as stack:
        executor = stack.enter_context(cluster_executor(args, "robustness"))
        if executor is None and args.workers is not None:
            executor = ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context())
            stack.callback(executor.shutdown)
        try:
            result = robustness(
                base, laws=laws, effects=effects, samples=args.samples, seed=args.seed,
                levels=levels, executor=executor, progress=not args.no_progress,
            )  # fmt: skip
        except ExecutorLost as exc:
            again = "run the command again (on a cluster that is up, or locally without --dask)"
            raise ExecutorLost(f"--dask: {exc}; no run was written: {again}") from None
    from twolink_pin._io import atomic_write_text

    text = result.markdown()
    atomic_write_text(args.out / "robustness.md", text + "\n")
    result.to_json(args.out / "robustness.json")
    result.plot(args.out / "robustness.png")
    print(text)
    failed = [o for o in result.outcomes if o.status == "failed"]
    for o in failed:
        print(f"failed: {o.law} under {o.case} (variation {o.sample}): {o.error}", file=sys.stderr)
    print(f"wrote {args.out}/robustness.md, robustness.json, robustness.png")
    return 2 if failed else 0
