"""``twolink-ilc session``: learn on a real robot, one recorded trial at a time.

::

    twolink-ilc session new DIR --robot ur5_robot --law model-based --q-start Q1,...,Qn \\
        --q-goal Q1,...,Qn --horizon 4 --dt 0.002 --fb-kp K1,...,Kn --fb-kd D1,...,Dn \\
        [--fb-mode continuous]
    twolink-ilc session next DIR --out u.csv [--format npz]   # what to run next
    twolink-ilc session record DIR measured.csv              # learn: "trial k: rms ... max ..."
    twolink-ilc session status DIR [--json] [--plot FILE]
    twolink-ilc session replay DIR --html FILE               # the measured trials in Meshcat
    twolink-ilc session simulate DIR [--true EDITS] [--noise K=V,...] [--seed S]
    twolink-ilc session run DIR --franka HOST [--trials K] [--realtime enforce|ignore]
    twolink-ilc session verify DIR            # read and check every committed file
    twolink-ilc session rollback DIR K        # back to trial K (later trials deleted)
    twolink-ilc session recover DIR           # rebuild a lost manifest from the trials

``new`` takes the experiment options of ``twolink-ilc run`` (robot, model edits, reference,
horizon, dt, PD gains, law options); options left out take the robot's defaults. ``simulate``
runs the next trial on a simulated true arm (the robot with ``--true`` edits, ``--noise``) and
records its CSV log through the same path as ``record``. :class:`~twolink_pin.LearningSession`
and docs/sessions.md describe the files. Bad input: a one-line reason on stderr, exit status 1,
and the session is left as it was; ``record``, ``next``, ``simulate``, ``status`` and
``replay`` refuse a session whose history does not verify, naming the damaged file.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

from twolink_pin.cli._common import (
    add_effects_argument,
    add_setup_arguments,
    add_tool_arguments,
    check_out_file,
    check_setup_arguments,
    parse_list,
    setup_from_args,
)
from twolink_pin.exceptions import InputError

_NOISE_KEYS = ("process", "position", "velocity")


def add_parser(subparsers: Any) -> None:
    """Register the ``session`` sub-command and its actions."""
    from twolink_pin.experiments.setup import LAWS
    from twolink_pin.session.plan import FEEDBACK_MODES

    p = subparsers.add_parser(
        "session",
        help="learn on a real robot, one recorded trial at a time (a session directory)",
        description="A learning session on disk: the next feedforward goes out as a file, the "
        "robot's joint log comes back and is learned from; crash-safe, one writer at a time.",
    )
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)

    new = sub.add_parser("new", help="create a session: configuration and the first input")
    new.add_argument("dir", type=Path, metavar="DIR", help="a new or empty directory")
    new.add_argument("--law", choices=LAWS, default="model-based",
                     help="the learning law (default model-based)")  # fmt: skip
    new.add_argument("--fb-mode", choices=FEEDBACK_MODES, default="sampled",
                     help="the robot's PD loop: sampled at the ILC rate (default), or continuous "
                     "(much faster than the ILC grid)")  # fmt: skip
    new.add_argument("--from", dest="from_dirs", default=None, metavar="DIR,...",
                     help="start from the prediction of a feedforward model saved in or "
                     "fitted to these converged run/session directories (--transfer-params)",
                     )  # fmt: skip
    add_setup_arguments(new)
    add_tool_arguments(new)
    new.set_defaults(func=run_new, trials=10)

    nxt = sub.add_parser("next", help="write the input to run next")
    nxt.add_argument("dir", type=Path, metavar="DIR")
    nxt.add_argument("--out", type=Path, required=True, metavar="FILE",
                     help="columns t, tau_ff:<joint>, q_ref:<joint>, v_ref:<joint>")  # fmt: skip
    nxt.add_argument("--format", choices=("csv", "npz"), default=None,
                     help="default: from the suffix of --out")  # fmt: skip
    nxt.set_defaults(func=run_next)

    rec = sub.add_parser("record", help="learn from a measured trial")
    rec.add_argument("dir", type=Path, metavar="DIR")
    rec.add_argument("measured", type=Path, metavar="LOG",
                     help="the joint log: .csv, .npz or a ROS 2 bag (t, q:<joint>, optional "
                     "v:<joint>, tau:<joint>)")  # fmt: skip
    rec.add_argument("--t0", type=float, default=None,
                     help="the trial's start in log time [s] (default: the first)")  # fmt: skip
    rec.add_argument("--allow-repeat", action="store_true",
                     help="record a log equal (SHA-256) to an earlier trial's")  # fmt: skip
    rec.set_defaults(func=run_record)

    st = sub.add_parser("status", help="the trials so far")
    st.add_argument("dir", type=Path, metavar="DIR")
    st.add_argument("--json", action="store_true", help="print JSON instead of text")
    st.add_argument("--plot", type=Path, default=None, metavar="FILE",
                    help="plot the RMS and max error per trial (PNG, SVG, PDF)")  # fmt: skip
    st.set_defaults(func=run_status)

    rp = sub.add_parser("replay", help="the measured trials in Meshcat, as one HTML file")
    rp.add_argument("dir", type=Path, metavar="DIR")
    rp.add_argument("--html", type=Path, required=True, metavar="FILE")
    rp.set_defaults(func=run_replay)

    sim = sub.add_parser("simulate", help="run the next trial on a simulated robot, record it")
    sim.add_argument("dir", type=Path, metavar="DIR")
    sim.add_argument("--true", default="", metavar="EDIT,...",
                     help="edits that make the simulated true arm, e.g. payload=1.0@tool0 "
                     "(default: the set-up's true arm)")  # fmt: skip
    sim.add_argument("--noise", default="", metavar="K=V,...",
                     help="noise standard deviations: process [N m], position [rad], velocity "
                     "[rad/s], e.g. position=1e-4,velocity=1e-3")  # fmt: skip
    add_effects_argument(sim)
    sim.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    sim.add_argument("--log", type=Path, default=None, metavar="FILE",
                     help="keep the stand-in's log here (default: a temporary file)")  # fmt: skip
    sim.add_argument("--no-velocity", action="store_true", help="log no v:<joint> columns")
    sim.add_argument("--no-torque", action="store_true", help="log no tau:<joint> columns")
    sim.set_defaults(func=run_simulate)

    from twolink_pin.cli.session_run import add_run_parser

    add_run_parser(sub)
    ver = sub.add_parser("verify", help="read every committed file and check its checksum")
    ver.add_argument("dir", type=Path, metavar="DIR")
    ver.set_defaults(func=run_verify)

    rb = sub.add_parser("rollback", help="go back to trial K: later trials are deleted")
    rb.add_argument("dir", type=Path, metavar="DIR")
    rb.add_argument("trial", type=int, metavar="K", help="the trial to go back to (0: none)")
    rb.set_defaults(func=run_rollback)

    rc = sub.add_parser("recover", help="rebuild a lost manifest from the trials' own records")
    rc.add_argument("dir", type=Path, metavar="DIR")
    rc.set_defaults(func=run_recover)


def _open(args: argparse.Namespace, writable: bool) -> Any:
    """The session, its history checked (a writable open checks it itself)."""
    from twolink_pin.cli._session_open import open_session

    session = open_session(args.dir, writable=writable)
    if not writable:
        try:
            session.store.check()
        except BaseException:
            session.close()
            raise
    return session


def run_verify(args: argparse.Namespace) -> int:
    """``session verify``: read and check every committed file."""
    from twolink_pin.exceptions import SessionStoreError
    from twolink_pin.session.learning_session import LearningSession

    with LearningSession.open(args.dir, writable=False) as session:
        store = session.store
        found = store.damage(full=True)
        for damage in found:
            print(f"{damage.where(store.directory)} {damage.reason}")
        if found:
            from twolink_pin.session._verify import damage_message

            raise SessionStoreError(damage_message(store.directory, found[0], store.last))
        files = sum(len(r.files) for r in store.trials)
        plural = "s" if files != 1 else ""
        print(f"session {args.dir}: trials 0 to {store.last} verify ({files} file{plural} checked)")
    return 0


def run_rollback(args: argparse.Namespace) -> int:
    """``session rollback``: drop the trials after K (those may be damaged; 0 to K must
    verify)."""

    from twolink_pin.cli._session_open import open_session

    with open_session(args.dir, writable=True, check=False) as session:
        last = session.n_trials
        if not 0 <= args.trial <= last:
            raise InputError(f"K: expected a trial number from 0 to {last}, got {args.trial}", "K")
        session.store.check(upto=args.trial)
        session.rollback(args.trial)
        print(f"session {args.dir}: back at trial {args.trial} (deleted trials "
              f"{args.trial + 1} to {last}); next: trial {args.trial + 1} (twolink-ilc "
              f"session next {args.dir} --out u.csv)" if args.trial < last else
              f"session {args.dir}: already at trial {last}; nothing deleted")  # fmt: skip
    return 0


def run_recover(args: argparse.Namespace) -> int:
    """``session recover``: rebuild the manifest from the trials' own records."""
    from twolink_pin.session.store import SessionStore

    with SessionStore.recover(args.dir) as store:
        last = store.last
        print(f"session {args.dir}: manifest rebuilt from trials 0 to {last}; next: trial "
              f"{last + 1} (twolink-ilc session next {args.dir} --out u.csv)")  # fmt: skip
    return 0


