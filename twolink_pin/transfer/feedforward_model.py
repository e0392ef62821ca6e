r"""Learn once, move anywhere: :class:`FeedforwardModel`, a feedforward for any motion of an arm,
fitted to converged trials of other motions.

.. math::

    \hat u(r) = \tau_{\hat\theta}(r) + \sum_{i} \Phi_i(r)\, w_i

The first part is the identified arm's inverse dynamics along the reference
(:func:`~twolink_pin.identification.identify` on the trials: ``parameters``, e.g.
``"payload@tool0"``); the second what the converged feedforwards needed beyond it, on the
basis of :mod:`~twolink_pin.transfer.basis` (friction, actuator lag, inertia), one ridge
regression per joint with the regularization chosen by cross-validation over the trials
(leave-one-trial-out; with a single trial, ``folds`` contiguous time blocks). The two are
fitted in turn (``rounds``): the identification is given the feedforward minus the residual
found so far, so friction and lag do not bias the rigid-body estimates.

The identification reads each trial's reference and feedforward as a sampled torque along a
known motion (``cutoff=None``: no filter, exact accelerations), every ``decimation``-th sample:
a converged trial follows its reference to its tolerance, so that is the motion the
feedforward made.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from twolink_pin._io import atomic_write_bytes, atomic_write_text
from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import IdentificationWarning, InputError
from twolink_pin.sim.effects import SMOOTHING
from twolink_pin.transfer import basis
from twolink_pin.transfer.measured_motion import lag_constants, measured_motion
from twolink_pin.transfer.ridge_cv import DEFAULT_GRID, fit_ridge
from twolink_pin.transfer.transfer_report import TransferReport
from twolink_pin.transfer.trial_record import TransferTrial

#: the files of a saved model
MODEL_JSON, MODEL_NPZ = "feedforward_model.json", "feedforward_model.npz"
_FORMAT = "twolink-ilc-feedforward-model"
#: spacing of the identification's samples [s] (``decimation="auto"``)
IDENT_SPACING = 1e-2
#: fewest samples per residual column (over all trials) for a fit
MIN_SAMPLES_PER_COLUMN = 20


@dataclass(frozen=True, eq=False)
class FeedforwardModel:
    """An identified arm plus a residual: the feedforward of any reference on one robot.

    Attributes:
        model_arm: the nominal model arm the fit started from.
        arm: the identified arm (rigid-body part).
        parameters: the identified unknowns (:func:`~twolink_pin.identification.identify`).
        estimates: their estimates, in the order of the identification's names.
        names: the unknowns' names.
        coefficients: residual weights ``(nv, len(basis.COLUMNS))``.
        smoothing: :math:`\\varepsilon` of the velocity sign [rad/s].
        dt: sample time of the trials [s]; a prediction is made on the same grid.
        robot: the trials' robot name.
        report: the held-out report (:class:`~twolink_pin.transfer.TransferReport`).
        actuator_lag: per joint, the command's lead over the actuators' torque [s]
            (:func:`~twolink_pin.transfer.measured_motion.lag_constants`; zeros when no trial
            logs both), applied to the whole prediction as the part ``actuator``.
    """

    model_arm: Any
    arm: Any
    parameters: tuple[str, ...]
    estimates: FloatArray
    names: tuple[str, ...]
    coefficients: FloatArray
    smoothing: float
    dt: float
    robot: str
    report: TransferReport
    actuator_lag: FloatArray | None = None

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints, the columns' order."""
        return tuple(self.model_arm.joint_names)

    # ------------------------------------------------------------------ fitting
    @classmethod
    def fit(
        cls,
        model_arm: Any,
        trials: Sequence[TransferTrial],
        parameters: str | Sequence[str] = "links",
        *,
        smoothing: float = SMOOTHING,
        rounds: int = 1,
        folds: int = 5,
        decimation: int | str = "auto",
        prior_weight: float = 1.0,
        grid: FloatArray = DEFAULT_GRID,
        along: str = "measured",
        cutoff: float | None = None,
    ) -> FeedforwardModel:
        """Fit the model to converged trials of ``model_arm``'s robot.

        Args:
            model_arm: the nominal :class:`~twolink_pin.Arm` (the prior of the identification).
            trials: :class:`~twolink_pin.transfer.TransferTrial` records, one sample time.
            parameters: the unknowns to identify (``identify``'s vocabulary), or ``()`` for
                none (the model arm is the rigid part).
            smoothing: :math:`\\varepsilon` of the friction's velocity sign [rad/s], > 0.
            rounds: identification / residual rounds, >= 1.
            folds: time blocks of the cross-validation when there is a single trial, >= 2.
            decimation: every k-th sample goes into the joint fit of the rigid unknowns and
                the residual, every 2k-th into the identification; ``"auto"``: about one per
                10 ms.
            prior_weight: the identification's prior weight.
            grid: candidate ridge weights, finite and > 0.
            along: ``"measured"`` (default): a trial with its applied torque is read along
                its measured motion (:mod:`~twolink_pin.transfer.measured_motion`);
                ``"reference"``: the feedforward along the reference (converged trials).
            cutoff: low-pass cutoff [Hz] of the measured motion and torque (noisy logs);
                ``None``: none.

        Raises:
            InputError: no trials, trials of another robot (joint names) or of different
                sample times, too few samples to fit, bad options (each names its argument).
        """
        items = _check_trials(model_arm, trials)
        lag = None
        if along == "measured":
            lag = lag_constants(items)
            items = [measured_motion(t, cutoff) for t in items]
        elif along != "reference":
            raise InputError(f"along: expected 'measured' or 'reference', got {along!r}", "along")
        _check_options(smoothing, rounds, folds, grid)
        dt = items[0].dt
        n_cols = len(basis.COLUMNS)
        n_total = sum(t.n_samples for t in items)
        n_folds = len(items) if len(items) > 1 else int(folds)
        if n_total < MIN_SAMPLES_PER_COLUMN * n_cols * n_folds:
            raise InputError(
                f"trials: too few samples to fit: {n_total} in {len(items)} trial(s), expected "
                f"at least {MIN_SAMPLES_PER_COLUMN * n_cols * n_folds} ({MIN_SAMPLES_PER_COLUMN}"
                f" per residual column and fold); give longer or more trials",
                "trials",
            )
        dec = _decimation(decimation, dt)
        words = (parameters,) if isinstance(parameters, str) else tuple(parameters)
        nv = model_arm.nv
        groups = (
            np.concatenate([np.full(t.n_samples, i) for i, t in enumerate(items)])
            if len(items) > 1
            else (np.arange(n_total) * n_folds) // n_total
        )
        target = np.concatenate([t.u for t in items])
        names: tuple[str, ...] = ()
        arm, estimates = model_arm, np.zeros(0)
        if words:  # the model arm only where the joint fit looks: every dec-th sample
            starts = np.cumsum([0] + [t.n_samples for t in items])[:-1]
            rows = np.concatenate([s0 + np.arange(0, t.n_samples, dec)
                                   for s0, t in zip(starts, items, strict=True)])  # fmt: skip
            phi_r, tau_r = _features_at(model_arm, items, smoothing, dec)
            nominal = _rms(target[rows] - tau_r)
            residual_r = _joint_residual(model_arm, items, words, phi_r, target[rows] - tau_r,
                                         groups[rows], grid, dec)  # fmt: skip
        for _ in range(int(rounds) if words else 1):
            if words:  # the identification takes every other of those points
                arm, names, estimates = _identify(model_arm, items, residual_r, words, dec,
                                                  prior_weight)  # fmt: skip
            phi, tau_id = _features(arm, items, smoothing)
            if not words:
                nominal = _rms(target - tau_id)
            fits = [fit_ridge(phi[:, i, :], target[:, i] - tau_id[:, i], groups, grid)
                    for i in range(nv)]  # fmt: skip
            coef = np.array([f.coefficients for f in fits])
            if words:
                residual_r = np.einsum("nip,ip->ni", phi[rows], coef)
        held = np.stack([f.held_out for f in fits], axis=1)
        report = TransferReport(
            joint_names=tuple(model_arm.joint_names),
            folds="leave-one-trial-out" if len(items) > 1 else f"{n_folds} time blocks",
            feedforward=_rms(target), nominal=nominal,
            rigid=_rms(target - tau_id), held_out=_rms(held),
            parts={p: _rms(np.einsum("nip,ip->ni", phi[:, :, basis.part_mask(p)],
                                     coef[:, basis.part_mask(p)])) for p in basis.PARTS},
            regularization=tuple(f.regularization for f in fits),
        )  # fmt: skip
        return cls(
            model_arm=model_arm, arm=arm, parameters=words, estimates=np.asarray(estimates),
            names=tuple(names), coefficients=coef, smoothing=float(smoothing), dt=dt,
            robot=items[0].robot, report=report, actuator_lag=lag,
        )  # fmt: skip

    # ------------------------------------------------------------------ predicting
    def parts(self, reference: Any) -> dict[str, FloatArray]:
        """The prediction's parts along ``reference``: ``rigid`` (the identified arm's inverse
        dynamics), each residual part and (with :attr:`actuator_lag`) ``actuator``, each
        ``(N, nv)`` [N m]."""
        q, v, a = self._check_reference(reference)
        tau_id = basis.inverse_dynamics(self.arm, q, v, a)
        phi = basis.columns(v, a, tau_id, self.dt, self.smoothing)
        out = {"rigid": tau_id[:-1]}
        for p in basis.PARTS:
            m = basis.part_mask(p)
            out[p] = np.einsum("nip,ip->ni", phi[:, :, m], self.coefficients[:, m])
        if self.actuator_lag is not None:
            total = np.asarray(sum(out.values()))
            rate = np.gradient(total, self.dt, axis=0, edge_order=1)
            rate[:-1] = np.diff(total, axis=0) / self.dt  # forward, as fitted
            out["actuator"] = self.actuator_lag * rate
        return out

    def predict(self, reference: Any) -> FloatArray:
        """The feedforward ``(N, nv)`` [N m] for a reference of ``N + 1`` samples (a
        :class:`~twolink_pin.sim.references.Reference` on the trials' sample time).

        Raises:
            InputError: another joint count or sample time, or non-finite values.
        """
        return np.asarray(sum(self.parts(reference).values()))

    def _check_reference(self, reference: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        if not all(hasattr(reference, k) for k in ("q", "v", "a", "dt")):
            raise InputError(
                f"reference: expected a Reference (q, v, a, dt), got {type(reference).__name__}",
                "reference",
            )
        dt = float(reference.dt)
        if not np.isclose(dt, self.dt, rtol=1e-9, atol=0.0):
            raise InputError(
                f"reference: sample time {dt:g} s differs from the trials' {self.dt:g} s; "
                "expected a reference on the grid the model was fitted on",
                "reference",
            )
        arrays = [np.asarray(getattr(reference, k), dtype=float) for k in ("q", "v", "a")]
        nv = self.model_arm.nv
        for name, arr in zip(("q", "v", "a"), arrays, strict=True):
            if arr.ndim != 2 or arr.shape[1] != nv or arr.shape[0] < 3:
                raise InputError(
                    f"reference: {name} of shape {arr.shape}; expected (N+1, {nv}) with N >= 2 "
                    f"(the joints of {self.robot!r})",
                    "reference",
                )
            if not np.all(np.isfinite(arr)):
                raise InputError(f"reference: {name} has non-finite values", "reference")
        return arrays[0], arrays[1], arrays[2]

    # ------------------------------------------------------------------ files
    def save(self, directory: str | os.PathLike[str]) -> Path:
        """Write the model to ``directory`` (created if needed): :data:`MODEL_NPZ` (arrays)
        and :data:`MODEL_JSON` (the rest, with the arrays' checksum), each atomically.

        Returns:
            The JSON file's path.
        """
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        buf = io.BytesIO()
        arrays: dict[str, Any] = {"estimates": self.estimates, "coefficients": self.coefficients}
        if self.actuator_lag is not None:
            arrays["actuator_lag"] = self.actuator_lag
        np.savez(buf, **arrays)
        data = buf.getvalue()
        atomic_write_bytes(d / MODEL_NPZ, data)
        meta = {
            "format": _FORMAT, "version": 1, "robot": self.robot,
            "joint_names": list(self.joint_names), "dt": self.dt,
            "parameters": list(self.parameters), "names": list(self.names),
            "smoothing": self.smoothing, "columns": [c for c, _ in basis.COLUMNS],
            "npz_sha256": hashlib.sha256(data).hexdigest(), "report": self.report.to_dict(),
        }  # fmt: skip
        return atomic_write_text(d / MODEL_JSON, json.dumps(meta, indent=2) + "\n")

    @classmethod
    def load(cls, directory: str | os.PathLike[str], model_arm: Any) -> FeedforwardModel:
        """Read a model :meth:`save` wrote, for ``model_arm`` (the nominal arm it was fitted
        from: the identified arm is rebuilt on it).

        Raises:
            InputError: not a saved model (or a torn one), or another robot's.
        """
        from twolink_pin.identification._arm_update import identified_arm
        from twolink_pin.identification.unknowns import parse

        d = Path(directory)
        try:
            meta = json.loads((d / MODEL_JSON).read_text())
            data = (d / MODEL_NPZ).read_bytes()
        except (OSError, ValueError) as exc:
            raise InputError(f"directory: no feedforward model in {str(d)!r}: {exc}",
                             "directory") from None  # fmt: skip
        if meta.get("format") != _FORMAT or hashlib.sha256(data).hexdigest() != meta.get(
            "npz_sha256"
        ):
            raise InputError(
                f"directory: {str(d)!r} holds no complete feedforward model (format or "
                "checksum mismatch)",
                "directory",
            )
        names = tuple(model_arm.joint_names)
        if tuple(meta["joint_names"]) != names:
            raise InputError(
                f"model_arm: the model in {str(d)!r} is of robot {meta['robot']!r} with joints "
                f"{', '.join(meta['joint_names'])}; expected the model arm's {', '.join(names)}",
                "model_arm",
            )
        with np.load(io.BytesIO(data)) as npz:
            estimates, coef = np.array(npz["estimates"]), np.array(npz["coefficients"])
            lag = np.array(npz["actuator_lag"]) if "actuator_lag" in npz.files else None
        params = tuple(meta["parameters"])
        arm = identified_arm(model_arm, parse(list(params), model_arm), estimates) if params else (
            model_arm
        )  # fmt: skip
        return cls(
            model_arm=model_arm, arm=arm, parameters=params, estimates=estimates,
            names=tuple(meta["names"]), coefficients=coef, smoothing=float(meta["smoothing"]),
            dt=float(meta["dt"]), robot=str(meta["robot"]),
            report=TransferReport.from_dict(meta["report"]), actuator_lag=lag,
        )  # fmt: skip


def _check_trials(model_arm: Any, trials: Any) -> list[TransferTrial]:
    if not hasattr(model_arm, "model") or not hasattr(model_arm, "joint_names"):
        raise InputError(
            f"model_arm: expected a twolink_pin.Arm, got {type(model_arm).__name__}", "model_arm"
        )
    if isinstance(trials, TransferTrial):
        trials = [trials]
    if not isinstance(trials, Sequence) or not trials:
        raise InputError(
            "trials: expected at least one TransferTrial (a converged run or session), got "
            f"{trials!r}" if not isinstance(trials, Sequence) else
            "trials: too few trials to fit: expected at least one TransferTrial (a converged "
            "run or session), got none",
            "trials",
        )  # fmt: skip
    names = tuple(model_arm.joint_names)
    items = list(trials)
    for i, t in enumerate(items):
        if not isinstance(t, TransferTrial):
            raise InputError(
                f"trials[{i}]: expected a TransferTrial, got {type(t).__name__}", "trials"
            )
        if t.joint_names != names:
            raise InputError(
                f"trials[{i}]: recorded on robot {t.robot!r} with joints "
                f"{', '.join(t.joint_names)}; expected the model arm's joints {', '.join(names)}",
                "trials",
            )
        if not np.isclose(t.dt, items[0].dt, rtol=1e-9, atol=0.0):
            raise InputError(
                f"trials[{i}]: sample time {t.dt:g} s differs from trials[0]'s "
                f"{items[0].dt:g} s; expected one sample time",
                "trials",
            )
    return items


def _check_options(smoothing: float, rounds: int, folds: int, grid: Any) -> None:
    if not (isinstance(smoothing, (int, float)) and np.isfinite(smoothing) and smoothing > 0):
        raise InputError(f"smoothing: expected a velocity > 0 [rad/s], got {smoothing!r}",
                         "smoothing")  # fmt: skip
    for name, value, low in (("rounds", rounds, 1), ("folds", folds, 2)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise InputError(f"{name}: expected an integer >= {low}, got {value!r}", name)
    g = np.asarray(grid, dtype=float)
    if g.ndim != 1 or g.size == 0 or not np.all(np.isfinite(g) & (g > 0)):
        raise InputError("grid: expected a 1-D array of finite values > 0", "grid")


def _decimation(decimation: Any, dt: float) -> int:
    if decimation == "auto":
        return max(1, round(IDENT_SPACING / dt))
    if isinstance(decimation, bool) or not isinstance(decimation, (int, np.integer)) or (
        decimation < 1
    ):  # fmt: skip
        raise InputError(
            f"decimation: expected an integer >= 1 or 'auto', got {decimation!r}", "decimation"
        )
    return int(decimation)


def _identify(
    model_arm: Any, items: list[TransferTrial], residual: FloatArray, words: tuple[str, ...],
    dec: int, prior_weight: float,
) -> tuple[Any, tuple[str, ...], FloatArray]:  # fmt: skip
    """Identify on every ``2 dec``-th sample of each trial (``residual``: on every
    ``dec``-th, stacked), the trials' torque minus the residual."""
    from twolink_pin.identification import TrialData, identify

    data, start = [], 0
    for t in items:
        k = np.arange(0, t.n_samples, dec)
        tau = t.u[k] - residual[start : start + len(k)]
        start += len(k)
        data.append(TrialData(q=t.q_ref[k], tau=tau, dt=t.dt * dec, v=t.v_ref[k], a=t.a_ref[k]))
    try:
        with warnings.catch_warnings():  # a direction the moves do not excite: the prior's
            warnings.simplefilter("ignore", IdentificationWarning)
            result = identify(model_arm, data, list(words), cutoff=None, decimation=2,
                              prior_weight=prior_weight)  # fmt: skip
    except InputError as exc:
        if exc.argument == "trials":
            raise
        raise InputError(f"parameters: {exc}", "parameters") from None
    return result.arm, tuple(result.names), np.asarray(result.estimates)


def _joint_residual(
    model_arm: Any, items: list[TransferTrial], words: tuple[str, ...], phi: FloatArray,
    y: FloatArray, groups: np.ndarray, grid: FloatArray, dec: int,
) -> FloatArray:  # fmt: skip
    """The residual ``(n_rows, nv)`` of the joint fit (:mod:`~twolink_pin.transfer.
    joint_fit`) on every ``dec``-th sample of each trial (``phi``, ``y``, ``groups``: there)."""
    from twolink_pin.identification.unknowns import parse
    from twolink_pin.transfer.joint_fit import joint_residual, unknown_columns

    try:
        layout = parse(list(words), model_arm)
    except InputError as exc:
        raise InputError(f"parameters: {exc}", "parameters") from None
    cols = []
    for t in items:
        k = np.arange(0, t.n_samples, dec)
        cols.append(unknown_columns(model_arm, layout, t.q_ref[k], t.v_ref[k], t.a_ref[k]))
    w = joint_residual(np.concatenate(cols), phi, y, groups, grid)
    return np.asarray(np.einsum("nip,ip->ni", phi, w))


def _features_at(
    arm: Any, items: list[TransferTrial], smoothing: float, dec: int
) -> tuple[FloatArray, FloatArray]:
    """:func:`_features` on every ``dec``-th sample only (the inverse dynamics there and at
    the neighbours its central difference needs)."""
    phis, taus = [], []
    for t in items:
        n = t.n_samples
        k = np.arange(0, n, dec)
        lo, hi = np.maximum(k - 1, 0), k + 1
        at = np.unique(np.concatenate([lo, k, hi]))
        tau = basis.inverse_dynamics(arm, t.q_ref[at], t.v_ref[at], t.a_ref[at])
        pick = {int(j): i for i, j in enumerate(at)}
        tk, tl, th = (tau[[pick[int(j)] for j in idx]] for idx in (k, lo, hi))
        rate = (th - tl) / ((hi - lo)[:, None] * t.dt)
        phis.append(basis.stack_columns(t.v_ref[k], t.a_ref[k], rate, smoothing))
        taus.append(tk)
    return np.concatenate(phis), np.concatenate(taus)


def _features(
    arm: Any, items: list[TransferTrial], smoothing: float
) -> tuple[FloatArray, FloatArray]:
    """Stacked basis ``(n, nv, p)`` and inverse dynamics ``(n, nv)`` of every trial."""
    phis, taus = [], []
    for t in items:
        tau = basis.inverse_dynamics(arm, t.q_ref, t.v_ref, t.a_ref)
        phis.append(basis.columns(t.v_ref, t.a_ref, tau, t.dt, smoothing))
        taus.append(tau[:-1])
    return np.concatenate(phis), np.concatenate(taus)


def _rms(x: FloatArray) -> tuple[float, ...]:
    return tuple(float(v) for v in np.sqrt(np.mean(np.asarray(x) ** 2, axis=0)))
