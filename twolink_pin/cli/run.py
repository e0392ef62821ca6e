"""``twolink-ilc run``: one ILC experiment on the arm; ``results.json`` and an HTML replay.

Examples::

    twolink-ilc run --law model-based --true m1=1.3,m2=1.3,payload=0.2 --out results/run
    twolink-ilc run --robot ur5_robot --true payload=1.0@tool0 --law model-based --trials 10

``--robot`` names the arm (``paper``, the default; an example-robot-data name; a URDF path) and
``--true`` the edits that make the true arm (:mod:`twolink_pin.model.edits`). Each run
writes ``results/run/results.json``: ``law``, ``status``, ``reason``, ``trials`` (recorded),
per-trial ``rms_error`` and ``max_error`` lists [rad] (trial 1 first), ``reduction`` (first RMS /
last RMS: below 1 when the error grew), ``best_rms_error`` and ``best_trial`` (1-based),
``reduction_best`` (first / best RMS), the wall times and ``parameters`` (the whole
:class:`~twolink_pin.experiments.setup.ILCSetup`, with the PD gains used), ``robot``,
``joint_names`` and ``parameter_diff`` (where the true arm differs from the model arm, as
:meth:`Arm.parameter_diff <twolink_pin.Arm.parameter_diff>` records; ``value`` is the true
arm's). Wall times [s]:

- ``wall_time_s``: the whole run, set-up included (not the JSON/HTML writing);
- ``setup_time_s``: from the start until trial 1 is measured: building the arms, the plant and
  the law, the compiled kernel's compile or cache load, and trial 1's rollout;
- ``wall_time_per_trial_s``: the median time from the end of one trial to the end of the next
  (the law's update plus one rollout and its error norms), over trials 2..K; ``null`` with fewer
  than 2 trials. A one-off compile inside the first update (the compiled Riccati step of
  ``model-based``) shows in one interval only, so the median leaves it out.

``--html FILE`` also writes the Meshcat replay of the trials (a self-contained page, trials
labelled from 1). Every option (the robot, the edits, the memory the run needs, the reference,
the law options, the sampled PD loop) and output path is checked before any computation or
output: a run that cannot fit in memory (:mod:`~twolink_pin.experiments.memory_budget`; the budget
is half the machine's memory, or ``TWOLINK_ILC_MEMORY_BUDGET``, e.g. ``16G``) is refused with
the estimate and the flag to change, a lead of ``N`` samples or more, a Q-filter order that
cannot be built at ``--q-cutoff`` and ``--dt``, or a gain that overflows is refused naming
its flag, and the directories of ``--out`` and ``--html`` must take a temporary file. Exit status
0 unless the run diverged (2, with its reason on stderr) or an option was bad (1, with a
one-line reason on stderr).

The set-up options (:func:`twolink_pin.cli._common.add_setup_arguments`) are shared with
``twolink-ilc sweep``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from twolink_pin._io import atomic_write_text
from twolink_pin.cli._common import (
    add_effects_argument,
    add_out_argument,
    add_setup_arguments,
    add_tool_arguments,
    check_out_dir,
    check_out_file,
    check_setup_arguments,
    flag_errors,
    report,
    setup_from_args,
)
from twolink_pin.cli._experiment import resolve_experiment
from twolink_pin.cli._trial_record import TrialRecorder
from twolink_pin.exceptions import InputError
from twolink_pin.experiments.task_setup import TASK_LAWS
from twolink_pin.model.joint_units import positions_unit

DEFAULT_OUT = Path("results") / "run"


def add_parser(subparsers: Any) -> None:
    """Register the ``run`` sub-command."""
    from twolink_pin.experiments.setup import LAWS

    p = subparsers.add_parser(
        "run",
        help="run one ILC experiment on the arm: results.json and an HTML replay",
        description="Learn a feedforward on the arm (nonlinear by default: quintic move, PD "
        "feedback, 8 s at 1 ms) with a model arm that may differ from the true one.",
    )
    p.add_argument("--law", choices=LAWS, required=True, help="the learning law")
    p.add_argument("--true", default="", metavar="EDIT,...",
                   help="edits that make the true arm: payload=KG@FRAME, LINK.mass=KG, "
                   "LINK.mass*=F, LINK.scale=F, damping=..., armature=..., JOINT.damping=..., "
                   "g=...; on the paper arm also m1 m2 l1 l2 payload, e.g. m1=1.3,payload=0.2 "
                   "(default: the unedited robot)")  # fmt: skip
    p.add_argument("--trials", type=int, default=10, help="maximum trials (default 10)")
    add_out_argument(p, DEFAULT_OUT)
    p.add_argument("--html", type=Path, default=None, metavar="FILE", help="write the replay")
    p.add_argument("--quiet", action="store_true", help="no per-trial lines on stderr")
    p.add_argument("--save-transfer", action="store_true",
                   help="also write the best trial for a feedforward model (transfer_trial.npz "
                   "in --out; read by --u0 transfer:DIR and session new --from DIR)")  # fmt: skip
    add_setup_arguments(p)
    add_effects_argument(p)
    add_tool_arguments(p)
    p.add_argument("--save-trials", action="store_true",
                   help="also write DIR/trials.npz: per trial t, link-side q, motor-side q_motor "
                   "(and the tool reference with --path)")  # fmt: skip
    p.set_defaults(func=run)


def write_replay(path: Path, experiment: Any, result: Any, record: Any = None) -> Path:
    """The HTML replay of every trial (absolute joint angles, the reference as a ghost) of an
    :class:`~twolink_pin.experiments.experiment.Experiment`; with a tool path (``record``, a
    :class:`~twolink_pin.cli._trial_record.TrialRecorder` that kept the trials) the link
    side's joints, and the reference path and the last trial's tool path as lines."""
    import numpy as np

    from twolink_pin.viewer.playback import Replay

    setup = experiment.setup
    start = experiment.start
    offset = start if setup.plant == "linear" else np.zeros_like(start)
    unit = "m" if setup.law.name in TASK_LAWS else positions_unit(experiment.true_arm.model)
    labels = [f"trial {k}: rms {e:.2e} {unit}" for k, e in enumerate(result.rms_error, start=1)]
    if setup.tool is not None and record is not None:
        trials = np.array(record.q[: len(labels)])
        reference, paths = experiment.reference.q, record.paths(len(labels))
    else:
        trials, reference, paths = result.y + offset, result.reference + offset, None
    replay = Replay(experiment.true_arm, trials, experiment.dt, reference=reference,
                    labels=labels, paths=paths)  # fmt: skip
    return replay.to_html(path, title=f"twolink-ilc run --law {setup.law.name}")


def summarize(rms: list[float], stamps: list[float], start: float, end: float) -> dict[str, Any]:
    """The reductions and wall times of ``results.json`` (see the module docstring).

    Args:
        rms: RMS error per recorded trial [rad].
        stamps: :func:`time.perf_counter` at the end of each recorded trial [s].
        start: :func:`time.perf_counter` at the start of the run [s].
        end: :func:`time.perf_counter` at the end of the run [s].
    """
    best = min(range(len(rms)), key=rms.__getitem__) if rms else None
    intervals = [b - a for a, b in itertools.pairwise(stamps)]
    return {
        "reduction": rms[0] / rms[-1] if rms and rms[-1] > 0 else None,
        "best_rms_error": rms[best] if best is not None else None,
        "best_trial": best + 1 if best is not None else None,
        "reduction_best": rms[0] / rms[best] if best is not None and rms[best] > 0 else None,
        "wall_time_s": end - start,
        "setup_time_s": (stamps[0] if stamps else end) - start,
        "wall_time_per_trial_s": statistics.median(intervals) if intervals else None,
    }


def adapt_line(estimate: dict[str, Any], shown: int = 4) -> str:
    """``adapt after trial K: name = value +- se, ...`` (the first ``shown`` unknowns)."""
    values, errors = estimate["values"], estimate["standard_errors"]
    parts = [f"{n} = {values[n]:.6g} +- {errors[n]:.2g}" for n in list(values)[:shown]
             if values[n] is not None and errors[n] is not None]  # fmt: skip
    more = f", ... ({len(values)} unknowns)" if len(values) > shown else ""
    return f"adapt after trial {estimate['trial']}: {', '.join(parts)}{more}"


def first_input(setup: Any, params: str, flag: str) -> tuple[Any, dict[str, Any]]:
    """``(u0 or None, u0_source)`` of the set-up's ``u0``: a ``transfer:`` source is fitted
    (or loaded) and predicted here, before anything runs (errors name ``flag``)."""
    from twolink_pin.cli._common import parse_list
    from twolink_pin.transfer.u0_source import (
        is_transfer,
        plain_source,
        transfer_dirs,
        transfer_input,
    )

    if not is_transfer(setup.u0):
        return None, plain_source(setup.u0)
    with flag_errors(flag):
        try:
            return transfer_input(setup, transfer_dirs(setup.u0, flag), parse_list(params))
        except InputError as exc:
            if str(exc).startswith(flag):
                raise
            raise InputError(f"{flag}: {exc}", flag) from None


def run(args: argparse.Namespace) -> int:
    """Handler of ``twolink-ilc run``."""
    from twolink_pin.model.edits import parse_edits

    check_setup_arguments(args)
    setup = setup_from_args(args, args.law, parse_edits(args.true, "--true"))
    setup.law.check_plant(setup.plant)
    experiment = resolve_experiment(setup)  # everything checked and built once, by its flag
    true, model = experiment.true_arm, experiment.model_arm
    check_out_dir(args.out)
    if args.html is not None:
        check_out_file(args.html)
    u0, u0_source = first_input(setup, args.transfer_params, "--u0")
    start = time.perf_counter()
    stamps: list[float] = []
    record = TrialRecorder(setup, true, keep=args.save_trials or args.html is not None)
    unit = "m" if setup.law.name in TASK_LAWS else positions_unit(true.model)

    def progress(trial: Any, max_error: float, rms_error: float) -> None:
        stamps.append(time.perf_counter())
        tool = record(trial.plant)
        if not args.quiet:
            print(f"trial {trial.index + 1}: rms {rms_error:.3e} {unit}, max {max_error:.3e} "
                  f"{unit}{tool}", file=sys.stderr)  # fmt: skip

    if u0 is not None:  # the prediction of a transfer: source
        experiment = replace(experiment, u0=u0)
    result = experiment.run(callback=progress)
    end = time.perf_counter()
    rms = [float(x) for x in result.rms_error]
    out = {
        "law": setup.law.name,
        "status": result.status,
        "reason": result.reason,
        "trials": len(rms),
        "rms_error": rms,
        "max_error": [float(x) for x in result.max_error],
        **summarize(rms, stamps[: len(rms)], start, end),
        "parameters": setup.to_dict((experiment.kp, experiment.kd)),
        "robot": setup.robot,
        "joint_names": true.joint_names,
        "parameter_diff": [change.to_dict() for change in true.parameter_diff(model)],
        "u0_source": u0_source,
    }
    out.update(record.summary(len(rms)))
    if args.save_trials:
        out["trials_file"] = str(record.save(args.out / "trials.npz", len(rms)))
    if setup.law.adapt is not None:
        estimates = getattr(result.extra.get("law"), "estimates", [])
        out["adapt"] = {"parameters": list(setup.law.adapt), "estimates": estimates}
    if args.save_transfer and rms:
        from twolink_pin.transfer import save_trial, trial_from_result

        with flag_errors("--save-transfer"):
            save_trial(args.out, trial_from_result(setup, result, source=str(args.out)))
    path = atomic_write_text(args.out / "results.json", json.dumps(out, indent=2) + "\n")
    name = setup.law.name
    if not rms:
        print(f"{name}: {result.status} before any trial was recorded: {result.reason}; {path}",
              file=sys.stderr)  # fmt: skip
        return 2
    best = f"best {out['best_rms_error']:.3e} at trial {out['best_trial']}"
    print(f"{name}: {result.status} after {len(rms)} trials; RMS error first -> last "
          f"{rms[0]:.3e} -> {rms[-1]:.3e} {unit} (first/last x{out['reduction'] or 0:.3g}; "
          f"{best}); {path}")  # fmt: skip
    if out.get("adapt", {}).get("estimates"):
        print(adapt_line(out["adapt"]["estimates"][-1]))
    if result.status == "diverged":
        report("run", f"diverged: {result.reason}")
    if args.html is not None:
        try:
            html = write_replay(args.html, experiment, result, record)
            print(f"replay: {html}")
        except ImportError as exc:  # the viewer or meshcat missing: results stand
            report("run", f"no replay written ({exc})")
    return 2 if result.status == "diverged" else 0