def run_new(args: argparse.Namespace) -> int:
    """``session new``: create the session directory."""
    from twolink_pin.session.learning_session import LearningSession

    check_setup_arguments(args)
    setup = setup_from_args(args, args.law, {})
    u0, source = None, None
    if args.from_dirs is not None:
        from twolink_pin.cli.run import first_input

        u0, source = first_input(
            replace(setup, u0=f"transfer:{args.from_dirs}"), args.transfer_params, "--from"
        )
    try:
        created = LearningSession.create(
            args.dir, setup, feedback_mode=args.fb_mode, u0=u0, u0_source=source
        )
    except InputError as exc:  # the set-up's law or tool path refused: name the flag
        flag = {"law": "--law", "path": "--path"}.get(str(exc.argument))
        if flag is None:
            raise
        raise InputError(f"{flag}: {exc}", flag) from None
    with created as session:
        plan = session.plan
        kp, kd = plan.gains
        print(f"session {args.dir}: robot {getattr(setup, 'robot', 'paper')}, law {args.law}, "
              f"{len(plan.joint_names)} joints, N={plan.n_samples} at dt={plan.dt:g} s, PD "
              f"{plan.feedback_mode} kp {_numbers(kp)} kd {_numbers(kd)}{_tool(setup)}; next: "
              "trial 1 "
              f"(twolink-ilc session next {args.dir} --out u.csv)")  # fmt: skip
    return 0


