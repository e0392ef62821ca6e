r"""What a learning session derives from its configuration: :class:`SessionPlan`.

The configuration (``config.json``, written once by
:meth:`~twolink_pin.session.learning_session.LearningSession.create`) holds the
:class:`~twolink_pin.experiments.setup.ILCSetup` (robot, model arm, reference, ``dt``, ``N``,
feedback gains, law), the PD loop's mode and the alignment options. From it the plan rebuilds,
the same way every time the session is opened:

- the grid ``t_k = k dt``, ``k = 0..N-1``, the reference ``r`` ``(N, n)`` the error is taken
  against, and the PD loop's reference ``q_ref``, ``v_ref`` (rows ``0..N-1`` of the set-up's
  reference: the loop holds ``r_k`` over sample ``k``);
- the model arm, and the law, set up on a :class:`~twolink_pin.session.recorded_plant.
  RecordedPlant` as :func:`ilc.run` sets it up on the simulated plant;
- the error's samples: those the input can influence (:func:`ilc.influence_mask`; ``y_0`` is
  fixed), the same as ``ilc.run``'s stop rule, so the RMS and max errors are comparable.

**The law's state.** The library's laws are memoryless between trials:
:math:`u_{k+1} = f(u_k, e_k, \text{trial}_k)`, with the model-based law's linearisation computed
afresh from the trial. So the session persists no law state; the law is rebuilt from the
configuration on open, and ``u_k`` and trial ``k`` are read from the store. A session reopened
after every trial gives bit-for-bit the inputs of one kept open (tests/session). The one law
with state, the adaptive model-based law (it identifies its model from the trials so far), gets
that state from the store's trials (:class:`~twolink_pin.session.learning_session.
LearningSession`).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from twolink_pin.exceptions import InputError, SessionStoreError
from twolink_pin.session.feedforward_io import Feedforward
from twolink_pin.session.recorded_plant import RecordedPlant
from twolink_pin.session.setup_config import setup_from_dict, setup_to_dict
from twolink_pin.sim.options import RolloutOptions

if TYPE_CHECKING:  # pragma: no cover
    import ilc
    from twolink_pin.experiments.setup import ILCSetup
    from twolink_pin.model.arm import Arm

FloatArray = NDArray[np.float64]

__all__ = ["ALIGN_DEFAULTS", "CONFIG_FORMAT", "FEEDBACK_MODES", "SessionPlan", "error_norms"]

#: ``config.json``'s "format" value, and its version
CONFIG_FORMAT, CONFIG_VERSION = "twolink-ilc-learning-session", 1
FEEDBACK_MODES = ("sampled", "continuous")
#: alignment options (:func:`~twolink_pin.session.resample.align_trial`); ``q_margin`` [rad]
#: widens the model arm's joint limits into the ``q_limits`` check
ALIGN_DEFAULTS: dict[str, Any] = {
    "method": "cubic",
    "max_gap": 5.0,
    "velocity_points": 11,
    "q_margin": 0.5,
}


def _file_sha256(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _pinned_reference_file(setup: ILCSetup) -> tuple[ILCSetup, str | None]:
    """``setup`` with its reference file (if any) as an absolute path, and the file's SHA-256."""
    return _pinned_file(setup, "reference_file")


def _path_file(setup: ILCSetup) -> str | None:
    """The tool path's CSV file of a set-up (``path`` naming a file, not a shape), or None."""
    from twolink_pin.task.paths import SHAPES

    path = getattr(setup, "path", None)
    if not path or str(path).partition(":")[0] in SHAPES or Path(path).suffix.lower() != ".csv":
        return None
    return str(path)


