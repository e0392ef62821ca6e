"""What a learning session holds, for people: a status record, its text, a plot and a replay.

:func:`status` reads only the configuration, the manifest (no trial file) and, for a session run
on a robot, its aborted trials (:mod:`~twolink_pin.session.robot_aborts`); :func:`plot_errors`
draws the per-trial RMS and max errors; :func:`write_replay` writes the measured trials as a
self-contained Meshcat page (:class:`~twolink_pin.Replay`), the reference as a ghost arm.
These back ``twolink-ilc session status`` and ``session replay``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.session.learning_session import LearningSession

__all__ = ["plot_errors", "status", "status_lines", "write_replay"]


#: a trial's tool-sensor entries, reported when its log had x:, y:, z: columns
_TOOL_KEYS = ("tool_from_log", "tool_frame", "tool_rms_mm", "tool_max_mm")


def status(session: LearningSession) -> dict[str, Any]:
    """The session as a JSON-ready dict.

    Keys: ``directory``, ``robot``, ``law``, ``joint_names``, ``n_samples``, ``dt`` [s],
    ``horizon`` [s], ``feedback_mode``, ``trials_recorded``, ``next_trial``, ``trials`` (one
    dict per recorded trial: ``index``, ``rms_error`` and ``max_error`` [``error_unit``],
    ``source``, ``resampled``, ``v_from_log``, ``tau_from_log``, ``files``; with a tool sensor's
    ``x:<frame>``, ``y:<frame>``, ``z:<frame>`` columns also ``tool_from_log``, ``tool_frame``
    and, for a set-up with a tool path, ``tool_rms_mm`` and ``tool_max_mm``), ``tolerance``
    (the set-up's
    ``tol``: the RMS error at which the session has converged), ``error_unit`` (``"rad"``,
    ``"m"`` on prismatic joints only, or ``"rad or m"``), ``converged`` (whether a
    trial reached it), ``converged_at`` (the first trial that did, or ``None``), ``setup``
    (the whole set-up) and ``u0_source`` (where the first input came from: ``kind`` zero,
    model, given or transfer, with the transfer's ``directories``, ``parameters``,
    ``estimates`` and ``report``) and ``robot_aborts`` (the trials a robot aborted, never
    recorded: :mod:`~twolink_pin.session.robot_aborts`). A trial run on a robot
    (``session run``) also has ``robot``: its robot log's figures (``cycles``,
    ``missed_cycles``, ``clipped_samples``, ``home_q_residual`` [rad], ``home_v_residual``
    [rad/s]).
    """
    from twolink_pin.session.robot_aborts import read_aborts

    plan = session.plan
    trials = []
    for record in session.store.trials[1:]:
        meta = dict(record.meta)
        trials.append(
            {
                "index": record.index,
                **{k: meta.get(k) for k in ("rms_error", "max_error", "source")},
                **{k: meta.get(k) for k in ("resampled", "v_from_log", "tau_from_log")},
                "files": sorted(record.files),
                **{k: meta[k] for k in _TOOL_KEYS if k in meta},
                **({"robot": dict(meta["robot"])} if isinstance(meta.get("robot"), dict) else {}),
            }
        )
    tol = float(plan.setup.tol)
    rms = [r.meta.get("rms_error") for r in session.store.trials[1:]]
    reached = [k for k, e in enumerate(rms, start=1) if isinstance(e, float) and e < tol]
    return {
        "directory": str(session.directory),
        "robot": getattr(plan.setup, "robot", "paper"),
        "law": plan.setup.law.name,
        "joint_names": list(plan.joint_names),
        "n_samples": plan.n_samples,
        "dt": plan.dt,
        "horizon": plan.n_samples * plan.dt,
        "feedback_mode": plan.feedback_mode,
        "trials_recorded": session.n_trials,
        "next_trial": session.n_trials + 1,
        "trials": trials,
        "tolerance": tol,
        "converged": bool(reached),
        "converged_at": reached[0] if reached else None,
        "error_unit": plan.error_unit,
        "setup": plan.config["setup"],
        "u0_source": dict(
            session.store.trials[0].meta.get("u0_source", {"kind": plan.config["setup"].get("u0")})
        ),
        "robot_aborts": read_aborts(session.directory),
    }


def status_lines(info: dict[str, Any]) -> list[str]:
    """:func:`status` as the lines ``twolink-ilc session status`` prints."""
    joints = info["joint_names"]
    u = info.get("error_unit", "rad")
    lines = [
        f"session {info['directory']}: robot {info['robot']}, law {info['law']}, "
        f"{len(joints)} joints ({', '.join(joints)})",
        f"grid: N={info['n_samples']} samples at dt={info['dt']:g} s ({info['horizon']:g} s); "
        f"PD loop {info['feedback_mode']}",
        f"trials recorded: {info['trials_recorded']}; next: trial {info['next_trial']}",
        f"tolerance: rms {info['tolerance']:.3e} {u}; "
        + (
            f"converged at trial {info['converged_at']}"
            if info["converged"]
            else "not converged yet"
        ),
    ]
    source = info.get("u0_source") or {}
    if source.get("kind") == "transfer":
        lines.append(f"first input: transfer from {', '.join(source['directories'])}")
    elif source:
        lines.append(f"first input: {source.get('kind')}")
    for trial in info["trials"]:
        how = "resampled" if trial["resampled"] else "on the grid"
        tau = "tau logged" if trial["tau_from_log"] else "tau rebuilt"
        tool = (f"; tool rms {trial['tool_rms_mm']:.4f} mm, max {trial['tool_max_mm']:.4f} mm"
                if "tool_rms_mm" in trial else "")  # fmt: skip
        lines.append(
            f"trial {trial['index']}: rms {trial['rms_error']:.3e} {u}, max "
            f"{trial['max_error']:.3e} {u} ({how}, {tau}; {Path(str(trial['source'])).name})" + tool
        )
        if "robot" in trial:
            lines.append(f"  on the robot: {_robot_figures(trial['robot'])}; ran to its end")
    for abort in info.get("robot_aborts", []):
        figures = f" ({_robot_figures(abort['robot'])})" if "robot" in abort else ""
        lines.append(
            f"aborted before trial {abort.get('before_trial')}, {abort.get('stage')}: "
            f"{abort.get('cause')} at sample {abort.get('sample')}: {abort.get('message')}"
            + figures
        )
    return lines


def _robot_figures(robot: dict[str, Any]) -> str:
    """A robot log's figures in words: the homing residual, missed cycles, clipped samples."""
    home = (
        f"home residual {robot['home_q_residual']:.2e} rad, {robot['home_v_residual']:.2e} rad/s; "
        if "home_q_residual" in robot
        else ""
    )
    return (
        f"{home}missed cycles {robot.get('missed_cycles')}, clipped samples "
        f"{robot.get('clipped_samples')}"
    )


