"""What the sub-commands of ``twolink-ilc`` share: option parsers and checks, the experiment
options of ``run`` and ``sweep``, output-path checks, and the one-line reports on stderr.

Every check raises :class:`~twolink_pin.exceptions.InputError` naming the flag (its
``argument`` is the flag too), which :func:`twolink_pin.cli.main` prints as one line
``twolink-ilc COMMAND: error: ...`` with exit status 1.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from ilc.runner import TOLERANCES
from twolink_pin.exceptions import InputError

#: the console script's name, first on every line it reports
PROG = "twolink-ilc"


def report(command: str | None, message: str) -> None:
    """Print ``twolink-ilc COMMAND: MESSAGE`` (or ``twolink-ilc: MESSAGE``) on stderr."""
    where = PROG if command is None else f"{PROG} {command}"
    print(f"{where}: {message}", file=sys.stderr)


def parse_list(text: str) -> list[str]:
    """``"a, b,,c"`` -> ``["a", "b", "c"]``: comma-separated items, stripped, empty ones dropped."""
    return [part.strip() for part in text.split(",") if part.strip()]


def parse_numbers(text: str) -> tuple[float, ...]:
    """``"50,20,10"`` -> ``(50.0, 20.0, 10.0)``: one number, or one per joint (an ``argparse``
    type)."""
    try:
        values = tuple(float(p) for p in parse_list(text))
    except ValueError:
        values = ()
    if not values:
        raise argparse.ArgumentTypeError(f"expected numbers separated by commas, got {text!r}")
    return values


#: the experiment's arguments (``ILCSetup`` fields) and the flags that set them
FLAGS = {
    "robot": "--robot", "locked_joints": "--lock", "true_params": "--true",
    "model_params": "--model", "kp": "--fb-kp", "kd": "--fb-kd", "wn": "--fb-wn",
    "zeta": "--fb-zeta", "q_start": "--q-start", "q_goal": "--q-goal",
    "reference_file": "--reference-file", "dt": "--dt", "horizon": "--horizon",
    "trials": "--trials", "tol": "--tol", "u0": "--u0", "plant": "--plant",
    "reference": "--reference", "samples": "--samples", "workers": "--workers",
    "adapt": "--adapt", "effects": "--effects", "tool": "--tool", "path": "--path",
    "sensor": "--sensor", "task_model": "--task-model",
}  # fmt: skip


@contextlib.contextmanager
def flag_errors(default: str | None = None) -> Iterator[None]:
    """Re-raise an :class:`InputError` about an ``ILCSetup`` field with its flag in front
    (``--true: true_params: ...``), so the one-line report names what to change.

    Args:
        default: the flag to name for any other error of the block: an :class:`InputError`
            about no field, a :class:`~twolink_pin.exceptions.ModelError` (an arm that is not
            physical) or an overflow (``ArithmeticError``), e.g. ``"--true"`` around building
            the true arm.
    """
    from twolink_pin.exceptions import ModelError

    try:
        yield
    except InputError as exc:
        flag = FLAGS.get(str(exc.argument), default)
        if flag is None or str(exc).startswith(flag):
            raise
        raise InputError(f"{flag}: {exc}", flag) from None
    except (ModelError, ArithmeticError) as exc:
        if default is None:
            raise
        what = (
            str(exc)
            if isinstance(exc, ModelError)
            else f"the values given overflow ({exc.args[-1]}); expected smaller ones"
        )
        raise InputError(f"{default}: {what}", default) from None


def check_number(
    option: str, value: float | None, *, low: float = 0.0, strict: bool = False
) -> None:
    """Raise unless ``value`` is None or a finite number ``>= low`` (``> low`` when ``strict``)."""
    if value is None:
        return
    if not (math.isfinite(value) and (value > low if strict else value >= low)):
        bound = f"> {low:g}" if strict else f">= {low:g}"
        raise InputError(f"{option}: expected a finite number {bound}, got {value:g}", option)


def check_count(option: str, value: int | None, *, low: int = 1) -> None:
    """Raise unless ``value`` is None or an integer ``>= low``."""
    if value is not None and value < low:
        raise InputError(f"{option}: expected an integer >= {low}, got {value}", option)


def add_out_argument(p: argparse.ArgumentParser, default: Path) -> None:
    """The ``--out DIR`` option of a sub-command: the directory its files go to."""
    p.add_argument("--out", type=Path, default=default, metavar="DIR",
                   help=f"output directory (default: {default}/)")  # fmt: skip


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
    probe_dir(path, option)
    return path


def probe_dir(path: Path, option: str) -> None:
    """Create and remove a temporary file in the directory ``path``: what an atomic write
    will do there (``os.access`` alone says yes to root in ``/proc``).

    Raises:
        InputError: the file cannot be created or removed, with the system's reason.
    """
    try:
        fd, name = tempfile.mkstemp(prefix=".twolink-probe.", suffix=".tmp", dir=path)
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise InputError(
            f"{option}: cannot write files in {str(path)!r}: {reason}", option
        ) from None


def check_out_file(path: Path, option: str = "--html") -> Path:
    """Check that the file ``path`` can be written (its directory is created if needed).

    Raises:
        InputError: ``path`` is a directory or another non-regular file (a device, a pipe),
            or its directory cannot be created or written to (a temporary file is created and
            removed there: :func:`probe_dir`).
    """
    if path.is_dir():
        raise InputError(f"{option}: expected a file, got the directory {str(path)!r}", option)
    if path.exists() and not path.is_file():  # a device or a pipe: the atomic write replaces it
        raise InputError(
            f"{option}: expected a regular file, got {str(path)!r}, which is not one (a device, "
            "a pipe or a socket would be replaced)",
            option,
        )
    if path.exists() and not os.access(path, os.W_OK):
        raise InputError(f"{option}: the file {str(path)!r} is not writable", option)
    check_out_dir(path.parent if str(path.parent) else Path("."), option)
    return path


def add_setup_arguments(p: argparse.ArgumentParser) -> None:
    """The options that describe an experiment (plant, reference, feedback, law options)."""
    from twolink_pin.experiments.law_spec import TASK_MODELS
    from twolink_pin.experiments.setup import PLANTS

    g = p.add_argument_group("experiment")
    g.add_argument("--robot", default="paper", metavar="NAME|URDF",
                   help="the robot: paper (the bundled two-link arm, default), an "
                   "example-robot-data name (ur5_robot, panda, ...) or a .urdf path")  # fmt: skip
    g.add_argument("--lock", default=None, metavar="JOINT,...",
                   help="joints to lock (default: the robot's, e.g. Panda's fingers; 'none' "
                   "for none)")  # fmt: skip
    g.add_argument("--plant", choices=PLANTS, default="nonlinear", help="default: nonlinear")
    g.add_argument(
        "--model",
        default="",
        metavar="EDIT,...",
        help="edits of the model arm, as --true (default: the unedited robot)",
    )
    g.add_argument("--reference", choices=("quintic", "step"), default=None,
                   help="default: quintic (nonlinear plant), step (linear plant)")  # fmt: skip
    g.add_argument("--q-start", type=parse_numbers, default=None, metavar="Q,...",
                   help="start of the reference [rad], one per joint (default: the robot's: "
                   "hanging down on the paper arm, mid-limits elsewhere; a leading minus needs "
                   "the = form, --q-start=-1.57,0)")  # fmt: skip
    g.add_argument(
        "--q-goal",
        type=parse_numbers,
        default=None,
        metavar="Q,...",
        help="goal of the quintic move [rad], one per joint (default: the robot's)",
    )
    g.add_argument("--reference-file", default=None, metavar="FILE",
                   help="waypoints or a trajectory: CSV with columns t, q:<joint> (or .npz), "
                   "splined onto the grid")  # fmt: skip
    g.add_argument("--horizon", type=float, default=8.0, help="trial length [s] (default 8)")
    g.add_argument("--dt", type=float, default=1e-3, help="sample time [s] (default 0.001)")
    g.add_argument("--fb-kp", type=parse_numbers, default=None, metavar="KP,...",
                   help="PD feedback gains [N m/rad], one or one per joint (default: 50,20 "
                   "on the paper arm, designed from M(q_start) elsewhere)")  # fmt: skip
    g.add_argument("--fb-kd", type=parse_numbers, default=None, metavar="KD,...",
                   help="PD feedback gains [N m s/rad] (default: 5,2 on the paper arm, "
                   "designed elsewhere)")  # fmt: skip
    g.add_argument("--fb-wn", type=float, default=None, metavar="RAD_S",
                   help="designed PD: natural frequency [rad/s] (default 10; on the paper arm "
                   "giving it asks for the design)")  # fmt: skip
    g.add_argument(
        "--fb-zeta", type=float, default=None, help="designed PD: damping ratio (default 1)"
    )
    g.add_argument("--no-feedback", action="store_true", help="open loop (no PD feedback)")
    g.add_argument("--tol", type=float, default=TOLERANCES["rms"],
                   help="RMS tolerance [rad; m on a linear axis, and the tool's per axis for a "
                   "task-space law]: converged when RMS(e) < TOL (ilc.run's stop='rms'; "
                   "default 1e-6)")  # fmt: skip
    g.add_argument("--u0", default="zero", metavar="zero|model|transfer:DIR,...",
                   help="first feedforward: zero (default), the model arm's inverse dynamics "
                   "along the reference (model), or the prediction of a feedforward model "
                   "saved in or fitted to converged run/session directories "
                   "(transfer:DIR[,DIR...])")  # fmt: skip
    g.add_argument("--transfer-params", default="links", metavar="PARAMS,...",
                   help="with --u0 transfer: / --from: what to identify from the trials "
                   "(identify's words, e.g. payload@tool0; default links)")  # fmt: skip
    g.add_argument("--gravity-compensated", action="store_true",
                   help="the robot compensates gravity itself (a Franka): learn, simulate and "
                   "feed forward with the arm without gravity")  # fmt: skip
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
    law.add_argument("--adapt", action="append", default=None, metavar="PARAMS",
                     help="model-based: re-identify these unknowns of the model arm after "
                     "every trial and learn with the identified arm: payload@FRAME, links, "
                     "links:LINK,..., friction, viscous, coulomb, armature or all; repeat the "
                     "flag for several (default: a fixed model)")  # fmt: skip
    law.add_argument("--task-model", choices=TASK_MODELS, default="auto",
                     help="model-based-task: the model it learns with: auto (default: the "
                     "elastic joints of --effects, the rigid arm without), elastic (those "
                     "joints, required) or rigid (the rigid arm: half the cost of a trial on "
                     "an elastic arm, a few more trials)")  # fmt: skip


def add_effects_argument(p: argparse.ArgumentParser) -> None:
    """The ``--effects`` option: effects of the simulated true arm
    (:func:`~twolink_pin.sim.effects_spec.parse_effects`)."""
    # dest: ``robustness`` has an ``--effects`` of its own (a list of effect names to study)
    p.add_argument("--effects", dest="true_effects", default="", metavar="KEY=VALUE,...",
                   help="effects of the true arm: friction=N_M, lag=S, delay=SAMPLES, "
                   "quantization=COUNTS, torque_rate=N_M_S, static, viscous, q_sigma, v_sigma, "
                   "load, load_sigma, load_time, elasticity=N_M_RAD (gear_damping, "
                   "motor_inertia); per joint a:b:..., e.g. friction=0.5,lag=0.005,delay=1 "
                   "(default: none)")  # fmt: skip


def add_tool_arguments(p: argparse.ArgumentParser) -> None:
    """``--tool FRAME --path SPEC``: a tool path as the reference (IK of the model arm)."""
    p.add_argument("--tool", default=None, metavar="FRAME",
                   help="the tool frame whose path is the reference, e.g. tool0")  # fmt: skip
    p.add_argument("--path", default=None, metavar="SPEC|FILE",
                   help="the tool path: circle:radius=R,speed=V[,center=x,y,z] [m, m/s], "
                   "line:end=x,y,z,speed=V, or a CSV t,x,y,z[,qx,qy,qz,qw]; it starts at the "
                   "tool's position at --q-start")  # fmt: skip
    p.add_argument("--sensor", default="", metavar="KEY=VALUE,...",
                   help="the tool sensor on --tool: rate=HZ (a divisor of the ILC rate), "
                   "latency=S (whole samples), noise=M (deviation per axis), e.g. "
                   "rate=250,latency=0.004,noise=1e-5 (default: one exact reading per sample); "
                   "a task-space law learns from its readings, a session's stand-in logs "
                   "them")  # fmt: skip


def setup_from_args(args: argparse.Namespace, law: str, true: dict[str, float]) -> Any:
    """The :class:`~twolink_pin.experiments.setup.ILCSetup` the options describe, for law ``law``.

    Raises:
        InputError: a bad option, named by its flag.
    """
    from twolink_pin.experiments.setup import ILCSetup, LawSpec
    from twolink_pin.model.edits import parse_edits
    from twolink_pin.sim.effects_spec import parse_effects

    parse_effects(getattr(args, "true_effects", ""), "--effects")  # its errors name the flag once
    reference = args.reference or ("quintic" if args.plant == "nonlinear" else "step")
    if args.reference_file is not None and args.reference is None:
        reference = "file"
    locked = None
    if args.lock is not None:
        locked = () if args.lock.strip().lower() == "none" else tuple(parse_list(args.lock))
    with flag_errors():
        spec = LawSpec(
            name=law, gain=args.gain, kp=args.kp, kd=args.kd, q_cutoff=args.q_cutoff,
            q_order=args.q_order, lead=args.lead, r_weight=args.r_weight, adapt=_adapt(args),
            task_model=getattr(args, "task_model", "auto"),
        )  # fmt: skip
        return ILCSetup(
            law=spec, plant=args.plant, true_params=true,
            model_params=parse_edits(args.model, "--model"), reference=reference,
            horizon=args.horizon, dt=args.dt, kp=args.fb_kp, kd=args.fb_kd,
            feedback=not args.no_feedback, trials=args.trials, tol=args.tol, u0=args.u0,
            robot=args.robot, locked_joints=locked, q_start=args.q_start, q_goal=args.q_goal,
            reference_file=args.reference_file, wn=args.fb_wn, zeta=args.fb_zeta,
            gravity_compensated=bool(getattr(args, "gravity_compensated", False)),
            effects=getattr(args, "true_effects", ""), tool=getattr(args, "tool", None),
            path=getattr(args, "path", None), sensor=getattr(args, "sensor", ""),
        )  # fmt: skip


def _adapt(args: argparse.Namespace) -> tuple[str, ...] | None:
    """The ``--adapt`` words (``None`` when not given)."""
    words = getattr(args, "adapt", None)
    return tuple(words) if words else None


def refuse_transfer(args: argparse.Namespace, command: str) -> None:
    """Refuse ``--u0 transfer:...`` where a command runs many experiments (sweep, robustness).

    Raises:
        InputError: naming ``--u0``.
    """
    if str(getattr(args, "u0", "")).startswith("transfer:"):
        raise InputError(
            f"--u0: expected zero or model for {command}; a transfer: first input is for "
            "twolink-ilc run and session new --from",
            "--u0",
        )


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
    check_number("--dt", args.dt, strict=True)
    check_number("--horizon", args.horizon, strict=True)
    if not math.isfinite(args.horizon / args.dt):
        raise InputError(
            f"--dt: --horizon / --dt = {args.horizon:g} s / {args.dt:g} s is not a finite number "
            "of samples; raise --dt or shorten --horizon",
            "--dt",
        )
    check_number("--tol", args.tol, strict=True)
    for option, values in (("--fb-kp", args.fb_kp), ("--fb-kd", args.fb_kd)):
        for value in values or ():
            check_number(option, value)
    for option, values in (("--q-start", args.q_start), ("--q-goal", args.q_goal)):
        if not all(math.isfinite(value) for value in values or ()):
            raise InputError(f"{option}: expected finite angles [rad], got {values}", option)
    check_number("--fb-wn", args.fb_wn, strict=True)
    check_number("--fb-zeta", args.fb_zeta, strict=True)
    check_number("--gain", args.gain)
    check_number("--kp", args.kp)
    check_number("--kd", args.kd)
    check_number("--r-weight", args.r_weight, strict=True)
    check_number("--q-cutoff", args.q_cutoff)
    nyquist = 0.5 / args.dt
    names = [args.law] if laws is None else list(laws)
    uses_filter = any(name in ("p", "d", "pd") for name in names)
    if uses_filter and args.q_cutoff >= nyquist:
        raise InputError(
            f"--q-cutoff: {args.q_cutoff:g} Hz is at or above the Nyquist frequency "
            f"{nyquist:g} Hz of --dt {args.dt:g} s; lower --q-cutoff (0: no Q-filter) or --dt",
            "--q-cutoff",
        )