def _pinned_file(setup: ILCSetup, field: str) -> tuple[ILCSetup, str | None]:
    """``setup`` with the file of its field ``field`` (``reference_file``, or ``path`` when it
    names a CSV tool path) as an absolute path, and the file's SHA-256 (None: no file)."""
    name = _path_file(setup) if field == "path" else getattr(setup, field, None)
    if not name:
        return setup, None
    path = Path(name).expanduser().resolve()
    try:
        digest = _file_sha256(str(path))
    except OSError as exc:
        raise InputError(f"{field}: cannot read {name!r}: {exc}", field) from None
    pinned = (dataclasses.replace(setup, path=str(path)) if field == "path"
              else dataclasses.replace(setup, reference_file=str(path)))  # fmt: skip
    return pinned, digest


def _check_reference_file(
    setup: ILCSetup, digest: str | None, where: str, field: str = "reference_file"
) -> None:
    """Refuse a session whose reference file (or tool path file: ``field="path"``) is gone or
    changed since it was created."""
    name = _path_file(setup) if field == "path" else getattr(setup, field, None)
    what = "tool path file" if field == "path" else "reference file"
    if not name or digest is None:
        return
    try:
        same = _file_sha256(name) == digest
    except OSError as exc:
        raise SessionStoreError(
            f"{where}: the session's {what} {name!r} cannot be read: {exc}", where
        ) from None
    if not same:
        raise SessionStoreError(
            f"{where}: the session's {what} {name!r} changed since the session was "
            "created; restore it (the session learns on the reference it started with)",
            where,
        )


def _refuse_task_law(setup: ILCSetup) -> None:
    """A session learns in joint space (its logs' joints): a task-space law is refused."""
    from twolink_pin.experiments.task_setup import TASK_LAWS

    name = setup.law.name
    if name in TASK_LAWS:
        raise InputError(
            f"law: a session learns in joint space from the joint log; {name!r} learns from "
            "the tool sensor's readings, which a session does not learn from yet; use a joint "
            "law (e.g. model-based) on the tool path (its tool errors are reported)",
            "law",
        )


def error_norms(e: FloatArray, mask: NDArray[np.bool_]) -> tuple[float, float]:
    """``(max |e|, RMS e)`` [rad] over the ``mask`` samples, computed as :func:`ilc.run` does."""
    sel = np.abs(e[mask])
    mx = float(np.max(sel))
    if mx == 0.0 or not np.isfinite(mx):
        return mx, mx
    return mx, mx * float(np.sqrt(np.mean((sel / mx) ** 2)))


