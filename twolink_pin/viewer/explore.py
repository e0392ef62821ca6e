"""Explore an ILC experiment: change the payload, a link's mass, the law or the gains, and see the
prediction, a short learning run and the arm move again.

:class:`Explorer` holds the values of the controls and, on :meth:`Explorer.update`, rebuilds the
experiment as an :class:`~twolink_pin.ILCSetup` (robot, true-arm edits ``payload@FRAME`` and
``LINK.scale``, law, gains) and recomputes:

- the **prediction**: the same law on the true arm's closed loop linearised at the start (the
  set-up's ``plant="linear"``; the model-based law's linear counterpart is the norm-optimal law
  on the model arm's linearisation, with the same weight), its RMS error per trial, and
  :func:`ilc.analyze` of that map on a coarse grid of :data:`ANALYSIS_SAMPLES` samples
  (spectral radius: converges iff < 1; 2-norm: monotonic if < 1);
- the **learning run** on the nonlinear arm (the model arm is the unedited robot: the payload is
  unknown to the law), its RMS error per trial;
- the **plot** (measured and predicted RMS per trial) and the **replay** of the first and last
  trials, sent to a live viewer if one is attached (anything with meshcat's ``send`` and
  ``delete``, e.g. :class:`~twolink_pin.viewer.LiveViewer`).

Everything is computed in the caller's thread, synchronously, and nothing here needs a
notebook: the ipywidgets controls (:class:`~twolink_pin.viewer.explore_widgets.ExplorerControls`)
only call :meth:`Explorer.update`, so the callbacks are tested headless.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from twolink_pin.exceptions import InputError

if TYPE_CHECKING:  # pragma: no cover
    import ilc
    from twolink_pin.experiments.experiment import ShiftedPlant
    from twolink_pin.experiments.setup import ILCSetup
    from twolink_pin.model.arm import Arm
    from twolink_pin.viewer.playback import CommandSink, Replay
    from twolink_pin.viewer.scene import ArmScene

#: samples of the coarse grid :func:`ilc.analyze` runs on (its lifted matrices are O(N^2 n^2))
ANALYSIS_SAMPLES = 40

#: the controls and their defaults: payload [kg], link scale [-], law, learning gain [-] (p, d,
#: pd: the scale of the feedback gains; norm-optimal and model-based: a factor on their
#: input-change weight), feedback natural frequency [rad/s]
DEFAULTS: dict[str, Any] = {
    "payload": 1.0,
    "link_scale": 1.0,
    "law": "model-based",
    "gain": 1.0,
    "wn": 10.0,
}


@dataclass(frozen=True)
class Outcome:
    """What one :meth:`Explorer.update` computed.

    Attributes:
        values: the control values used.
        setup: the experiment.
        true_arm: the arm the run is on (the robot with the payload and link scale).
        result: the learning run on the nonlinear arm.
        prediction: the same law run on the true arm's linearisation (RMS error per trial).
        analysis: :func:`ilc.analyze` on the coarse linearisation, or None if it failed.
        replay: the first and last trials of :attr:`result`, with the reference ghost.
    """

    values: dict[str, Any]
    setup: ILCSetup
    true_arm: Arm
    result: ilc.ILCResult
    prediction: ilc.ILCResult
    analysis: ilc.Analysis | None
    replay: Replay

    def summary(self) -> str:
        """One line: RMS error first -> last trial, measured and predicted, and the analysis."""
        rms, pred = self.result.rms_error, self.prediction.rms_error
        text = (
            f"{self.values['law']}: RMS {rms[0]:.3g} -> {rms[-1]:.3g} rad in {len(rms)} trials "
            f"(x{rms[0] / max(rms[-1], 1e-300):.3g}); predicted {pred[0]:.3g} -> {pred[-1]:.3g}"
        )
        if self.analysis is not None:
            text += (
                f"; spectral radius {self.analysis.spectral_radius:.3g}, "
                f"2-norm {self.analysis.monotonic_norm:.3g}"
            )
        return text


class Explorer:
    """An ILC experiment whose payload, link mass, law and gains can be changed and re-run.

    Args:
        robot: ``"paper"``, an example-robot-data name (``"ur5_robot"``, ``"panda"``) or a URDF.
        frame: the frame the payload is fixed to (e.g. ``"tool0"``, ``"panda_hand_tcp"``).
        link: the link whose mass and inertia ``link_scale`` multiplies; None for no such
            control.
        horizon: trial length [s] (short: each update runs the trials).
        dt: sample time [s].
        trials: trials per run.
        locked_joints: joints to lock (None: the robot's default, e.g. Panda's fingers).
        viewer: a live viewer to show the last trial in (see :class:`CommandSink`); None.
        **values: initial control values (see :data:`DEFAULTS`).

    Raises:
        InputError: an unknown control name.
    """

    def __init__(
        self,
        robot: str = "ur5_robot",
        *,
        frame: str = "tool0",
        link: str | None = None,
        horizon: float = 2.0,
        dt: float = 5e-3,
        trials: int = 5,
        locked_joints: Sequence[str] | None = None,
        viewer: CommandSink | None = None,
        **values: Any,
    ) -> None:
        self.robot, self.frame, self.link = robot, frame, link
        self.horizon, self.dt, self.trials = horizon, dt, trials
        self.locked_joints = None if locked_joints is None else tuple(locked_joints)
        self.viewer = viewer
        self.values: dict[str, Any] = dict(DEFAULTS)
        self.values.update(self._checked(values))
        self.outcome: Outcome | None = None
        #: called with each new :class:`Outcome` (the widgets refresh their output here)
        self.listeners: list[Callable[[Outcome], None]] = []
        self._figure: Any = None
        self._lines: dict[str, Any] = {}
        self._scenes: dict[tuple[tuple[str, float], ...], ArmScene] = {}  # per true-arm edits

    def _checked(self, values: dict[str, Any]) -> dict[str, Any]:
        unknown = sorted(set(values) - set(DEFAULTS))
        if unknown:
            raise InputError(
                f"values: unknown control {unknown[0]!r}; expected {', '.join(DEFAULTS)}",
                unknown[0],
            )
        return values

    # ------------------------------------------------------------------ the experiment
    def setup(self, **values: Any) -> ILCSetup:
        """The experiment for the current values updated by ``values`` (nothing is run).

        Raises:
            InputError: an unknown control or a bad value (a negative payload, an unknown law).
        """
        from twolink_pin.experiments.law_spec import LawSpec
        from twolink_pin.experiments.setup import ILCSetup

        v = {**self.values, **self._checked(values)}
        edits: dict[str, float] = {}
        if float(v["payload"]) != 0.0:
            edits[f"payload@{self.frame}"] = float(v["payload"])
        if self.link is not None and float(v["link_scale"]) != 1.0:
            edits[f"{self.link}.scale"] = float(v["link_scale"])
        gain = float(v["gain"])
        if not (math.isfinite(gain) and gain > 0):
            raise InputError(f"gain: expected a finite number > 0, got {v['gain']!r}", "gain")
        return ILCSetup(
            law=LawSpec(name=str(v["law"]), gain=gain),
            true_params=edits,
            horizon=self.horizon,
            dt=self.dt,
            trials=self.trials,
            tol=1e-12,
            robot=self.robot,
            locked_joints=self.locked_joints,
            wn=float(v["wn"]),
        )

    def update(self, **values: Any) -> Outcome:
        """Set control values, re-run the prediction and the learning, refresh plot and viewer.

        Args:
            **values: control values to change (see :data:`DEFAULTS`); none re-runs as is.

        Returns:
            The new :class:`Outcome` (also :attr:`outcome`).

        Raises:
            InputError, ModelError: a bad value (the previous values and outcome are kept).
        """
        from twolink_pin.viewer.playback import Replay
        from twolink_pin.viewer.scene import ArmScene

        setup = self.setup(**values)
        v = {**self.values, **values}
        law = _with_weight(setup, float(v["gain"]))
        setup = replace(setup, law=law)
        experiment = setup.resolve()
        result = experiment.run()
        prediction, analysis = self._predict(setup)
        true_arm = experiment.true_arm
        key = tuple(sorted(setup.true_params.items()))
        if key not in self._scenes:  # loading the meshes takes a while: once per arm
            self._scenes[key] = ArmScene.from_arm(true_arm)
        keep = [0, -1] if result.n_trials > 1 else [0]
        replay = Replay.from_result(self._scenes[key], result, setup.dt, trials=keep)
        self.values = v
        self.outcome = Outcome(dict(v), setup, true_arm, result, prediction, analysis, replay)
        if self._figure is not None:
            self._draw()
        if self.viewer is not None:
            replay.show(self.viewer, trial=-1)
        for listener in self.listeners:
            listener(self.outcome)
        return self.outcome

    def _predict(self, setup: ILCSetup) -> tuple[ilc.ILCResult, ilc.Analysis | None]:
        import ilc

        law = setup.law
        if law.name == "model-based":  # its LTI counterpart, with the same weight
            law = replace(law, name="norm-optimal")
        linear = replace(setup, plant="linear", law=law)
        prediction = linear.run()
        analysis: ilc.Analysis | None = None
        coarse = replace(linear, dt=setup.horizon / ANALYSIS_SAMPLES)
        try:
            resolved = coarse.resolve(check_feedback=False)
            loop = cast("ShiftedPlant", resolved.plant).linear  # the linear plant's LTI loop
            analysis = ilc.analyze(loop, resolved.law)
        except (ilc.ILCError, np.linalg.LinAlgError, ValueError):  # a prediction, not a must
            analysis = None
        return prediction, analysis

    # ------------------------------------------------------------------ the plot
    @property
    def figure(self) -> Any:
        """The matplotlib figure: RMS error per trial, measured and predicted (log scale)."""
        if self._figure is None:
            from matplotlib.figure import Figure

            fig = Figure(figsize=(6.4, 3.4))
            ax = fig.add_subplot()
            ax.set(xlabel="trial", ylabel="RMS error [rad]", yscale="log")
            (self._lines["measured"],) = ax.plot([], [], "o-", label="nonlinear arm")
            (self._lines["predicted"],) = ax.plot([], [], "s--", label="predicted (linearised)")
            ax.legend(fontsize=8)
            self._figure = fig
            if self.outcome is not None:
                self._draw()
        return self._figure

    def line_data(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The plotted curves: ``{"measured": (trials, rms), "predicted": (trials, rms)}``."""
        _ = self.figure
        return {
            k: (np.asarray(ln.get_xdata()), np.asarray(ln.get_ydata()))
            for k, ln in self._lines.items()
        }

    def _draw(self) -> None:
        assert self.outcome is not None
        for name, res in (
            ("measured", self.outcome.result),
            ("predicted", self.outcome.prediction),
        ):
            rms = np.asarray(res.rms_error, dtype=float)
            self._lines[name].set_data(np.arange(1, len(rms) + 1), np.maximum(rms, 1e-300))
        ax = self._figure.axes[0]
        ax.relim()
        ax.autoscale_view()
        ax.set_title(self.outcome.summary(), fontsize=7)


def _with_weight(setup: ILCSetup, gain: float) -> Any:
    """The law with ``gain`` applied: the p/d/pd gain, or the norm-optimal/model-based weight
    divided by it (a larger gain learns faster either way)."""
    law = setup.law
    if law.name not in ("norm-optimal", "model-based"):
        return law
    from twolink_pin.learning.model_based import default_r_weight

    model = setup.model_arm()
    base = default_r_weight(model, setup.make_reference(model).q[0])
    return replace(law, gain=None, r_weight=base / gain)