def _tool(setup: Any) -> str:
    """``", tool FRAME on the path SPEC (log columns x:FRAME, ...)"``, or ``""`` without one."""
    if setup.tool is None:
        return ""
    frame = setup.tool
    return f", tool {frame} on the path {setup.path} (log columns x:{frame}, y:{frame}, z:{frame})"


def _numbers(values: Any) -> str:
    return ",".join(f"{float(v):.4g}" for v in values)


def run_next(args: argparse.Namespace) -> int:
    """``session next``: write the next input file."""
    from twolink_pin.session.feedforward_io import write_feedforward

    check_out_file(args.out, "--out")
    with _open(args, writable=False) as session:
        ff = session.next_input()
        path = write_feedforward(args.out, ff, format=args.format)
        print(f"trial {session.n_trials + 1}: wrote {path} ({ff.t.shape[0]} samples at "
              f"dt={ff.dt:g} s, joints {', '.join(ff.joint_names)})")  # fmt: skip
    return 0


def run_record(args: argparse.Namespace) -> int:
    """``session record``: learn from a log."""
    with _open(args, writable=True) as session:
        try:
            outcome = session.record(args.measured, t0=args.t0, allow_repeat=args.allow_repeat)
        except ImportError as exc:  # a bag without the rosbags library
            raise InputError(f"{args.measured}: {exc}", "measured") from None
        print(outcome.summary())
    return 0


