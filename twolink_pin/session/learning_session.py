r"""Learning on a real robot, one recorded trial at a time: :class:`LearningSession`.

::

    session = LearningSession.create("sess", ILCSetup(...))   # config + the first input
    ff = session.next_input()          # Feedforward: t, tau_ff, q_ref, v_ref per joint
    write_feedforward("u.csv", ff)     # ... the robot runs it and logs the joints ...
    outcome = session.record("measured.csv")                  # learn: the next input
    outcome.rms_error, outcome.max_error, session.history.rms_error
    session.close()

    with LearningSession.open("sess") as session:             # days later, or after a crash
        session.record("measured_2.csv")

``record`` reads and checks the log (:mod:`~twolink_pin.session.trial_io`,
:func:`~twolink_pin.session.resample.align_trial`: a bad log is refused with a
:class:`~twolink_pin.exceptions.TrialLogError` naming the column and the sample, and the
session is untouched), puts it on the ILC grid, takes the error :math:`e_k = r - q_k` and
computes the next input with the session's law, exactly as :func:`ilc.run` would after the
same trial: ``law.update(u_k, e_k, trial_k)`` on a
:class:`~twolink_pin.session.recorded_plant.RecordedPlant` holding the measured trajectory, so
a model-based law linearises the model arm along the *measured* ``q``, ``v`` and applied
``tau`` (rebuilt from the feedforward and the PD gains on the measured state when the log has
no torque). Only then is the trial committed to the store, atomically.

Each trial directory holds ``measured.<csv|npz>`` (the log as given; a bag or a
:class:`~twolink_pin.session.measured.MeasuredTrial` is kept as ``.npz``), ``aligned.npz``
(``t``, ``q``, ``v``, ``tau``, ``e`` on the grid) and ``next_input.csv`` (the
:class:`~twolink_pin.session.feedforward_io.Feedforward` of the next trial); trial 0 holds the
first ``next_input.csv``. The law keeps no state of its own between trials (see
:mod:`twolink_pin.session.plan`), so :meth:`LearningSession.open` rebuilds it from the
configuration. An adaptive model-based law (``LawSpec(adapt=...)``) identifies its model from
the trials so far: its state is those trials, which :meth:`LearningSession.record` gives it from
the store (``aligned.npz``) whenever the law has not seen them (after :meth:`open`, a
:meth:`rollback` or a refused trial), so a session reopened after every trial gives the inputs
of one kept open; each trial's estimate is kept in its meta (``adapt``,
:attr:`LearningSession.estimates`). The store's guarantees (atomic commits, a killed process
leaves the last complete trial, one writer at a time) are in :mod:`twolink_pin.session.store`.
"""

from __future__ import annotations

import hashlib
import io
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin._validation import as_matrix
from twolink_pin.exceptions import InputError, SessionStoreError, TrialLogError
from twolink_pin.session._table import as_path, read_log_bytes, write_npz
from twolink_pin.session.feedforward_io import Feedforward, read_feedforward, write_feedforward
from twolink_pin.session.history import SessionHistory, TrialOutcome
from twolink_pin.session.measured import MeasuredTrial
from twolink_pin.session.plan import SessionPlan, error_norms
from twolink_pin.session.recorded_plant import rebuild_torque
from twolink_pin.session.resample import align_trial
from twolink_pin.session.store import SessionStore
from twolink_pin.session.tool_log import tool_meta
from twolink_pin.session.trial_io import read_trial, write_trial

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.experiments.setup import ILCSetup

FloatArray = NDArray[np.float64]

__all__ = ["ALIGNED", "NEXT_INPUT", "LearningSession"]

#: file names inside a trial directory
NEXT_INPUT, ALIGNED = "next_input.csv", "aligned.npz"


def _feedforward_bytes(ff: Feedforward) -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        return write_feedforward(Path(tmp) / NEXT_INPUT, ff).read_bytes()


