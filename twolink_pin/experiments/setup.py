r"""One ILC experiment on an arm, as data: :class:`ILCSetup` (behind ``twolink-ilc run`` and
:func:`twolink_pin.experiments.sweeps`).

A set-up names the robot (:mod:`~twolink_pin.model.robots`: the bundled paper arm by
default, an example-robot-data name or a URDF path, with locked joints), the edits that make the
true arm (``true_params``) and the model arm the laws learn with (``model_params``, the unedited
robot by default; :mod:`~twolink_pin.model.edits`), the plant, the reference, the feedback
and the law (:class:`LawSpec`). It is a frozen, picklable dataclass of plain values, so a sweep
ships it to worker processes or a Dask cluster. Every arm goes through the same code path.

Defaults on the paper's arm (see ``docs/nonlinear-ilc.md``): the arm starts at rest hanging
down, :math:`q_0 = (-\pi/2, 0)`, and follows a quintic (minimum-jerk) move to
:math:`(0, \pi/2)` over the first 6 s of an 8 s trial at 1 ms, under PD feedback
:math:`K_p = (50, 20)` N m/rad, :math:`K_d = (5, 2)` N m s/rad. On any other robot the move
starts at mid-limits and moves every joint by up to 0.5 rad
(:func:`~twolink_pin.model.robots.default_move`), and the PD gains are designed per joint
from the model arm's mass matrix at the start (:func:`~twolink_pin.learning.feedback_design.
design_pd`; asked for on the paper's arm by giving ``wn`` or ``zeta``). The reference may also
come from a waypoint or trajectory file (:mod:`~twolink_pin.experiments.reference_file`).
``plant="linear"`` swaps the nonlinear arm for its LTI linearisation at the start (deviation
coordinates, the same PD loop); the step reference moves each joint by up to 0.5 rad.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ilc.runner import TOLERANCES
from twolink_pin._validation import FloatArray, as_choice, as_int, as_matrix, as_scalar
from twolink_pin.exceptions import InputError
from twolink_pin.experiments.law_spec import DEFAULT_GAINS, LAWS, LawSpec
from twolink_pin.experiments.size_check import check_grid, check_run_size
from twolink_pin.experiments.task_setup import check_task_fields
from twolink_pin.model.edits import TEMPLATE_KEYS, apply_edits, check_edits
from twolink_pin.model.robots import (
    PAPER,
    as_numbers,
    check_in_limits,
    default_move,
    per_joint,
)
from twolink_pin.sim.effects_spec import check_effects_text

if TYPE_CHECKING:  # pragma: no cover
    import ilc
    from twolink_pin.experiments.experiment import Experiment
    from twolink_pin.model.arm import Arm
    from twolink_pin.sim.references import Reference

__all__ = ["ARM_KEYS", "DEFAULT_GAINS", "GOAL", "LAWS", "Q0", "STEP", "ILCSetup", "LawSpec"]

#: Initial configuration of the paper's arm [rad]: at rest, hanging down.
Q0 = (-math.pi / 2, 0.0)
#: Goal of the paper arm's quintic reference [rad].
GOAL = (0.0, math.pi / 2)
#: Step height of the paper arm's step reference [rad].
STEP = (0.5, 0.5)
#: PD feedback gains of the paper's arm: [N m/rad], [N m s/rad].
PAPER_KP, PAPER_KD = (50.0, 20.0), (5.0, 2.0)
PLANTS = ("nonlinear", "linear")
REFERENCES = ("quintic", "step", "file")
U0S = ("zero", "model")
#: Keys of the paper arm's template (more edit keys: :mod:`twolink_pin.model.edits`).
ARM_KEYS = TEMPLATE_KEYS


#: the highest PD natural frequency accepted [rad/s] (no physical loop is faster; kp = wn^2
#: overflows past ~1e154)
MAX_WN = 1e6


@dataclass(frozen=True)
class ILCSetup:
    """One ILC experiment on a (true) arm learning with a model arm.

    Attributes:
        law: the learning law.
        plant: ``"nonlinear"`` (the Pinocchio arm, RK4) or ``"linear"`` (its LTI model at the
            start; the ``"model-based"`` law does not run on it: :meth:`LawSpec.check_plant`).
        true_params: edits that make the true arm from the robot, e.g. ``{"m1": 1.3}`` on the
            paper's arm or ``{"payload@tool0": 1.0}`` (:mod:`~twolink_pin.model.edits`).
        model_params: edits that make the model arm (default none: the unedited robot).
        reference: ``"quintic"``, ``"step"`` or ``"file"`` (set when ``reference_file`` is).
        horizon: trial length [s].
        dt: sample time [s].
        kp: PD feedback proportional gains [N m/rad], one per joint (or one for all);
            ``None``: the robot's default (see the module docstring).
        kd: PD feedback derivative gains [N m s/rad], likewise.
        feedback: whether the PD loop runs inside each trial.
        trials: maximum number of trials.
        tol: RMS error at which a run has converged [rad]: :func:`ilc.run`'s rule ``stop="rms"``
            and its default tolerance (``ilc.runner.TOLERANCES``).
        u0: first feedforward: ``"zero"``, or ``"model"``, the model arm's inverse dynamics
            along the reference (nonlinear plant only), or ``"transfer:DIR,..."`` (below).
        robot: ``"paper"``, an example-robot-data name, a URDF path, or an
            :class:`~twolink_pin.Arm` itself (e.g. one carrying a payload; used as built: no
            locked joints or template edits; defaults as on any robot other than the paper's).
        locked_joints: joints to lock; ``None``: the robot's default (Panda's fingers).
        q_start: start of the reference [rad], one per joint; ``None``: the robot's default.
        q_goal: goal of the quintic move (or the step's end) [rad]; ``None``: the default.
        reference_file: a waypoint/trajectory CSV or ``.npz`` file for the reference.
        wn: natural frequency of the designed PD loop [rad/s]; ``None``: 10.
        zeta: damping ratio of the designed PD loop [-]; ``None``: 1.
        gravity_compensated: the robot's controller adds the gravity torque to every command
            itself (a Franka): the true and the model arm are then the robot without gravity
            (its model's gravity set to zero), as the robot sees the command; the law, the
            stand-in and a model feedforward (``u0="model"``) all use them.
        effects: the true arm's effects as text (:mod:`~twolink_pin.sim.effects_spec`); ``""``.
        tool: the tool frame of a task-space experiment, or ``None``
            (:mod:`~twolink_pin.experiments.task_setup`).
        path: the tool path (``circle:radius=R,speed=V[,center=x,y,z]``, ``line:...`` or a CSV
            file), the reference by IK of the model arm; ``None``: a joint reference.
        sensor: the tool sensor on ``tool`` as text, ``"rate=HZ,latency=S,noise=M"`` (any of
            them; :func:`~twolink_pin.task.sensor.parse_sensor`); ``""``: ideal, at the ILC
            rate. A task-space law learns from its readings; a session's stand-in logs them.
    """

    law: LawSpec = field(default_factory=LawSpec)
    plant: str = "nonlinear"
    true_params: Mapping[str, float] = field(default_factory=dict)
    model_params: Mapping[str, float] = field(default_factory=dict)
    reference: str = "quintic"
    horizon: float = 8.0
    dt: float = 1e-3
    kp: tuple[float, ...] | None = None
    kd: tuple[float, ...] | None = None
    feedback: bool = True
    trials: int = 10
    tol: float = TOLERANCES["rms"]
    u0: str = "zero"
    robot: str | Arm = PAPER
    locked_joints: tuple[str, ...] | None = None
    q_start: tuple[float, ...] | None = None
    q_goal: tuple[float, ...] | None = None
    reference_file: str | None = None
    wn: float | None = None
    zeta: float | None = None
    gravity_compensated: bool = False
    effects: str = ""
    tool: str | None = None
    path: str | None = None
    sensor: str = ""

    def __post_init__(self) -> None:
        if isinstance(self.law, str):  # a law name: its defaults
            object.__setattr__(self, "law", LawSpec(self.law))
        if not isinstance(self.law, LawSpec):
            raise InputError(f"law: expected a LawSpec or a law name, got {self.law!r}", "law")
        if not isinstance(self.feedback, (bool, np.bool_)):
            raise InputError(f"feedback: expected True or False, got {self.feedback!r}", "feedback")
        as_choice("plant", self.plant, PLANTS)
        as_choice("reference", self.reference, REFERENCES)
        object.__setattr__(self, "true_params", check_edits(self.true_params, "true_params"))
        object.__setattr__(self, "model_params", check_edits(self.model_params, "model_params"))
        check_grid(self.horizon, self.dt)
        if not (self.dt > 0 and self.horizon >= 2 * self.dt):
            raise InputError(
                f"horizon, dt: expected dt > 0 and horizon >= 2 dt, got {self.horizon}, {self.dt}",
                "dt",
            )
        ok = self.u0 in U0S or str(self.u0).startswith("transfer:")
        if not ok or (self.u0 != "zero" and self.plant == "linear"):
            raise InputError(f"u0: expected 'zero' or (nonlinear plant only) 'model' or "
                             f"'transfer:DIR,...', got {self.u0!r} on the {self.plant} plant",
                             "u0")  # fmt: skip
        object.__setattr__(self, "trials", as_int("trials", self.trials, minimum=1))
        if not (isinstance(self.tol, (int, float)) and math.isfinite(self.tol) and self.tol > 0):
            raise InputError(f"tol: expected a finite number > 0 [rad], got {self.tol!r}", "tol")
        self._check_robot_fields()
        check_effects_text(self.effects, self.plant == "linear")
        check_task_fields(self)
        if not isinstance(self.gravity_compensated, bool):
            raise InputError(
                f"gravity_compensated: expected True or False, got {self.gravity_compensated!r}",
                "gravity_compensated",
            )

    def _check_robot_fields(self) -> None:
        if not isinstance(self.robot, str):
            from twolink_pin.model.arm import Arm

            if not isinstance(self.robot, Arm):
                raise InputError(
                    f"robot: expected a name, a URDF path or an Arm, got {self.robot!r}", "robot"
                )
        elif not self.robot:
            raise InputError(f"robot: expected a name or a URDF path, got {self.robot!r}", "robot")
        if self.locked_joints is not None:
            names = self.locked_joints
            if isinstance(names, str) or not all(isinstance(j, str) for j in names):
                raise InputError(
                    f"locked_joints: expected joint names, got {names!r}", "locked_joints"
                )
            object.__setattr__(self, "locked_joints", tuple(names))
        for name in ("kp", "kd"):
            object.__setattr__(self, name, as_numbers(name, getattr(self, name), low=0.0))
        for name in ("q_start", "q_goal"):
            object.__setattr__(self, name, as_numbers(name, getattr(self, name)))
        for name in ("wn", "zeta"):
            if getattr(self, name) is not None:
                as_scalar(name, getattr(self, name), low=0.0, strict=True)
        if self.wn is not None and self.wn > MAX_WN:
            raise InputError(
                f"wn: expected a natural frequency up to {MAX_WN:g} rad/s, got {self.wn:g}", "wn"
            )
        if (self.wn is not None or self.zeta is not None) and None not in (self.kp, self.kd):
            raise InputError("wn, zeta: give the PD design (wn, zeta) or kp and kd, not both", "wn")
        if self.reference_file is not None:
            object.__setattr__(self, "reference_file", str(self.reference_file))
            if self.reference == "quintic":
                object.__setattr__(self, "reference", "file")
            if self.reference != "file" or self.q_start is not None or self.q_goal is not None:
                raise InputError(
                    "reference_file: the file is the reference; give it without a step "
                    "reference, q_start or q_goal",
                    "reference_file",
                )
        elif self.reference == "file":
            raise InputError("reference: 'file' needs a reference_file", "reference")

    @property
    def n_samples(self) -> int:
        """Samples per trial."""
        return round(self.horizon / self.dt)

    def check_size(self, nv: int, names: Mapping[str, str] | None = None) -> float:
        """The memory one run on an arm of ``nv`` joints needs [bytes], refused (``InputError``
        naming ``dt``, ``horizon`` or ``trials``, or ``names`` of them) over the budget:
        :func:`~twolink_pin.experiments.size_check.check_run_size`."""
        return check_run_size(self, nv, names)

    def with_true(self, params: Mapping[str, float]) -> ILCSetup:
        """The same set-up on another true arm (``params`` update :attr:`true_params`)."""
        return replace(self, true_params={**self.true_params, **params})

    @property
    def robot_name(self) -> str:
        """The robot as text: its name or path, or the ``repr`` of an :class:`Arm` given."""
        return self.robot if isinstance(self.robot, str) else repr(self.robot)

    def to_dict(self, gains: tuple[FloatArray, FloatArray] | None = None) -> dict[str, Any]:
        """Every parameter, JSON-ready; ``kp`` and ``kd`` as used (designed or default; pass
        ``gains``, e.g. an :class:`Experiment`'s, not to work them out again). An
        :class:`Arm` given as the robot is written as its ``repr``."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["law"] = asdict(self.law)
        out["robot"] = self.robot_name
        out["true_params"], out["model_params"] = dict(self.true_params), dict(self.model_params)
        if out["law"].get("adapt") is None:  # a fixed-model law: as before adapt existed
            out["law"].pop("adapt", None)
        if out["law"].get("task_model") == "auto":  # as before the option existed
            out["law"].pop("task_model", None)
        if not self.gravity_compensated:  # as before the option existed
            out.pop("gravity_compensated")
        out = {k: v for k, v in out.items() if k not in ("effects", "tool", "path", "sensor") or v}
        out["n_samples"] = self.n_samples
        kp, kd = self.feedback_gains(self.model_arm()) if gains is None else gains
        out["kp"], out["kd"] = np.asarray(kp).tolist(), np.asarray(kd).tolist()
        return out

    def resolve(self, **options: Any) -> Experiment:
        """The :class:`~twolink_pin.experiments.experiment.Experiment` this set-up describes:
        the arms, the reference (a file read once), the gains, the plant and the law, each
        built once (:func:`~twolink_pin.experiments.experiment.resolve`; ``options`` go there).
        """
        from twolink_pin.experiments.experiment import resolve

        return resolve(self, **options)

    # ---------------------------------------------------------------- arms and references
    def model_arm(self) -> Arm:
        """The arm the laws learn with: the robot with :attr:`model_params` applied."""
        arm = apply_edits(self.robot, self.model_params, self.locked_joints, "model_params")
        return self._gravity_off(arm)

    def _gravity_off(self, arm: Arm) -> Arm:
        """``arm``, without gravity for a gravity-compensated robot (a named robot or an Arm)."""
        if not self.gravity_compensated or arm.gravity_constant == 0.0:
            return arm
        import pinocchio as pin

        out = arm.copy()
        out.model.gravity = pin.Motion.Zero()
        return out

    def true_arm(self) -> Arm:
        """The arm the plant simulates: the robot with :attr:`true_params` applied."""
        arm = apply_edits(self.robot, self.true_params, self.locked_joints, "true_params")
        return self._gravity_off(arm)

    def arms(self) -> tuple[Arm, Arm]:
        """``(true_arm, model_arm)``, each an independent copy.

        Raises:
            InputError: an unknown robot, or an edit naming an unknown link, joint or frame.
            ModelError: a URDF or an edit that gives no valid arm.
        """
        return self.true_arm(), self.model_arm()

    def endpoints(self, model: Arm) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(q_start, q_goal, step)`` [rad] of the quintic and step references.

        Raises:
            InputError: ``q_start`` or ``q_goal`` of the wrong length or outside the joint
                limits (the message names the joint).
        """
        if self.robot == PAPER:
            start, goal, step = np.array(Q0), np.array(GOAL), np.array(STEP)
        else:
            start, goal = default_move(model)
            step = goal - start
        if self.q_start is not None:
            start = per_joint("q_start", self.q_start, model, self.robot_name)
        if self.q_goal is not None:
            goal = per_joint("q_goal", self.q_goal, model, self.robot_name)
            step = goal - start
        check_in_limits("q_start", start, model)
        check_in_limits("q_goal", goal, model)
        return start, goal, step

    def make_reference(self, model: Arm | None = None) -> Reference:
        """The :class:`~twolink_pin.Reference` (``N + 1`` samples) of the experiment.

        Args:
            model: the model arm (its joints and limits); default :meth:`model_arm`.
        """
        from twolink_pin.experiments.reference_file import read_reference
        from twolink_pin.sim.references import quintic_reference, step_reference

        arm = self.model_arm() if model is None else model
        self.check_size(arm.nv)  # before anything of N samples is allocated
        n = self.n_samples
        if self.path is not None:
            from twolink_pin.experiments.task_setup import task_reference

            return task_reference(self)
        if self.reference_file is not None:
            ref = read_reference(self.reference_file, arm.joint_names, n, self.dt)
            check_in_limits("reference_file", ref.q, arm)
            return ref
        start, goal, step = self.endpoints(arm)
        if self.reference == "step":
            return step_reference(step, q0=start, N=n, dt=self.dt)
        return quintic_reference(start, goal, N=n, dt=self.dt, duration=min(6.0, n * self.dt))

    # ---------------------------------------------------------------- feedback
    def feedback_gains(
        self, model: Arm, reference: Reference | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """``(kp, kd)`` of the PD loop, one per joint: as given, else the robot's default.

        The default is the paper's ``(50, 20)``, ``(5, 2)`` on the paper's arm and the design of
        :func:`~twolink_pin.learning.feedback_design.design_pd` from ``model`` at the start of
        ``reference`` (default :meth:`make_reference`) elsewhere, or wherever ``wn`` or ``zeta``
        is given.
        """
        from twolink_pin.learning.feedback_design import DEFAULT_WN, DEFAULT_ZETA, design_pd

        default: tuple[tuple[float, ...], tuple[float, ...]] = (PAPER_KP, PAPER_KD)
        designed = self.robot != PAPER or self.wn is not None or self.zeta is not None
        if designed and None in (self.kp, self.kd):
            start = (self.make_reference(model) if reference is None else reference).q[0]
            wn = DEFAULT_WN if self.wn is None else self.wn
            zeta = DEFAULT_ZETA if self.zeta is None else self.zeta
            default = design_pd(model, start, wn, zeta)
        kp = default[0] if self.kp is None else self.kp
        kd = default[1] if self.kd is None else self.kd
        label = self.robot_name
        return per_joint("kp", kp, model, label), per_joint("kd", kd, model, label)

    def feedback_matrix(
        self, model: Arm, gains: tuple[FloatArray, FloatArray] | None = None
    ) -> FloatArray:
        """The state feedback ``K`` ``(nv, 2 nv)`` of the PD loop (zeros without feedback);
        ``gains`` default :meth:`feedback_gains`."""
        from twolink_pin.learning.ltv import feedback_matrix

        if not self.feedback:
            return np.zeros((model.nv, 2 * model.nv))
        return feedback_matrix(*(self.feedback_gains(model) if gains is None else gains), model.nv)

    def linear_model(
        self,
        arm: Arm,
        model: Arm | None = None,
        *,
        reference: Reference | None = None,
        gains: tuple[FloatArray, FloatArray] | None = None,
    ) -> ilc.LinearPlant:
        """``arm`` linearised at rest at the start, PD loop closed: an :class:`ilc.LinearPlant`
        from the feedforward to the joint-angle deviation (``model``: the model arm, for the
        gains and the start; default :meth:`model_arm`; ``reference`` and ``gains`` default
        :meth:`make_reference` and :meth:`feedback_gains`)."""
        from twolink_pin.experiments.experiment import linear_loop

        model = self.model_arm() if model is None else model
        ref = self.make_reference(model) if reference is None else reference
        k = self.feedback_matrix(model, gains)
        return linear_loop(arm, ref.q[0], k, self.dt, self.n_samples)

    def check_feedback(
        self,
        arm: Arm,
        samples: int = 9,
        *,
        model: Arm | None = None,
        reference: Reference | None = None,
        gains: tuple[FloatArray, FloatArray] | None = None,
        linear: ilc.LinearPlant | None = None,
    ) -> float:
        r"""Check that the sampled PD loop is stable on ``arm`` along the reference.

        :func:`~twolink_pin.learning.feedback_design.check_sampled_pd` at ``samples``
        configurations of the reference (:math:`\rho(\Phi - \Gamma K) < 1`; e.g. the paper's
        arm at ``dt`` 10 ms with the default ``kd`` fails it). The linear plant closes its PD
        loop in continuous time (:meth:`linear_model`): there the check is :math:`\rho(A_d) < 1`.

        Args:
            arm: the arm the loop runs on (the true arm).
            samples: reference configurations checked, >= 1.
            model, reference, gains: the model arm, the reference and the PD gains, when
                already worked out (default :meth:`model_arm`, :meth:`make_reference`,
                :meth:`feedback_gains`).
            linear: the linear plant's loop, when already built (:meth:`linear_model`).

        Returns:
            The largest spectral radius found (0 without feedback).

        Raises:
            InputError: the loop is unstable (one line naming ``dt`` and ``kd``, the joint
                whose mode is unstable and its largest stable ``kd``, and the CLI flags
                ``--dt`` and ``--fb-kd``).
        """
        from twolink_pin.learning.feedback_design import check_sampled_pd

        if not self.feedback:
            return 0.0
        model = self.model_arm() if model is None else model
        ref_ = self.make_reference(model) if reference is None else reference
        if self.plant == "linear":
            if linear is None:
                linear = self.linear_model(arm, model, reference=ref_, gains=gains)
            worst = float(np.max(np.abs(np.linalg.eigvals(linear.Ad))))
            if worst >= 1.0:
                raise InputError(
                    f"kp, kd: the PD loop of the linear plant is unstable (spectral radius "
                    f"{worst:.3g} >= 1); change the feedback gains (--fb-kp, --fb-kd)",
                    "kd",
                )
            return worst
        ref = ref_.q
        configs = ref[np.linspace(0, len(ref) - 1, max(int(samples), 1)).astype(int)]
        kp, kd = self.feedback_gains(model, ref_) if gains is None else gains
        return check_sampled_pd(arm, configs, kp, kd, self.dt)

    # ---------------------------------------------------------------- running
    def inverse_dynamics(self, arm: Arm, reference: Reference | None = None) -> np.ndarray:
        r"""Torques ``(N, nv)`` [N m] that make ``arm`` follow the reference exactly:
        :math:`\tau_j = M(r_j)\ddot r_j + C(r_j, \dot r_j)\dot r_j + G(r_j) + D \dot r_j`
        (``reference`` default :meth:`make_reference`)."""
        import pinocchio as pin

        ref = self.make_reference() if reference is None else reference
        data = arm.model.createData()
        n = self.n_samples
        tau = np.array([pin.rnea(arm.model, data, ref.q[j], ref.v[j], ref.a[j]) for j in range(n)])
        return tau + ref.v[:n] * arm.damping

    def build(self) -> tuple[ilc.Plant, np.ndarray, Arm]:
        """``(plant, reference (N, nv), model_arm)``: what :func:`ilc.run` needs, and the model
        (the parts of :meth:`resolve`)."""
        experiment = self.resolve()
        return experiment.plant, experiment.target, experiment.model_arm

    def run(self, callback: Callable[..., None] | None = None, *, u0: Any = None) -> ilc.ILCResult:
        """Resolve and run: :meth:`Experiment.run
        <twolink_pin.experiments.experiment.Experiment.run>` of :meth:`resolve`; ``u0``: the
        first input ``(N, nv)`` [N m], which a ``transfer:`` one needs
        (:func:`twolink_pin.transfer.u0_source.transfer_input`)."""
        experiment = self.resolve()
        if u0 is not None:
            shape = (experiment.n_samples, experiment.model_arm.nv)
            experiment = replace(experiment, u0=as_matrix("u0", u0, shape))
        elif self.u0 not in U0S:  # transfer: predicted by the caller
            raise InputError("u0: a transfer: source needs run(u0=transfer_input(...)[0])", "u0")
        return experiment.run(callback)