def run_status(args: argparse.Namespace) -> int:
    """``session status``: the trials so far."""
    from twolink_pin.session.report import plot_errors, status, status_lines

    if args.plot is not None:
        check_out_file(args.plot, "--plot")
        if args.plot.suffix.lower() not in (".png", ".svg", ".pdf"):
            raise InputError(
                f"--plot: expected a .png, .svg or .pdf file, got {str(args.plot)!r}", "--plot"
            )
    with _open(args, writable=False) as session:
        info = status(session)
        if args.json:
            print(json.dumps(info, indent=2))
        else:
            print("\n".join(status_lines(info)))
        if args.plot is not None:
            print(f"plot: {plot_errors(session, args.plot)}")
    return 0


def run_replay(args: argparse.Namespace) -> int:
    """``session replay``: the measured trials as an HTML page."""
    from twolink_pin.session.report import write_replay

    check_out_file(args.html, "--html")
    with _open(args, writable=False) as session:
        print(f"replay: {write_replay(session, args.html)}")
    return 0


def parse_noise(text: str) -> Any:
    """``"position=1e-4,velocity=1e-3"`` -> a :class:`~twolink_pin.Noise` (``None`` if empty).

    Raises:
        InputError: an item that is not ``key=number`` with a key of process, position,
            velocity.
    """
    from twolink_pin.sim.records import Noise

    values: dict[str, float] = {}
    for item in parse_list(text):
        key, sep, value = (part.strip() for part in item.partition("="))
        try:
            if not sep or key not in _NOISE_KEYS:
                raise ValueError
            values[key] = float(value)
        except ValueError:
            raise InputError(
                f"--noise: expected items key=number with keys {', '.join(_NOISE_KEYS)}, got "
                f"{item!r}",
                "--noise",
            ) from None
    return Noise(**values) if values else None


def parse_true(text: str) -> dict[str, float]:
    """``--true`` edits as the set-up's ``true_params``."""
    from twolink_pin.model.edits import parse_edits

    return dict(parse_edits(text, "--true"))


def run_simulate(args: argparse.Namespace) -> int:
    """``session simulate``: the next trial on a stand-in robot, recorded as a real log."""
    from twolink_pin.session.stand_in import StandInRobot, simulate_next
    from twolink_pin.sim.effects_spec import parse_effects

    edits, noise = parse_true(args.true), parse_noise(args.noise)
    effects = parse_effects(args.true_effects)
    if args.log is not None:
        check_out_file(args.log, "--log")
        if args.log.suffix.lower() not in (".csv", ".npz"):
            raise InputError(f"--log: expected a .csv or .npz file, got {str(args.log)!r}", "--log")
    with _open(args, writable=True) as session:
        true_arm = session.setup.with_true(edits).arms()[0]
        options = dataclasses.replace(session.plan.options, effects=effects)
        if effects is not None and effects.elasticity is not None:
            from twolink_pin.sim.elastic_limits import warn_elastic_limits

            plan = session.plan
            kd = plan.feedback.kd if plan.feedback is not None else None
            warn_elastic_limits(
                true_arm.model, effects.elasticity, [plan.q_ref[0], plan.q_ref[-1]], kd,
                plan.dt, substeps=options.substeps, feedback_mode=plan.feedback_mode,
            )  # fmt: skip
        robot = StandInRobot.for_session(
            session, true_arm, noise=noise, seed=args.seed, options=options,
            log_velocity=not args.no_velocity, log_torque=not args.no_torque,
        )  # fmt: skip
        outcome = simulate_next(session, robot, args.log)
        print(outcome.summary())
    return 0
