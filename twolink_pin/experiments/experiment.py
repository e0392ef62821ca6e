r"""An experiment worked out once: :class:`Experiment`, the true arm, the model arm, the
reference, the PD gains, the plant and the law, each built once and held in a frozen record.

Two ways to make one:

- :meth:`ILCSetup.resolve() <twolink_pin.experiments.setup.ILCSetup.resolve>` from a set-up's
  parameters (:func:`resolve`): the arms are loaded and edited once, the reference (a file read
  once) made once, the PD gains given or designed once, the sampled loop checked once, then the
  plant and the law built from those;
- :meth:`Experiment.from_arms` from arms a Python user already holds (e.g. one made with
  :meth:`~twolink_pin.Arm.with_payload`) and a reference, with no set-up at all.

``twolink-ilc run``, ``sweep`` and ``robustness``, learning sessions and the explorer read
what they need from an :class:`Experiment` instead of asking the set-up again.

Example::

    from twolink_pin import Arm, ILCSetup, quintic_reference
    from twolink_pin.experiments.experiment import Experiment

    arm = Arm.paper().with_payload(0.2, "tip")
    result = ILCSetup(robot=arm, horizon=2.0, trials=5).resolve().run()

    ref = quintic_reference([-1.57, 0.0], [0.0, 1.57], N=2000, dt=1e-3, duration=1.5)
    result = Experiment.from_arms(arm, Arm.paper(), reference=ref).run()
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Callable, Mapping
from contextlib import AbstractContextManager
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ilc.runner import TOLERANCES
from twolink_pin._validation import FloatArray, as_int, as_matrix, as_scalar
from twolink_pin.exceptions import InputError, ModelWarning
from twolink_pin.experiments.task_setup import TASK_LAWS, build_task_law, tool_plant

if TYPE_CHECKING:  # pragma: no cover
    import ilc
    from twolink_pin.experiments.law_spec import LawSpec
    from twolink_pin.model.arm import Arm
    from twolink_pin.sim.references import Reference

__all__ = ["Experiment", "SetupLike", "build_law", "linear_loop", "resolve"]


class SetupLike(Protocol):
    """What :func:`resolve` asks of a set-up (:class:`~twolink_pin.ILCSetup` is one): its
    parameters, and how it makes each part from the ones before."""

    @property
    def plant(self) -> str: ...

    @property
    def dt(self) -> float: ...

    @property
    def trials(self) -> int: ...

    @property
    def tol(self) -> float: ...

    @property
    def feedback(self) -> bool: ...

    @property
    def u0(self) -> str: ...

    @property
    def effects(self) -> str: ...

    @property
    def law(self) -> LawSpec: ...

    @property
    def n_samples(self) -> int: ...

    def model_arm(self) -> Arm: ...

    def true_arm(self) -> Arm: ...

    def check_size(self, nv: int, names: Mapping[str, str] | None = None) -> float: ...

    def make_reference(self, model: Arm | None = None) -> Reference: ...

    def feedback_gains(
        self, model: Arm, reference: Reference | None = None
    ) -> tuple[FloatArray, FloatArray]: ...

    def feedback_matrix(
        self, model: Arm, gains: tuple[FloatArray, FloatArray] | None = None
    ) -> FloatArray: ...

    def linear_model(
        self, arm: Arm, model: Arm | None = None, *, reference: Reference | None = None,
        gains: tuple[FloatArray, FloatArray] | None = None,
    ) -> ilc.LinearPlant: ...  # fmt: skip

    def check_feedback(
        self, arm: Arm, samples: int = 9, *, model: Arm | None = None,
        reference: Reference | None = None, gains: tuple[FloatArray, FloatArray] | None = None,
        linear: ilc.LinearPlant | None = None,
    ) -> float: ...  # fmt: skip

    def inverse_dynamics(self, arm: Arm, reference: Reference | None = None) -> np.ndarray: ...


#: ``stage(name)``: a context manager around one step of :func:`resolve` (e.g. one that names
#: the CLI flag of an error); the names are those of :data:`STAGES`
Stage = Callable[[str], AbstractContextManager[None]]
STAGES = (
    "model_arm", "true_arm", "size", "reference", "gains", "feedback", "adapt", "plant", "law",
)  # fmt: skip


@dataclass(frozen=True, eq=False)
class Experiment:
    """One ILC experiment, every part built: what :func:`ilc.run` needs, and where it came from.

    Attributes:
        true_arm: the arm the plant simulates (an :class:`~twolink_pin.Arm`).
        model_arm: the arm the laws learn with.
        reference: the :class:`~twolink_pin.Reference` (``N + 1`` samples).
        kp: PD feedback proportional gains ``(nv,)`` [N m/rad] (used when the loop runs).
        kd: PD feedback derivative gains ``(nv,)`` [N m s/rad].
        plant: the :class:`ilc.Plant` (an :class:`~twolink_pin.ArmPlant` on the nonlinear arm).
        target: the ``(N, p)`` outputs the plant tracks (the ILC reference).
        law: the :class:`ilc.LearningLaw`, built, not yet set up.
        u0: the first feedforward ``(N, nv)`` [N m]; ``None``: zeros.
        trials: maximum number of trials.
        tol: RMS error at which a run has converged [rad] (:func:`ilc.run`'s ``stop="rms"``).
        setup: the :class:`~twolink_pin.ILCSetup` it was resolved from (``None`` from arms).
    """

    true_arm: Arm
    model_arm: Arm
    reference: Reference
    kp: FloatArray
    kd: FloatArray
    plant: ilc.Plant
    target: FloatArray
    law: ilc.LearningLaw
    u0: FloatArray | None = None
    trials: int = 10
    tol: float = TOLERANCES["rms"]
    setup: SetupLike | None = None

    @property
    def dt(self) -> float:
        """Sample time [s]."""
        return float(self.plant.dt)

    @property
    def n_samples(self) -> int:
        """Samples per trial N."""
        return int(self.plant.n_samples)

    @property
    def start(self) -> FloatArray:
        """The reference's first configuration ``(nv,)`` [rad] (where the arm starts)."""
        return np.asarray(self.reference.q[0], dtype=np.float64)

    def with_law(self, law: ilc.LearningLaw) -> Experiment:
        """The same experiment learning with another law (arms, reference, plant shared)."""
        return replace(self, law=law)

    def run(self, callback: Callable[..., None] | None = None) -> ilc.ILCResult:
        """Run it: the :class:`ilc.ILCResult` (``extra["plant"]`` holds the plant,
        ``extra["law"]`` the law, e.g. an adaptive law's ``estimates``)."""
        import ilc

        result = ilc.run(
            self.plant, self.target, self.law, self.u0, max_trials=self.trials, tol=self.tol,
            stop="rms", callback=callback,
        )  # fmt: skip
        result.extra["plant"] = self.plant
        result.extra["law"] = self.law
        return result

    @classmethod
    def from_arms(
        cls,
        true_arm: Arm,
        model_arm: Arm | None = None,
        *,
        reference: Reference,
        law: str | LawSpec | ilc.LearningLaw = "model-based",
        kp: Any = None,
        kd: Any = None,
        feedback: bool = True,
        trials: int = 10,
        tol: float = TOLERANCES["rms"],
        u0: Any = None,
    ) -> Experiment:
        """An experiment on arms already built, with no :class:`~twolink_pin.ILCSetup`.

        Args:
            true_arm: the arm the plant simulates.
            model_arm: the arm the laws learn with; ``None``: a copy of ``true_arm``.
            reference: the :class:`~twolink_pin.Reference`; its ``dt`` and ``N`` are the
                trial's, its first sample the start.
            law: a law by name (:data:`~twolink_pin.experiments.law_spec.LAWS`), a
                :class:`~twolink_pin.LawSpec`, or a built :class:`ilc.LearningLaw`.
            kp: PD feedback proportional gains [N m/rad], one per joint or one for all;
                ``None``: designed from the model arm's mass matrix at the start
                (:func:`~twolink_pin.learning.feedback_design.design_pd`).
            kd: PD feedback derivative gains [N m s/rad], likewise.
            feedback: whether the PD loop runs inside each trial.
            trials: maximum number of trials, >= 1.
            tol: RMS error at which a run has converged [rad], > 0.
            u0: the first feedforward ``(N, nv)`` [N m]; ``None``: zeros.

        Raises:
            InputError: arms with different joints, gains of the wrong length, a bad law name,
                ``trials`` or ``tol``.
        """
        from twolink_pin.experiments.law_spec import LawSpec
        from twolink_pin.learning.arm_plant import ArmPlant
        from twolink_pin.learning.feedback_design import design_pd
        from twolink_pin.sim.records import PDFeedback

        model = true_arm.copy() if model_arm is None else model_arm
        if list(model.joint_names) != list(true_arm.joint_names):
            raise InputError(
                f"model_arm: expected the true arm's joints {list(true_arm.joint_names)}, got "
                f"{list(model.joint_names)}",
                "model_arm",
            )
        trials = as_int("trials", trials, minimum=1)
        tol = as_scalar("tol", tol, low=0.0, strict=True)
        start = np.asarray(reference.q[0], dtype=np.float64)
        if kp is None or kd is None:
            designed = design_pd(model, start)
            kp = designed[0] if kp is None else kp
            kd = designed[1] if kd is None else kd
        gains = (_per_joint("kp", kp, model.nv), _per_joint("kd", kd, model.nv))
        n, dt = int(reference.n_samples), float(reference.dt)
        pd = PDFeedback(*gains) if feedback else None
        plant = ArmPlant(true_arm, dt, n, q0=start, feedback=pd, reference=reference)
        if isinstance(law, str):
            law = LawSpec(name=law)
        if isinstance(law, LawSpec):
            law = law.build(_Context("nonlinear", dt, n, start, gains, feedback), model)
        first = None if u0 is None else as_matrix("u0", u0, (n, model.nv))
        return cls(
            true_arm, model, reference, gains[0], gains[1], plant, plant.output_reference, law,
            first, trials, tol,
        )  # fmt: skip


def _per_joint(name: str, values: Any, nv: int) -> FloatArray:
    out = np.asarray(values, dtype=np.float64)
    if out.ndim == 0 or out.shape == (1,):
        return np.full(nv, float(out.reshape(-1)[0]))
    if out.shape != (nv,) or not np.all(np.isfinite(out)):
        raise InputError(f"{name}: expected {nv} finite gains, one per joint, got {values!r}", name)
    return out.copy()


def linear_loop(
    arm: Arm, start: FloatArray, k_matrix: FloatArray, dt: float, n_samples: int
) -> ilc.LinearPlant:
    """``arm`` linearised at rest at ``start``, the feedback ``u = -K x`` closed: an
    :class:`ilc.LinearPlant` from the feedforward [N m] to the joint-angle deviation [rad].

    Args:
        arm: the arm.
        start: the configuration it is linearised at ``(nv,)`` [rad].
        k_matrix: the state feedback ``(nv, 2 nv)`` (zeros for none).
        dt: sample time [s].
        n_samples: samples per trial.
    """
    import ilc

    n = arm.nv
    a, b = arm.linearize(start, np.zeros(n))
    c = np.hstack([np.eye(n), np.zeros((n, n))])
    return ilc.LinearPlant(a - b @ k_matrix, b, c, dt, n_samples)


class _Context:
    """What a law is built from (:class:`~twolink_pin.experiments.law_spec.LawContext`),
    answered from what is already resolved: nothing is asked of the set-up again."""

    def __init__(
        self,
        plant: str,
        dt: float,
        n_samples: int,
        start: FloatArray,
        gains: tuple[FloatArray, FloatArray],
        feedback: bool,
    ) -> None:
        self.plant, self.dt, self.n_samples = plant, dt, n_samples
        self._start, self._gains, self._feedback = start, gains, feedback
        self._linear: ilc.LinearPlant | None = None
        self._linear_arm: Arm | None = None

    def feedback_gains(self, model: Arm) -> tuple[FloatArray, FloatArray]:
        return self._gains

    def linear_model(self, arm: Arm, model: Arm | None = None) -> ilc.LinearPlant:
        if self._linear is None or self._linear_arm is not arm:
            from twolink_pin.learning.ltv import feedback_matrix

            nv = arm.nv
            k = feedback_matrix(*self._gains, nv) if self._feedback else np.zeros((nv, 2 * nv))
            self._linear = linear_loop(arm, self._start, k, self.dt, self.n_samples)
            self._linear_arm = arm
        return self._linear


def resolve(
    setup: SetupLike,
    *,
    stage: Stage | None = None,
    names: Mapping[str, str] | None = None,
    before_law: Callable[[tuple[FloatArray, FloatArray]], None] | None = None,
    check_feedback: bool = True,
) -> Experiment:
    """The :class:`Experiment` ``setup`` describes, each part built once (see the module doc).

    Args:
        setup: the set-up.
        stage: wraps each step (:data:`STAGES`), e.g. to name a CLI flag in its errors.
        names: what to call the set-up's fields in a memory-budget refusal (CLI flags).
        before_law: called with the PD gains ``(kp, kd)`` before the law is built (the CLI
            checks its law options there).
        check_feedback: check the sampled PD loop on the true arm
            (:meth:`~twolink_pin.ILCSetup.check_feedback`); a caller that checks another arm
            (a sweep: the model arm) passes False.

    Raises:
        InputError: a bad robot, edit, reference, gain, an unstable sampled loop, a run that
            cannot fit in memory, or a law that cannot run on the plant.
        ModelError: edits that give no valid arm.
    """
    from twolink_pin.learning.arm_plant import ArmPlant
    from twolink_pin.sim.records import PDFeedback

    step: Stage = stage or (lambda name: contextlib.nullcontext())
    with step("model_arm"):
        model = setup.model_arm()
    with step("true_arm"):
        true = setup.true_arm()
    with step("size"):
        setup.check_size(model.nv, names)
    with step("reference"):
        reference = setup.make_reference(model)
    with step("gains"):
        gains = setup.feedback_gains(model, reference)
    if before_law is not None:
        before_law(gains)
    start = np.asarray(reference.q[0], dtype=np.float64)
    n = setup.n_samples
    linear = None
    if setup.plant == "linear":
        linear = setup.linear_model(true, model, reference=reference, gains=gains)
    if check_feedback:
        with step("feedback"):
            setup.check_feedback(true, model=model, reference=reference, gains=gains, linear=linear)
    with step("adapt"):
        setup.law.check_adapt(setup, model)
    plant: Any
    if linear is not None:
        k = setup.feedback_matrix(model, gains)
        x_ref = np.hstack([reference.q - start, reference.v])[:n]
        plant = ShiftedPlant(linear, x_ref @ k.T)
        target = reference.outputs(0) - start
    else:
        from twolink_pin.sim.effects_spec import effects_options

        pd = PDFeedback(*gains) if setup.feedback else None
        options = effects_options(setup.effects)
        _warn_elastic(true, options, reference, pd, setup.dt)
        with step("plant"), warnings.catch_warnings():  # the options checked on the true arm
            if setup.u0 == "model":  # no fall without feedback: the first input holds it
                warnings.simplefilter("ignore", ModelWarning)
            plant = ArmPlant(
                true, setup.dt, n, q0=start, feedback=pd, reference=reference,
                options=options,
            )  # fmt: skip
            target = plant.output_reference
            if setup.law.name in TASK_LAWS:  # the tool sensor's readings are the output
                plant, target = tool_plant(setup, plant)
    with step("law"):
        law = build_law(setup, model, reference, gains)
    u0 = setup.inverse_dynamics(model, reference) if setup.u0 == "model" else None
    return Experiment(
        true, model, reference, gains[0], gains[1], plant, target, law, u0, setup.trials,
        setup.tol, setup,
    )  # fmt: skip


def _warn_elastic(arm: Arm, options: Any, reference: Reference, pd: Any, dt: float) -> None:
    """A :class:`~twolink_pin.exceptions.ModelWarning` for elastic joints that break a
    stability limit along the reference (:mod:`~twolink_pin.sim.elastic_limits`)."""
    effects = options.effects
    if effects is None or effects.elasticity is None:
        return
    from twolink_pin.sim.elastic_limits import warn_elastic_limits

    q = reference.q
    configs = list(q[np.linspace(0, len(q) - 1, 5).astype(int)])
    warn_elastic_limits(
        arm.model, effects.elasticity, configs, None if pd is None else pd.kd, dt,
        substeps=options.substeps, feedback_mode=pd.mode if pd is not None else "sampled",
    )  # fmt: skip


def build_law(
    setup: SetupLike, model: Arm, reference: Reference, gains: tuple[FloatArray, FloatArray]
) -> ilc.LearningLaw:
    """``setup.law`` built on ``model`` from the reference and gains already worked out (the
    set-up is asked for nothing it would compute again)."""
    if setup.law.name in TASK_LAWS:
        return build_task_law(setup, model, setup.law.name, setup.law.r_weight,
                              setup.law.task_model)  # fmt: skip
    start = np.asarray(reference.q[0], dtype=np.float64)
    context = _Context(setup.plant, setup.dt, setup.n_samples, start, gains, setup.feedback)
    return setup.law.build(context, model)


class ShiftedPlant:
    """An LTI closed loop whose reference enters as a fixed extra input: ``y = G (u + w)``
    (the linear plant of a set-up, in deviation coordinates from the start)."""

    def __init__(self, linear: ilc.LinearPlant, w: np.ndarray) -> None:
        self.linear, self.w = linear, w
        self.n_samples, self.n_inputs = linear.n_samples, linear.n_inputs
        self.n_outputs, self.dt = linear.n_outputs, linear.dt
        self.relative_degree = 1

    def initial_output(self) -> np.ndarray:
        return np.zeros(self.n_outputs)

    def simulate(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(self.linear.simulate(np.asarray(u) + self.w))
