"""``twolink-ilc run``: one ILC experiment on the arm; ``results.json`` and an HTML replay.

Example::

    twolink-ilc run --law model-based --true m1=1.3,m2=1.3,payload=0.2 --out results/run

writes ``results/run/results.json``: ``law``, ``status``, ``reason``, ``trials`` (recorded),
per-trial ``rms_error`` and ``max_error`` lists [rad] (trial 1 first), ``reduction`` (first RMS /
last RMS: below 1 when the error grew), ``best_rms_error`` and ``best_trial`` (1-based),
``reduction_best`` (first / best RMS), the wall times and ``parameters`` (the whole
:class:`~twolink_pin.learning.setup.ILCSetup`). Wall times [s]:

- ``wall_time_s``: the whole run, set-up included (not the JSON/HTML writing);
- ``setup_time_s``: from the start until trial 1 is measured: building the arms, the plant and
  the law, the compiled kernel's compile or cache load, and trial 1's rollout;
- ``wall_time_per_trial_s``: the median time from the end of one trial to the end of the next
  (the law's update plus one rollout and its error norms), over trials 2..K; ``null`` with fewer
  than 2 trials. A one-off compile inside the first update (the compiled Riccati step of
  ``model-based``) shows in one interval only, so the median leaves it out.

``--html FILE`` also writes the Meshcat replay of the trials (a self-contained page, trials
labelled from 1). Every option and output path is checked before any computation. Exit status
0 unless the run diverged (2, with its reason on stderr) or an option was bad (1, with a
one-line reason on stderr).

The set-up options (:func:`add_setup_arguments`) are shared with ``twolink-ilc sweep``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from twolink_pin._io import atomic_write_text
from twolink_pin.exceptions import InputError

DEFAULT_OUT = Path("results") / "run"


def parse_params(text: str, option: str = "--true") -> dict[str, float]:
    """``"m1=1.3,payload=0.2"`` -> ``{"m1": 1.3, "payload": 0.2}``.

    Raises:
        InputError: an item that is not ``key=number``.
    """
    out: dict[str, float] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        key, sep, value = item.partition("=")
        try:
            if not sep:
                raise ValueError
            out[key.strip()] = float(value)
        except ValueError:
            raise InputError(
                f"{option}: expected key=number items separated by commas, got {item!r}", option
            ) from None
    return out


def _pair(text: str) -> tuple[float, float]:
    parts = [float(p) for p in text.split(",")]
    if len(parts) == 1:
        parts *= 2
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected 1 or 2 numbers, got {text!r}")
    return parts[0], parts[1]


def add_setup_arguments(p: argparse.ArgumentParser) -> None:
    """The options that describe an experiment (plant, reference, feedback, law options)."""
    from twolink_pin.learning.setup import PLANTS, REFERENCES

    g = p.add_argument_group("experiment")
    g.add_argument("--plant", choices=PLANTS, default="nonlinear", help="default: nonlinear")
    g.add_argument("--model", default="", metavar="K=V,...",
                   help="model arm parameters (Arm.from_params keys m1 m2 l1 l2 g payload); "
                   "default: Arm.paper()")  # fmt: skip
    g.add_argument("--reference", choices=REFERENCES, default=None,
                   help="default: quintic (nonlinear plant), step (linear plant)")  # fmt: skip
    g.add_argument("--horizon", type=float, default=8.0, help="trial length [s] (default 8)")
    g.add_argument("--dt", type=float, default=1e-3, help="sample time [s] (default 0.001)")
    g.add_argument("--fb-kp", type=_pair, default=(50.0, 20.0), metavar="KP1,KP2",
                   help="PD feedback gains [N m/rad] (default 50,20)")  # fmt: skip
    g.add_argument("--fb-kd", type=_pair, default=(5.0, 2.0), metavar="KD1,KD2",
                   help="PD feedback gains [N m s/rad] (default 5,2)")  # fmt: skip
    g.add_argument("--no-feedback", action="store_true", help="open loop (no PD feedback)")
    g.add_argument("--tol", type=float, default=1e-6, help="RMS tolerance [rad] (default 1e-6)")
    g.add_argument("--u0", choices=("zero", "model"), default="zero",
                   help="first feedforward: zero (default) or the model arm's inverse dynamics "
                   "along the reference")  # fmt: skip
    law = p.add_argument_group("law options")
    law.add_argument("--gain", type=float, default=None,
                     help="p/d/pd: learning gain as a multiple of the feedback gains "
                     "(default p 1, d 2, pd 1)")  # fmt: skip
    law.add_argument("--kp", type=float, default=None, help="p/pd: absolute P learning gain")
    law.add_argument("--kd", type=float, default=None, help="d/pd: absolute D learning gain")
    law.add_argument("--q-cutoff", type=float, default=2.0,
                     help="p/d/pd: Q-filter cut-off [Hz], 0 for none (default 2)")  # fmt: skip
    law.add_argument("--q-order", type=int, default=2, help="Q-filter order (default 2)")
    law.add_argument("--lead", type=int, default=1, help="p/d/pd: error lead [samples]")
    law.add_argument("--r-weight", type=float, default=None,
                     help="norm-optimal/model-based: input-change weight [1/(N m)^2]")  # fmt: skip


def setup_from_args(args: argparse.Namespace, law: str, true: dict[str, float]) -> Any:
    """The :class:`~twolink_pin.learning.setup.ILCSetup` the options describe, for law ``law``."""
    from twolink_pin.learning.setup import ILCSetup, LawSpec

    reference = args.reference or ("quintic" if args.plant == "nonlinear" else "step")
    spec = LawSpec(
        name=law, gain=args.gain, kp=args.kp, kd=args.kd, q_cutoff=args.q_cutoff,
        q_order=args.q_order, lead=args.lead, r_weight=args.r_weight,
    )  # fmt: skip
    return ILCSetup(
        law=spec, plant=args.plant, true_params=true,
        model_params=parse_params(args.model, "--model"), reference=reference,
        horizon=args.horizon, dt=args.dt, kp=args.fb_kp, kd=args.fb_kd,
        feedback=not args.no_feedback, trials=args.trials, tol=args.tol, u0=args.u0,
    )  # fmt: skip


def add_parser(subparsers: Any) -> None:
    """Register the ``run`` sub-command."""
    from twolink_pin.learning.setup import LAWS

    p = subparsers.add_parser(
        "run",
        help="run one ILC experiment on the arm: results.json and an HTML replay",
        description="Learn a feedforward on the arm (nonlinear by default: quintic move, PD "
        "feedback, 8 s at 1 ms) with a model arm that may differ from the true one.",
    )
    p.add_argument("--law", choices=LAWS, required=True, help="the learning law")
    p.add_argument("--true", default="", metavar="K=V,...",
                   help="true arm parameters, e.g. m1=1.3,m2=1.3,payload=0.2 (default: "
                   "the paper's arm)")  # fmt: skip
    p.add_argument("--trials", type=int, default=10, help="maximum trials (default 10)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"default {DEFAULT_OUT}")
    p.add_argument("--html", type=Path, default=None, metavar="FILE", help="write the replay")
    p.add_argument("--quiet", action="store_true", help="no per-trial lines on stderr")
    add_setup_arguments(p)
    p.set_defaults(func=run)


def _finite(option: str, value: float | None, *, low: float = 0.0, strict: bool = False) -> None:
    if value is None:
        return
    ok = math.isfinite(value) and (value > low if strict else value >= low)
    if not ok:
        bound = f"> {low:g}" if strict else f">= {low:g}"
        raise InputError(f"{option}: expected a finite number {bound}, got {value!r}", option)


def check_setup_arguments(args: argparse.Namespace, laws: Sequence[str] | None = None) -> None:
    """Check the experiment options by their flag names, before anything is computed.

    Args:
        args: the parsed options of :func:`add_setup_arguments`.
        laws: the law names that will run (default ``[args.law]``): the Q-filter cut-off is
            checked only when a p/d/pd law uses it.

    Raises:
        InputError: a non-finite or out-of-range number (named by its flag), or a Q-filter
            cut-off at or above the Nyquist frequency ``1 / (2 dt)`` of ``--dt``.
    """
    _finite("--dt", args.dt, strict=True)
    _finite("--horizon", args.horizon, strict=True)
    _finite("--tol", args.tol, strict=True)
    for option, pair in (("--fb-kp", args.fb_kp), ("--fb-kd", args.fb_kd)):
        for value in pair:
            _finite(option, value)
    _finite("--gain", args.gain)
    _finite("--kp", args.kp)
    _finite("--kd", args.kd)
    _finite("--r-weight", args.r_weight, strict=True)
    _finite("--q-cutoff", args.q_cutoff)
    nyquist = 0.5 / args.dt
    names = [args.law] if laws is None else list(laws)
    uses_filter = any(name in ("p", "d", "pd") for name in names)
    if uses_filter and args.q_cutoff >= nyquist:
        raise InputError(
            f"--q-cutoff: {args.q_cutoff:g} Hz is at or above the Nyquist frequency "
            f"{nyquist:g} Hz of --dt {args.dt:g} s; lower --q-cutoff (0: no Q-filter) or --dt",
            "--q-cutoff",
        )


def check_out_dir(path: Path, option: str = "--out") -> Path:
    """Create the output directory ``path`` if needed and check that it takes files.

    Raises:
        InputError: ``path`` is a file, or cannot be created or written to.
    """
    if path.exists() and not path.is_dir():
        raise InputError(f"{option}: expected a directory, got the file {str(path)!r}", option)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{option}: cannot create {str(path)!r}: {exc.strerror}", option) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise InputError(f"{option}: the directory {str(path)!r} is not writable", option)
    return path


def check_out_file(path: Path, option: str = "--html") -> Path:
    """Check that the file ``path`` can be written (its directory is created if needed).

    Raises:
        InputError: ``path`` is a directory, or its directory cannot be created or written to.
    """
    if path.is_dir():
        raise InputError(f"{option}: expected a file, got the directory {str(path)!r}", option)
    if path.exists() and not os.access(path, os.W_OK):
        raise InputError(f"{option}: the file {str(path)!r} is not writable", option)
    check_out_dir(path.parent if str(path.parent) else Path("."), option)
    return path


def write_replay(path: Path, setup: Any, result: Any) -> Path:
    """The HTML replay of every trial (absolute joint angles, the reference as a ghost)."""
    import numpy as np

    from twolink_pin.learning.setup import Q0
    from twolink_pin.viewer.html import to_html

    offset = np.array(Q0) if setup.plant == "linear" else np.zeros(2)
    true_arm, _ = setup.arms()
    labels = [f"trial {k}: rms {e:.2e} rad" for k, e in enumerate(result.rms_error, start=1)]
    return to_html(
        path, true_arm, result.y + offset, setup.dt, reference=result.reference + offset,
        labels=labels, title=f"twolink-ilc run --law {setup.law.name}",
    )  # fmt: skip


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


def run(args: argparse.Namespace) -> int:
    """Handler of ``twolink-ilc run``."""
    check_setup_arguments(args)
    setup = setup_from_args(args, args.law, parse_params(args.true))
    check_out_dir(args.out)
    if args.html is not None:
        check_out_file(args.html)
    setup.check_feedback(setup.arms()[0])  # an unstable sampled PD loop: fail before running
    start = time.perf_counter()
    stamps: list[float] = []

    def progress(trial: Any, max_error: float, rms_error: float) -> None:
        stamps.append(time.perf_counter())
        if not args.quiet:
            print(f"trial {trial.index + 1}: rms {rms_error:.3e} rad, max {max_error:.3e} rad",
                  file=sys.stderr)  # fmt: skip

    result = setup.run(callback=progress)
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
        "parameters": setup.to_dict(),
    }
    path = atomic_write_text(args.out / "results.json", json.dumps(out, indent=2) + "\n")
    name = setup.law.name
    if not rms:
        print(f"{name}: {result.status} before any trial was recorded: {result.reason}; {path}",
              file=sys.stderr)  # fmt: skip
        return 2
    best = f"best {out['best_rms_error']:.3e} at trial {out['best_trial']}"
    print(f"{name}: {result.status} after {len(rms)} trials; RMS error first -> last "
          f"{rms[0]:.3e} -> {rms[-1]:.3e} rad (first/last x{out['reduction'] or 0:.3g}; "
          f"{best}); {path}")  # fmt: skip
    if result.status == "diverged":
        print(f"twolink-ilc run: diverged: {result.reason}", file=sys.stderr)
    if args.html is not None:
        try:
            html = write_replay(args.html, setup, result)
            print(f"replay: {html}")
        except ImportError as exc:  # the viewer or meshcat missing: results stand
            print(f"twolink-ilc run: no replay written ({exc})", file=sys.stderr)
    return 2 if result.status == "diverged" else 0