def plot_errors(session: LearningSession, path: str | os.PathLike[str]) -> Path:
    """Plot the RMS and max error per trial (log scale) to ``path`` (PNG, SVG, PDF by suffix).

    Returns:
        The path written.
    """
    from matplotlib.figure import Figure

    from twolink_pin._io import atomic_write_bytes

    info = status(session)
    fig = Figure(figsize=(6.0, 3.6), layout="constrained")
    ax = fig.add_subplot()
    index = [t["index"] for t in info["trials"]]
    if index:
        ax.semilogy(index, [t["rms_error"] for t in info["trials"]], "o-", label="RMS error")
        ax.semilogy(index, [t["max_error"] for t in info["trials"]], "s--", label="max error")
        ax.axhline(info["tolerance"], color="0.4", linestyle=":", label="tolerance (RMS)")
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no trial recorded yet", ha="center", va="center")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"error [{info['error_unit']}]")
    ax.set_title(f"{Path(info['directory']).name}: {info['robot']}, law {info['law']}")
    ax.grid(True, which="both", alpha=0.3)
    out = Path(path)
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format=out.suffix.lstrip(".").lower() or "png")
    return atomic_write_bytes(out, buffer.getvalue())


def write_replay(session: LearningSession, path: str | os.PathLike[str]) -> Path:
    """The measured trials in Meshcat, one after the other, as one HTML file.

    Raises:
        InputError: no trial recorded yet.
    """
    from twolink_pin.exceptions import InputError
    from twolink_pin.viewer.playback import Replay

    history = session.history
    if history.n_trials == 0:
        raise InputError("session: no trial recorded yet; nothing to replay", "session")
    labels = [
        f"trial {k}: rms {e:.2e} {session.plan.error_unit}"
        for k, e in enumerate(history.rms_error.tolist(), start=1)
    ]
    replay = Replay(
        session.plan.model_arm, history.outputs, session.plan.dt,
        reference=history.reference, labels=labels,
    )  # fmt: skip
    return replay.to_html(Path(path), title=f"twolink-ilc session {session.directory.name}")