class SessionPlan:
    """The grid, reference, model arm and law of a session (see the module doc).

    Args:
        config: the session's configuration, as :meth:`config_for` gives it.
        where: the file it came from, for messages.

    Raises:
        SessionStoreError: a configuration this version cannot read.
    """

    def __init__(
        self, config: Mapping[str, Any], where: str = "config.json", *, resolved: Any = None
    ) -> None:
        if config.get("format") != CONFIG_FORMAT or config.get("version") != CONFIG_VERSION:
            raise SessionStoreError(
                f"{where}: not a learning-session configuration (format {config.get('format')!r}"
                f" version {config.get('version')!r}; expected {CONFIG_FORMAT!r} version "
                f"{CONFIG_VERSION})",
                where,
            )
        self.config = dict(config)
        self.setup: ILCSetup = setup_from_dict(config["setup"], where)
        _check_reference_file(self.setup, config.get("reference_file_sha256"), where)
        _check_reference_file(self.setup, config.get("path_file_sha256"), where, "path")
        self.feedback_mode: str = str(config.get("feedback_mode", "sampled"))
        self.align: dict[str, Any] = {**ALIGN_DEFAULTS, **dict(config.get("align", {}))}
        setup = self.setup
        self.n_samples, self.dt = int(setup.n_samples), float(setup.dt)
        self.t: FloatArray = np.arange(self.n_samples, dtype=np.float64) * self.dt
        # (model arm, reference) when the caller just worked them out (a new session)
        model, ref = resolved if resolved is not None else (None, None)
        if ref is None:
            model = setup.model_arm()
            ref = setup.make_reference(model)
        self._model = model
        self._reference = ref
        n = self.n_samples
        self.q_ref: FloatArray = np.array(ref.q[:n], dtype=np.float64)
        self.v_ref: FloatArray = np.array(ref.v[:n], dtype=np.float64)
        self.target: FloatArray = np.array(ref.outputs(0), dtype=np.float64)
        self.q0: FloatArray = np.array(ref.q[0], dtype=np.float64)
        self.joint_names: tuple[str, ...] = tuple(config["joint_names"])
        if len(self.joint_names) != self.q_ref.shape[1]:
            raise SessionStoreError(
                f"{where}: joint_names: {len(self.joint_names)} joints, the reference has "
                f"{self.q_ref.shape[1]}",
                where,
            )

    # -- building a configuration ----------------------------------------------------------

    @staticmethod
    def config_for(
        setup: ILCSetup, feedback_mode: str | None = None, align: Mapping[str, Any] | None = None
    ) -> dict[str, Any]:
        """The configuration of a new session on ``setup``.

        Args:
            setup: the set-up (its plant must be ``"nonlinear"``: the robot is).
            feedback_mode: ``"sampled"`` (a digital PD loop at the ILC rate, held over each
                sample) or ``"continuous"`` (a PD loop much faster than the ILC grid);
                ``None``: the set-up's own mode if it has one, else ``"sampled"``.
            align: alignment options overriding :data:`ALIGN_DEFAULTS`.

        Raises:
            InputError: a linear plant, an unknown feedback mode or alignment option.
        """
        return SessionPlan.configure(setup, feedback_mode, align)[0]

    @staticmethod
    def configure(
        setup: ILCSetup, feedback_mode: str | None = None, align: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, Any], Any]:
        """:meth:`config_for`, and the ``(model arm, reference)`` it worked out (to hand to
        the plan of a new session: nothing made twice)."""
        from twolink_pin import __version__

        if not isinstance(getattr(setup, "robot", "paper"), str):
            raise InputError(
                "setup: a session's configuration names its robot, to rebuild it on every "
                "open; give robot= a name or a URDF path (with true_params / model_params "
                "edits such as payload@FRAME), not an Arm",
                "robot",
            )
        setup, reference_sha = _pinned_reference_file(setup)
        setup, path_sha = _pinned_file(setup, "path")
        _refuse_task_law(setup)
        model = setup.model_arm()
        ref = setup.make_reference(model)  # a reference file: read here, once
        data = setup_to_dict(setup, setup.feedback_gains(model, ref))
        if getattr(setup, "plant", "nonlinear") != "nonlinear":
            raise InputError(
                f"setup: a session learns on the robot itself: expected plant 'nonlinear', got "
                f"{setup.plant!r}",
                "setup",
            )
        mode = feedback_mode or getattr(setup, "feedback_mode", None) or "sampled"
        if mode not in FEEDBACK_MODES:
            raise InputError(
                f"feedback_mode: expected 'sampled' or 'continuous', got {mode!r}", "feedback_mode"
            )
        extra = sorted(set(align or {}) - set(ALIGN_DEFAULTS))
        if extra:
            raise InputError(
                f"align: unknown options {', '.join(extra)}; expected some of "
                f"{', '.join(ALIGN_DEFAULTS)}",
                "align",
            )
        config = {
            "format": CONFIG_FORMAT,
            "version": CONFIG_VERSION,
            "setup": data,
            "joint_names": list(model.joint_names),
            "feedback_mode": mode,
            "align": {**ALIGN_DEFAULTS, **dict(align or {})},
            "reference_file_sha256": reference_sha,
            **({"path_file_sha256": path_sha} if path_sha is not None else {}),
            "written_by": f"twolink-ilc {__version__}",
        }
        return config, (model, ref)

    # -- what the plan builds (lazily: reading a session needs none of it) -----------------

    @property
    def reference(self) -> Any:
        """The set-up's :class:`~twolink_pin.Reference` (``N + 1`` samples), made once."""
        return self._reference

    @functools.cached_property
    def model_arm(self) -> Arm:
        """The arm the law learns with."""
        arm = self.setup.model_arm() if self._model is None else self._model
        if tuple(arm.joint_names) != self.joint_names:
            raise SessionStoreError(
                f"config.json: the model arm's joints {list(arm.joint_names)} are not the "
                f"session's {list(self.joint_names)}",
                "config.json",
            )
        return arm

    @functools.cached_property
    def error_unit(self) -> str:
        """The unit of the joint errors: ``"rad"``, ``"m"`` (prismatic joints only) or
        ``"rad or m"`` (:func:`~twolink_pin.model.joint_units.positions_unit`)."""
        from twolink_pin.model.joint_units import positions_unit

        return positions_unit(self.model_arm.model)

    @functools.cached_property
    def feedback(self) -> Any:
        """The robot's PD loop (a :class:`~twolink_pin.PDFeedback`), or ``None``."""
        from twolink_pin.sim.records import PDFeedback

        if not self.setup.feedback:
            return None
        return PDFeedback(kp=self.gains[0], kd=self.gains[1], mode=self.feedback_mode)  # type: ignore[arg-type]

    @functools.cached_property
    def gains(self) -> tuple[FloatArray, FloatArray]:
        """``(kp, kd)`` of the robot's PD loop, one per joint [N m/rad], [N m s/rad]."""
        design = getattr(self.setup, "feedback_gains", None)  # designed per joint when asked
        kp, kd = (
            design(self.model_arm, self._reference)
            if callable(design)
            else (self.setup.kp, self.setup.kd)
        )
        n = len(self.joint_names)
        return (
            np.broadcast_to(np.asarray(kp, dtype=np.float64), (n,)).copy(),
            np.broadcast_to(np.asarray(kd, dtype=np.float64), (n,)).copy(),
        )

    @property
    def options(self) -> RolloutOptions:
        """The robot's rollout options: the set-up's ``options`` if it has any (today's
        ``ILCSetup`` has none: no torque limit, one RK4 step per sample)."""
        options = getattr(self.setup, "options", None)
        return options if isinstance(options, RolloutOptions) else RolloutOptions()

    @functools.cached_property
    def plant(self) -> RecordedPlant:
        """The plant the law is set up on and reads the last trial from."""
        return RecordedPlant(
            self.n_samples,
            len(self.joint_names),
            self.dt,
            self.q0,
            self.feedback,
            self.options,
            reference=self._reference,
        )

    @functools.cached_property
    def law(self) -> ilc.LearningLaw:
        """The session's law, set up on :attr:`plant` and :attr:`target`."""
        from twolink_pin.experiments.experiment import build_law

        law = build_law(self.setup, self.model_arm, self._reference, self.gains)
        with np.errstate(all="ignore"):
            law.setup(self.plant, self.target)
        return law

    @property
    def mask(self) -> NDArray[np.bool_]:
        """``(N, n)`` bool: the samples the error norms count (those the input can change)."""
        from ilc import influence_mask

        return np.asarray(influence_mask(self.plant), dtype=bool)

    def q_limits(self) -> tuple[FloatArray, FloatArray]:
        """The model arm's joint limits widened by ``q_margin`` [rad]: what a log must keep."""
        model = self.model_arm.model
        margin = float(self.align["q_margin"])
        lo = np.asarray(model.lowerPositionLimit, dtype=np.float64) - margin
        hi = np.asarray(model.upperPositionLimit, dtype=np.float64) + margin
        return lo, hi

    def first_input(self) -> FloatArray:
        """``u_0`` ``(N, n)`` [N m]: zeros, or the model arm's inverse dynamics (``u0="model"``)."""
        if getattr(self.setup, "u0", "zero") == "model":
            return np.asarray(
                self.setup.inverse_dynamics(self.model_arm, self._reference), dtype=np.float64
            )
        return np.zeros((self.n_samples, len(self.joint_names)))

    def feedforward(self, u: FloatArray) -> Feedforward:
        """The controller's input for feedforward ``u`` ``(N, n)``: grid, ``u``, the reference."""
        return Feedforward(self.t, u, self.q_ref, self.v_ref, self.joint_names)