class LearningSession:
    """A learning session in a directory (see the module doc).

    Make one with :meth:`create` or :meth:`open`; use it as a context manager (or call
    :meth:`close`) to release the directory's write lock.

    Attributes:
        store: the :class:`~twolink_pin.session.store.SessionStore` underneath.
        plan: the :class:`~twolink_pin.session.plan.SessionPlan` (grid, reference, law).
    """

    def __init__(self, store: SessionStore, plan: SessionPlan) -> None:
        self.store, self.plan = store, plan
        self._next: tuple[int, Feedforward] | None = None
        self._law_synced: int | None = None  # the trial the adaptive law's state is at

    @classmethod
    def create(
        cls,
        directory: str | os.PathLike[str],
        setup: ILCSetup,
        *,
        feedback_mode: str | None = None,
        u0: ArrayLike | None = None,
        align: dict[str, Any] | None = None,
        u0_source: dict[str, Any] | None = None,
    ) -> LearningSession:
        """Start a session: write the configuration and the first input (trial 0).

        Args:
            directory: a new or empty directory (created if missing).
            setup: robot, model arm, reference, ``dt``, ``N``, feedback gains and law.
            feedback_mode: the robot's PD loop: ``"sampled"`` (at the ILC rate, held over each
                sample; default) or ``"continuous"`` (much faster than the ILC grid).
            u0: the first feedforward ``(N, n)`` [N m]; default the set-up's (zeros, or the
                model arm's inverse dynamics with ``u0="model"``).
            align: alignment options (:data:`~twolink_pin.session.plan.ALIGN_DEFAULTS`).
            u0_source: where ``u0`` came from (JSON-able, kept in trial 0's meta and shown by
                ``status``); default ``{"kind": setup.u0}`` (``"given"`` with ``u0``).

        Returns:
            The session, open for writing, with no trial recorded.

        Raises:
            InputError: a set-up a session cannot learn on (e.g. an adaptive law's unknown
                payload frame), or a bad ``u0``.
            SessionStoreError: the directory holds a session or other files.
            SessionLockedError: another process holds the directory.
        """
        config, resolved = SessionPlan.configure(setup, feedback_mode, align)
        plan = SessionPlan(config, resolved=resolved)
        if plan.feedback is not None and plan.feedback_mode == "sampled":
            # an unstable sampled loop: refuse it now
            setup.check_feedback(
                plan.model_arm, model=plan.model_arm, reference=plan.reference, gains=plan.gains
            )
        check_adapt = getattr(setup.law, "check_adapt", None)
        if callable(check_adapt):  # an adaptive law: unknowns of the model, trials long enough
            check_adapt(setup, plan.model_arm)
        shape = (plan.n_samples, len(plan.joint_names))
        first = plan.first_input() if u0 is None else as_matrix("u0", u0, shape)
        files = {NEXT_INPUT: _feedforward_bytes(plan.feedforward(first))}
        if u0_source is None:
            u0_source = {"kind": "given" if u0 is not None else str(setup.u0)}
        meta = {"kind": "initial", "u0_source": dict(u0_source)}
        store = SessionStore.create(directory, config, files, meta)
        return cls(store, plan)

    @classmethod
    def open(
        cls, directory: str | os.PathLike[str], *, writable: bool = True, check: bool = True
    ) -> LearningSession:
        """Open a session at its last complete trial.

        Args:
            directory: the session directory.
            writable: take the write lock (needed by :meth:`record` and :meth:`rollback`);
                ``False`` reads only and changes nothing.
            check: when ``writable``, refuse a session whose history does not verify
                (:meth:`SessionStore.check <twolink_pin.session.store.SessionStore.check>`);
                ``False`` lets :meth:`rollback` drop damaged trials.

        Raises:
            SessionStoreError: not a session, written by an incompatible version, or (when
                ``writable`` and ``check``) a committed file missing, replaced or changed.
            SessionLockedError: ``writable`` and another process is recording.
        """
        store = SessionStore.open(directory, writable=writable, check=check)
        try:
            plan = SessionPlan(store.config, str(Path(directory) / "config.json"))
        except BaseException:
            store.close()
            raise
        return cls(store, plan)

    def close(self) -> None:
        """Release the write lock (the session can still be read)."""
        self.store.close()

    def __enter__(self) -> LearningSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        mode = "writable" if self.writable else "read-only"
        return (
            f"LearningSession({str(self.directory)!r}, {self.n_trials} trials, law "
            f"{self.setup.law.name!r}, {len(self.joint_names)} joints, N={self.plan.n_samples}, "
            f"dt={self.plan.dt:g} s, {mode})"
        )

    # -- reading ---------------------------------------------------------------------------

    @property
    def directory(self) -> Path:
        """The session directory."""
        return self.store.directory

    @property
    def writable(self) -> bool:
        """Whether this object holds the write lock."""
        return self.store.writable

    @property
    def setup(self) -> ILCSetup:
        """The session's set-up."""
        return self.plan.setup

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The robot's joints (the URDF's names), the columns' order."""
        return self.plan.joint_names

    @property
    def n_trials(self) -> int:
        """Trials recorded so far (the store's last trial)."""
        return self.store.last

    def next_input(self) -> Feedforward:
        """The input to run next: grid times, feedforward torques and the PD reference."""
        last = self.store.last
        if self._next is None or self._next[0] != last:
            self.store.read_bytes(last, NEXT_INPUT)  # checks it against its checksum
            path = self.store.trial(last).file(NEXT_INPUT)
            self._next = (last, read_feedforward(path, self.joint_names))
        return self._next[1]

    @property
    def history(self) -> SessionHistory:
        """Every recorded trial: inputs, measured outputs, errors, RMS and max errors."""
        store, plan = self.store, self.plan
        n, nj = plan.n_samples, len(plan.joint_names)
        inputs, arrays, rms, mx, sources = [], [], [], [], []
        for record in store.trials:
            store.read_bytes(record.index, NEXT_INPUT)
            inputs.append(read_feedforward(record.file(NEXT_INPUT), plan.joint_names).tau_ff)
            if record.index == 0:
                continue
            with np.load(io.BytesIO(store.read_bytes(record.index, ALIGNED))) as npz:
                arrays.append([np.array(npz[k]) for k in ("q", "v", "tau", "e")])
            rms.append(float(record.meta["rms_error"]))
            mx.append(float(record.meta["max_error"]))
            sources.append(str(record.meta.get("source", "")))
        q, v, tau, e = (
            np.array([a[i] for a in arrays]).reshape(len(arrays), n, nj) for i in range(4)
        )
        return SessionHistory(
            plan.t, plan.joint_names, plan.target, np.array(inputs), q, v, tau, e,
            np.array(rms), np.array(mx), tuple(sources),
        )  # fmt: skip

    @property
    def estimates(self) -> list[dict[str, Any]]:
        """An adaptive law's estimate after each recorded trial (each trial's meta ``adapt``:
        ``values``, ``standard_errors``, ...; see :class:`~twolink_pin.learning.adaptive.
        AdaptiveModel`); empty for a fixed-model law."""
        return [dict(r.meta["adapt"]) for r in self.store.trials if "adapt" in r.meta]

    def _sync_adaptive(self, law: Any) -> None:
        """Give an adaptive law the stored trials 1..last as its state (see the module doc)."""
        adaptive = getattr(law, "adaptive", None)
        if adaptive is None or self._law_synced == self.store.last:
            return
        from twolink_pin.learning.adaptive import trial_from_arrays

        plan, history = self.plan, self.history
        trials, inputs = [], []
        for i in range(history.outputs.shape[0]):
            q, tau = history.outputs[i], history.torques[i]
            data = trial_from_arrays(q, tau, plan.n_samples, plan.dt)
            if data is not None:
                trials.append(data)
                inputs.append(history.inputs[i])
        adaptive.restore(trials, inputs, self.estimates)
        self._law_synced = self.store.last

    # -- learning --------------------------------------------------------------------------

    def record(
        self,
        measured: MeasuredTrial | str | os.PathLike[str],
        *,
        t0: float | None = None,
        attachments: Mapping[str, bytes] | None = None,
        extra_meta: Mapping[str, Any] | None = None,
        allow_repeat: bool = False,
        max_gap: float | None = None,
    ) -> TrialOutcome:
        """Learn from one measured trial: check and align it, compute the next input, commit.

        Args:
            measured: the robot's log of the trial just run with :meth:`next_input`: a
                :class:`~twolink_pin.session.measured.MeasuredTrial`, or the path of a
                ``.csv``, ``.npz`` or ROS 2 bag (:func:`~twolink_pin.session.trial_io.
                read_trial`). Columns ``t``, ``q:<joint>``, optionally ``v:<joint>`` and
                ``tau:<joint>`` (the total applied torque).
            t0: the log time of the trial's start [s]; default the log's first timestamp.
            attachments: more files of the trial, ``{name: bytes}``, committed with it (e.g. a
                runner's whole robot log, ``robot_log.npz``).
            extra_meta: more JSON-ready entries of the trial's manifest meta (e.g. ``"robot"``).
            allow_repeat: record a log file equal (SHA-256) to an earlier trial's; refused by
                default, as the same file given twice is a mistake far more often than a
                robot that logged the same bytes twice.
            max_gap: the largest step between log timestamps accepted, in sample periods;
                default the session's (5). A robot runner that logs its missed cycles itself
                passes a larger one (:mod:`twolink_pin.robots.session_run`).

        Returns:
            The trial's :class:`~twolink_pin.session.history.TrialOutcome`.

        Raises:
            TrialLogError: a log that cannot be right (the message names the column and the
                sample); the session is unchanged.
            InputError: the law gave a non-finite input; the session is unchanged.
            SessionStoreError: the session is open read-only.
        """
        if not self.writable:
            where = str(self.directory)
            raise SessionStoreError(
                f"{where}: opened read-only (or closed); open it with writable=True to record",
                where,
            )
        plan = self.plan
        if not isinstance(allow_repeat, bool):
            raise InputError(
                f"allow_repeat: expected True or False, got {allow_repeat!r}", "allow_repeat"
            )
        trial, raw, name = self._load(measured)
        if raw is not None and not allow_repeat:
            self._refuse_repeat(raw, measured)
        aligned = align_trial(
            trial, plan.dt, plan.n_samples, plan.joint_names, t0=t0,
            method=plan.align["method"],
            max_gap=plan.align["max_gap"] if max_gap is None else max_gap,
            q_limits=plan.q_limits(), velocity_points=plan.align["velocity_points"],
        )  # fmt: skip
        ff = self.next_input()
        u = np.array(ff.tau_ff)
        tau = aligned.tau
        if tau is None:
            limit = plan.options.torque_limit
            tau = rebuild_torque(u, aligned.q, aligned.v, ff.q_ref, ff.v_ref, plan.feedback, limit)
        e = plan.target - aligned.q
        mask = plan.mask
        max_error, rms_error = error_norms(e, mask)
        law = plan.law
        self._sync_adaptive(law)
        plan.plant.load(aligned.q, aligned.v, tau)
        index = self.store.last + 1
        from ilc.law import Trial

        self._law_synced = None  # until the trial is committed
        with np.errstate(all="ignore"):
            u_next = np.asarray(
                law.update(u, e, Trial(index - 1, u, aligned.q, e, plan.target, plan.plant, mask)),
                dtype=np.float64,
            )
        if u_next.shape != u.shape or not np.all(np.isfinite(u_next)):
            raise InputError(
                f"measured: the law ({self.setup.law.name}) gave a non-finite next input from "
                f"trial {index} (max error {max_error:.3g} {plan.error_unit}); the session is "
                "unchanged",
                "measured",
            )
        next_ff = plan.feedforward(u_next)
        meta = {
            "kind": "trial",
            "rms_error": rms_error,
            "max_error": max_error,
            "source": trial.source or name,
            "measured_file": name,
            "resampled": aligned.resampled,
            "v_from_log": aligned.v_from_log,
            "tau_from_log": aligned.tau is not None,
            "t0": aligned.t0,
        }
        if aligned.tool is not None:
            meta.update(tool_meta(self.setup, plan.target, aligned.tool, trial.tool_frame))
        for key, value in (extra_meta or {}).items():
            if key in meta:
                raise InputError(f"extra_meta: {key!r} is the session's own entry", "extra_meta")
            meta[key] = value
        estimates = getattr(law, "estimates", None)
        if estimates and estimates[-1].get("trial") == index:
            meta["adapt"] = estimates[-1]
        with self.store.begin_trial(meta) as writer:
            for extra_name, data in (attachments or {}).items():
                writer.write_bytes(extra_name, data)
            if raw is not None:
                writer.write_bytes(name, raw)
            else:
                write_trial(writer.file(name), trial)
            write_npz(
                writer.file(ALIGNED),
                {"t": aligned.t, "q": aligned.q, "v": aligned.v, "tau": tau, "e": e}
                | ({} if aligned.tool is None else {"tool": aligned.tool}),
            )
            write_feedforward(writer.file(NEXT_INPUT), next_ff)
        self._next = (index, next_ff)
        self._law_synced = index
        return TrialOutcome(
            index, rms_error, max_error, next_ff, aligned.resampled, aligned.v_from_log,
            aligned.tau is not None, plan.error_unit, _mm(meta.get("tool_rms_mm")),
            _mm(meta.get("tool_max_mm")),
        )  # fmt: skip

    def _load(
        self, measured: MeasuredTrial | str | os.PathLike[str]
    ) -> tuple[MeasuredTrial, bytes | None, str]:
        """``(trial, raw bytes to keep or None, the file name to keep it under)``."""
        if isinstance(measured, MeasuredTrial):
            return measured, None, "measured.npz"
        if not isinstance(measured, (str, os.PathLike)):
            raise InputError(
                f"measured: expected a MeasuredTrial or a log file path, got "
                f"{type(measured).__name__}",
                "measured",
            )
        path = as_path(measured)
        trial = read_trial(path, self.joint_names)
        suffix = path.suffix.lower()
        if path.is_file() and suffix in (".csv", ".npz"):
            return trial, read_log_bytes(path), f"measured{suffix}"
        return trial, None, "measured.npz"

    def _refuse_repeat(self, raw: bytes, measured: object) -> None:
        """Refuse a log file byte for byte equal to an earlier trial's (its checksum)."""
        sha = hashlib.sha256(raw).hexdigest()
        for record in self.store.trials[1:]:
            if sha in (record.files.get("measured.csv"), record.files.get("measured.npz")):
                raise TrialLogError(
                    f"measured: {str(measured)!r} is byte for byte the log of trial "
                    f"{record.index} (same SHA-256): the same file given twice? Record the "
                    "log of the trial just run, or pass allow_repeat=True (--allow-repeat) "
                    "to record it anyway; the session is unchanged",
                    "measured",
                )

    def rollback(self, index: int) -> None:
        """Go back to trial ``index`` (0: before the first trial); later trials are deleted.

        The next input is then the one computed from trial ``index``.

        Raises:
            InputError: ``index`` out of range.
            SessionStoreError: the session is open read-only.
        """
        self.store.rollback(index)
        self._next = None
        self._law_synced = None


def _mm(value: Any) -> float | None:
    """A trial's tool error [mm] from its manifest entries, or ``None``."""
    return None if value is None else float(value)
