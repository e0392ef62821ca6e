r"""What a feedforward model learns from: one converged trial, :class:`TransferTrial`.

A record holds the reference the trial tracked (positions, velocities and accelerations at
:math:`t_j = j\,\Delta t`, ``j = 0..N``), the feedforward it ran (``u``, ``(N, nv)``, held over
each sample), the measured joint angles on the ILC samples (``q_meas``, ``(N, nv)``) and, when
known, the applied torque (``tau``). It comes from

- a ``twolink-ilc run --save-transfer`` directory (the file :data:`TRIAL_FILE` it writes, also
  written by :func:`save_trial`), or from an :class:`ilc.ILCResult` in Python
  (:func:`trial_from_result`);
- a session directory (:func:`trial_from_session`: its best recorded trial).

:func:`load_trials` reads any list of such directories.
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from twolink_pin._io import atomic_write_bytes
from twolink_pin._validation import FloatArray, as_matrix
from twolink_pin.exceptions import InputError

#: the file a run directory keeps its converged trial in (apart from other trial files)
TRIAL_FILE = "transfer_trial.npz"
_ARRAYS = ("q_ref", "v_ref", "a_ref", "u", "q_meas")


@dataclass(frozen=True, eq=False)
class TransferTrial:
    """One converged trial: the reference, the feedforward that tracked it and what was measured.

    Attributes:
        robot: the robot's name as given (``"ur5_robot"``, a URDF path, ``"paper"``).
        joint_names: the joints, the columns' order.
        dt: sample time [s], > 0.
        q_ref: reference positions ``(N+1, nv)`` [rad].
        v_ref: reference velocities ``(N+1, nv)`` [rad/s].
        a_ref: reference accelerations ``(N+1, nv)`` [rad/s^2].
        u: the feedforward ``(N, nv)`` [N m], ``u[j]`` held over ``[t_j, t_{j+1})``.
        q_meas: measured angles on the ILC samples ``(N, nv)`` [rad] of the trial ``u`` ran.
        tau: the joint torque ``(N, nv)`` [N m] the trial applied (what the actuators gave,
            as a torque sensor or motor currents report; the command when that is all a log
            has), or ``None``.
        tau_cmd: the commanded torque ``(N, nv)`` [N m] (feedforward + feedback, before any
            actuator lag), when logged apart from ``tau``; else ``None``.
        rms_error: that trial's RMS tracking error [rad].
        source: where the record came from (a directory, ``"python"``).
    """

    robot: str
    joint_names: tuple[str, ...]
    dt: float
    q_ref: FloatArray
    v_ref: FloatArray
    a_ref: FloatArray
    u: FloatArray
    q_meas: FloatArray
    tau: FloatArray | None = None
    tau_cmd: FloatArray | None = None
    rms_error: float = float("nan")
    source: str = "python"

    def __post_init__(self) -> None:
        names = tuple(str(n) for n in self.joint_names)
        nv = len(names)
        if nv == 0:
            raise InputError("joint_names: expected at least one joint", "joint_names")
        if not (isinstance(self.dt, (int, float)) and np.isfinite(self.dt) and self.dt > 0):
            raise InputError(f"dt: expected a finite sample time > 0 [s], got {self.dt!r}", "dt")
        q_ref = as_matrix("q_ref", self.q_ref, (None, nv))
        n = q_ref.shape[0] - 1
        if n < 2:
            raise InputError(f"q_ref: expected at least 3 samples, got {n + 1}", "q_ref")
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "dt", float(self.dt))
        object.__setattr__(self, "q_ref", q_ref)
        for name in ("v_ref", "a_ref"):
            object.__setattr__(self, name, as_matrix(name, getattr(self, name), (n + 1, nv)))
        for name in ("u", "q_meas"):
            object.__setattr__(self, name, as_matrix(name, getattr(self, name), (n, nv)))
        for name in ("tau", "tau_cmd"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, as_matrix(name, getattr(self, name), (n, nv)))
        if self.tau_cmd is not None and self.tau is None:
            raise InputError("tau_cmd: a command apart from tau needs tau as well", "tau_cmd")

    @property
    def nv(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def n_samples(self) -> int:
        """Input samples N."""
        return int(self.u.shape[0])


def trial_from_result(setup: Any, result: Any, source: str = "python") -> TransferTrial:
    """The best trial of an ILC run of ``setup`` (an :class:`~twolink_pin.experiments.setup.
    ILCSetup`) as a record.

    Args:
        setup: the run's set-up (its robot, reference and grid).
        result: the :class:`ilc.ILCResult` of :meth:`ILCSetup.run`.
        source: recorded as :attr:`TransferTrial.source`.

    Raises:
        InputError: the run recorded no trial, or ran on the linear plant (deviation
            coordinates: no arm torques to learn from).
    """
    if getattr(setup, "plant", "nonlinear") != "nonlinear":
        raise InputError("result: a transfer trial needs the nonlinear plant", "result")
    rms = np.asarray(result.rms_error, float)
    if rms.size == 0 or not np.any(np.isfinite(rms)):
        raise InputError("result: the run recorded no finite trial", "result")
    best = int(np.nanargmin(rms))
    model = setup.model_arm()
    ref = setup.make_reference(model)
    tau = tau_cmd = None
    plant = result.extra.get("plant")
    last = getattr(plant, "last_result", None)
    if last is not None and best == rms.size - 1:
        n = setup.n_samples
        tau = np.asarray(last.tau)[:n]
        if last.tau_cmd is not None and not np.array_equal(last.tau_cmd[:n], tau):
            tau_cmd = np.asarray(last.tau_cmd)[:n]
    return TransferTrial(
        robot=str(setup.robot), joint_names=tuple(model.joint_names), dt=float(setup.dt),
        q_ref=ref.q, v_ref=ref.v, a_ref=ref.a, u=np.asarray(result.u[best]),
        q_meas=np.asarray(result.y[best]), tau=tau, tau_cmd=tau_cmd, rms_error=float(rms[best]),
        source=source,
    )  # fmt: skip


def save_trial(directory: str | os.PathLike[str], trial: TransferTrial) -> Path:
    """Write ``trial`` to ``directory/`` :data:`TRIAL_FILE` (atomically)."""
    arrays = {name: getattr(trial, name) for name in _ARRAYS}
    for name in ("tau", "tau_cmd"):
        if getattr(trial, name) is not None:
            arrays[name] = getattr(trial, name)
    meta = {"robot": trial.robot, "joint_names": list(trial.joint_names), "dt": trial.dt,
            "rms_error": trial.rms_error}  # fmt: skip
    buf = io.BytesIO()
    np.savez(buf, meta=np.array(json.dumps(meta)), **arrays)
    return atomic_write_bytes(Path(directory) / TRIAL_FILE, buf.getvalue())


def read_trial(path: str | os.PathLike[str]) -> TransferTrial:
    """Read a record written by :func:`save_trial` (``path``: the file or its directory).

    Raises:
        InputError: no such file, or not a transfer trial.
    """
    p = Path(path)
    p = p / TRIAL_FILE if p.is_dir() else p
    try:
        with np.load(p, allow_pickle=False) as npz:
            meta = json.loads(str(npz["meta"]))
            arrays = {name: np.array(npz[name]) for name in _ARRAYS}
            tau = np.array(npz["tau"]) if "tau" in npz.files else None
            tau_cmd = np.array(npz["tau_cmd"]) if "tau_cmd" in npz.files else None
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"trials: cannot read a transfer trial from {str(p)!r}: {exc}",
                         "trials") from None  # fmt: skip
    return TransferTrial(
        robot=str(meta["robot"]), joint_names=tuple(meta["joint_names"]), dt=float(meta["dt"]),
        tau=tau, tau_cmd=tau_cmd, rms_error=float(meta["rms_error"]), source=str(p.parent),
        **arrays,
    )  # fmt: skip


def trial_from_session(directory: str | os.PathLike[str]) -> TransferTrial:
    """The best recorded trial of a learning session directory (opened read-only).

    Raises:
        InputError: the session has no recorded trial.
        SessionStoreError: not a session directory.
    """
    from twolink_pin.session.learning_session import LearningSession

    with LearningSession.open(directory, writable=False) as session:
        hist = session.history
        if hist.n_trials == 0:
            raise InputError(
                f"trials: the session {str(directory)!r} has no recorded trial", "trials"
            )
        best = int(np.argmin(hist.rms_error))
        setup = session.setup
        ref = setup.make_reference(session.plan.model_arm)
        return TransferTrial(
            robot=str(setup.robot), joint_names=tuple(hist.joint_names), dt=float(setup.dt),
            q_ref=ref.q, v_ref=ref.v, a_ref=ref.a, u=hist.inputs[best],
            q_meas=hist.outputs[best], tau=hist.torques[best],
            rms_error=float(hist.rms_error[best]), source=str(directory),
        )  # fmt: skip


def load_trials(directories: Sequence[str | os.PathLike[str]]) -> list[TransferTrial]:
    """One record per directory: a run's :data:`TRIAL_FILE`, else a session's best trial.

    Raises:
        InputError: a directory that is neither (the message names it and what was expected).
    """
    from twolink_pin.session._store_files import CONFIG, MANIFEST

    out = []
    for d in directories:
        p = Path(d)
        if (p / TRIAL_FILE).is_file() or p.is_file():
            out.append(read_trial(p))
        elif (p / MANIFEST).is_file() or (p / CONFIG).is_file():
            out.append(trial_from_session(p))
        else:
            raise InputError(
                f"trials: {str(p)!r} holds no transfer trial: expected a run directory written "
                f"with --save-transfer ({TRIAL_FILE}) or a session directory",
                "trials",
            )
    return out
