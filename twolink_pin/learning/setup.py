r"""One ILC experiment on the arm, as data: :class:`ILCSetup` (behind ``twolink-ilc run`` and
:func:`twolink_pin.learning.sweeps`).

A set-up names the true arm (``true_params`` for :meth:`Arm.from_params
<twolink_pin.Arm.from_params>`), the model arm the laws learn with (``model_params``, the paper's
arm by default), the plant, the reference, the feedback and the law (:class:`LawSpec`). It is a
frozen, picklable dataclass, so a sweep ships it to worker processes or a Dask cluster.

Defaults (they work on the bundled arm, see ``docs/nonlinear-ilc.md``): the arm starts at rest
hanging down, :math:`q_0 = (-\pi/2, 0)`, and follows a quintic (minimum-jerk) move to
:math:`(0, \pi/2)` over the first 6 s of an 8 s trial at 1 ms, under PD feedback
:math:`K_p = (50, 20)` N m/rad, :math:`K_d = (5, 2)` N m s/rad. ``plant="linear"`` swaps the
nonlinear arm for its LTI linearisation at :math:`q_0` (deviation coordinates, the same PD loop);
the step reference then moves both joints by 0.5 rad.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from twolink_pin._validation import as_choice, as_int
from twolink_pin.exceptions import InputError

if TYPE_CHECKING:  # pragma: no cover
    import ilc
    from twolink_pin.model.arm import Arm
    from twolink_pin.sim.references import Reference

#: Initial configuration [rad]: at rest, hanging down.
Q0 = (-math.pi / 2, 0.0)
#: Goal of the quintic reference [rad].
GOAL = (0.0, math.pi / 2)
#: Step height of the step reference [rad].
STEP = (0.5, 0.5)
PLANTS = ("nonlinear", "linear")
REFERENCES = ("quintic", "step")
U0S = ("zero", "model")
ARM_KEYS = ("m1", "m2", "l1", "l2", "g", "payload")


@dataclass(frozen=True)
class LawSpec:
    """A learning law by name, with its options.

    Gains of the model-free laws scale the feedback gains: ``p`` learns with
    :math:`L = \\text{gain}\\,\\mathrm{diag}(K_p)`, ``d`` with :math:`\\text{gain}\\,
    \\mathrm{diag}(K_d)`, ``pd`` with both (or absolute ``kp``/``kd`` when given).

    Attributes:
        name: ``"p"``, ``"d"``, ``"pd"``, ``"norm-optimal"`` or ``"model-based"`` (nonlinear
            plant only).
        gain: scale of the feedback gains for p/d/pd [-]; ``None``: :data:`DEFAULT_GAINS`.
        kp: absolute proportional learning gain [N m/rad] (overrides ``gain`` for p/pd).
        kd: absolute derivative learning gain [N m s/rad] (overrides ``gain`` for d/pd).
        q_cutoff: Q-filter cut-off [Hz] for p/d/pd; 0 for none.
        q_order: Butterworth order of one Q-filter pass.
        lead: samples the error leads the input (p/d/pd).
        r_weight: input-change weight of norm-optimal/model-based [1/(N m)^2]; ``None``: the
            law's default.
    """

    name: str = "model-based"
    gain: float | None = None
    kp: float | None = None
    kd: float | None = None
    q_cutoff: float = 2.0
    q_order: int = 2
    lead: int = 1
    r_weight: float | None = None

    def __post_init__(self) -> None:
        as_choice("law", self.name, LAWS)
        if not self.q_cutoff >= 0:
            raise InputError(f"q_cutoff: expected >= 0 [Hz], got {self.q_cutoff!r}", "q_cutoff")
        for name in ("gain", "kp", "kd", "r_weight"):
            value = getattr(self, name)
            low_ok = value is None or (value > 0 if name == "r_weight" else value >= 0)
            if value is not None and not (math.isfinite(value) and low_ok):
                bound = "> 0" if name == "r_weight" else ">= 0"
                raise InputError(f"{name}: expected a finite number {bound}, got {value!r}", name)

    def check_plant(self, plant: str) -> None:
        """Raise unless this law runs on ``plant`` (the model-based law needs ``"nonlinear"``).

        Raises:
            InputError: the model-based law on the linear plant, which has no trajectory to
                relinearise along (the message names the law, the plant and what to use).
        """
        if self.name == "model-based" and plant != "nonlinear":
            raise InputError(
                "law: 'model-based' needs plant 'nonlinear' (it relinearises the model arm "
                f"along each trial), got plant {plant!r}; on the linear plant use law "
                "'norm-optimal', the LTI law on the model arm's linearisation",
                "law",
            )

    def build(self, setup: ILCSetup, model_arm: Arm) -> ilc.LearningLaw:
        """The :class:`ilc.LearningLaw` for ``setup``, learning with ``model_arm``.

        Raises:
            InputError: a law that cannot run on ``setup.plant`` (:meth:`check_plant`).
        """
        import ilc

        self.check_plant(setup.plant)
        kp_fb, kd_fb = np.diag(setup.kp), np.diag(setup.kd)
        if self.name == "model-based":
            from twolink_pin.learning.model_based import ModelBasedILC

            r = 1e-8 if self.r_weight is None else self.r_weight
            return ModelBasedILC(model_arm, r_weight=r)
        if self.name == "norm-optimal":
            # the model arm linearised at q0 with the PD loop: an LTI model (O(N) Riccati path)
            return ilc.NormOptimal(r=self.r_weight, model=setup.linear_model(model_arm))
        gain = DEFAULT_GAINS.get(self.name, 1.0) if self.gain is None else self.gain
        kp = gain * kp_fb if self.kp is None else self.kp
        kd = gain * kd_fb if self.kd is None else self.kd
        law: Any
        if self.name == "p":
            law = ilc.PType(kp, lead=self.lead)
        elif self.name == "d":
            law = ilc.DType(kd, lead=self.lead)
        else:
            law = ilc.PDType(kp=kp, kd=kd, lead=self.lead)
        if self.q_cutoff > 0:
            law = ilc.QFilter(law, cutoff=self.q_cutoff, order=self.q_order)
        return law


LAWS = ("p", "d", "pd", "norm-optimal", "model-based")
#: Default ``gain`` per model-free law (tuned on the default set-up, docs/nonlinear-ilc.md).
DEFAULT_GAINS = {"p": 1.0, "d": 2.0, "pd": 1.0}


def _arm_params(name: str, params: Mapping[str, float]) -> dict[str, float]:
    bad = sorted(set(params) - set(ARM_KEYS))
    if bad:
        raise InputError(
            f"{name}: unknown arm parameter {bad[0]!r}; expected some of {', '.join(ARM_KEYS)}",
            name,
        )
    return {k: float(v) for k, v in params.items()}


@dataclass(frozen=True)
class ILCSetup:
    """One ILC experiment on a (true) arm learning with a model arm.

    Attributes:
        law: the learning law.
        plant: ``"nonlinear"`` (the Pinocchio arm, RK4) or ``"linear"`` (its LTI model at q0;
            the ``"model-based"`` law does not run on it: :meth:`LawSpec.check_plant`).
        true_params: parameters of the true arm for ``Arm.from_params`` (default: the paper's).
        model_params: parameters of the model arm (default: the paper's, ``Arm.paper()``).
        reference: ``"quintic"`` or ``"step"``.
        horizon: trial length [s].
        dt: sample time [s].
        kp: PD feedback proportional gains [N m/rad]; ``feedback=False`` for open loop.
        kd: PD feedback derivative gains [N m s/rad].
        feedback: whether the PD loop runs inside each trial.
        trials: maximum number of trials.
        tol: RMS error at which a run has converged [rad].
        u0: first feedforward: ``"zero"``, or ``"model"``, the model arm's inverse dynamics
            along the reference (computed torque; nonlinear plant only).
    """

    law: LawSpec = field(default_factory=LawSpec)
    plant: str = "nonlinear"
    true_params: Mapping[str, float] = field(default_factory=dict)
    model_params: Mapping[str, float] = field(default_factory=dict)
    reference: str = "quintic"
    horizon: float = 8.0
    dt: float = 1e-3
    kp: tuple[float, float] = (50.0, 20.0)
    kd: tuple[float, float] = (5.0, 2.0)
    feedback: bool = True
    trials: int = 10
    tol: float = 1e-6
    u0: str = "zero"

    def __post_init__(self) -> None:
        as_choice("plant", self.plant, PLANTS)
        as_choice("reference", self.reference, REFERENCES)
        _arm_params("true_params", self.true_params)
        _arm_params("model_params", self.model_params)
        if not (self.dt > 0 and self.horizon >= 2 * self.dt):
            raise InputError(
                f"horizon, dt: expected dt > 0 and horizon >= 2 dt, got {self.horizon}, {self.dt}",
                "dt",
            )
        if self.u0 not in U0S or (self.u0 == "model" and self.plant == "linear"):
            raise InputError(
                f"u0: expected 'zero' or (nonlinear plant only) 'model', got {self.u0!r} on "
                f"the {self.plant} plant",
                "u0",
            )
        object.__setattr__(self, "trials", as_int("trials", self.trials, minimum=1))
        if not (isinstance(self.tol, (int, float)) and math.isfinite(self.tol) and self.tol > 0):
            raise InputError(f"tol: expected a finite number > 0 [rad], got {self.tol!r}", "tol")

    @property
    def n_samples(self) -> int:
        """Samples per trial."""
        return round(self.horizon / self.dt)

    def with_true(self, params: Mapping[str, float]) -> ILCSetup:
        """The same set-up on another true arm (``params`` update :attr:`true_params`)."""
        return replace(self, true_params={**self.true_params, **params})

    def to_dict(self) -> dict[str, Any]:
        """Every parameter, JSON-ready."""
        out = asdict(self)
        out["true_params"], out["model_params"] = dict(self.true_params), dict(self.model_params)
        out["n_samples"] = self.n_samples
        return out

    def arms(self) -> tuple[Arm, Arm]:
        """``(true_arm, model_arm)``."""
        from twolink_pin.model.arm import Arm

        true_kw: dict[str, Any] = dict(self.true_params)
        model_kw: dict[str, Any] = dict(self.model_params)
        true = Arm.from_params(**true_kw) if true_kw else Arm.paper()
        model = Arm.from_params(**model_kw) if model_kw else Arm.paper()
        return true, model

    def make_reference(self) -> Reference:
        """The :class:`~twolink_pin.Reference` (``N + 1`` samples) from :data:`Q0`."""
        from twolink_pin.sim.references import quintic_reference, step_reference

        n = self.n_samples
        if self.reference == "step":
            return step_reference(STEP, q0=Q0, N=n, dt=self.dt)
        return quintic_reference(Q0, GOAL, N=n, dt=self.dt, duration=min(6.0, n * self.dt))

    def _feedback_matrix(self) -> np.ndarray:
        from twolink_pin.learning.ltv import feedback_matrix

        return feedback_matrix(self.kp, self.kd, 2) if self.feedback else np.zeros((2, 4))

    def linear_model(self, arm: Arm) -> ilc.LinearPlant:
        """``arm`` linearised at rest at :data:`Q0`, PD loop closed: an :class:`ilc.LinearPlant`
        from the feedforward to the joint-angle deviation."""
        import ilc

        a, b = arm.linearize(np.array(Q0), np.zeros(2))
        a_cl = a - b @ self._feedback_matrix()
        c = np.hstack([np.eye(2), np.zeros((2, 2))])
        return ilc.LinearPlant(a_cl, b, c, self.dt, self.n_samples)

    def check_feedback(self, arm: Arm, samples: int = 9) -> float:
        r"""Check that the sampled PD loop is stable on ``arm`` along the reference.

        The loop holds :math:`\tau_k = K_p (r_k - q_k) + K_d (\dot r_k - v_k)` over each sample,
        so it is a discrete controller: with :math:`(\Phi, \Gamma)` the RK4 one-sample map of
        the arm linearised at rest at a configuration :math:`q` (what the simulation integrates,
        :func:`~twolink_pin.learning.ltv.discretize_rk4`), the loop is locally stable iff

        .. math::
            \rho(\Phi - \Gamma K) < 1, \qquad K = [\mathrm{diag}(K_p)\; \mathrm{diag}(K_d)].

        It is checked at ``samples`` configurations of the reference. Roughly, the limit is
        :math:`K_d \Delta t` of the order of the smallest inertia of :math:`M(q)`: the paper's
        arm at ``dt`` 10 ms with the default ``kd`` is unstable. Local and at rest, so
        necessary rather than sufficient for the nonlinear arm, but a loop that fails it
        diverges or chatters. The linear plant closes its PD loop in continuous time (see
        :meth:`linear_model`), so there the check is :math:`\rho(A_d) < 1` of that plant.

        Args:
            arm: the arm the loop runs on (the true arm).
            samples: reference configurations checked, >= 1.

        Returns:
            The largest spectral radius found (0 without feedback).

        Raises:
            InputError: the loop is unstable (the message names ``dt`` and ``kd``, and the
                CLI flags ``--dt`` and ``--fb-kd``).
        """
        from twolink_pin.learning.ltv import discretize_rk4

        if not self.feedback:
            return 0.0
        k = self._feedback_matrix()
        if self.plant == "linear":
            worst = float(np.max(np.abs(np.linalg.eigvals(self.linear_model(arm).Ad))))
            if worst >= 1.0:
                raise InputError(
                    f"kp, kd: the PD loop of the linear plant is unstable (spectral radius "
                    f"{worst:.3g} >= 1); change the feedback gains (--fb-kp, --fb-kd)",
                    "kd",
                )
            return worst
        ref = self.make_reference().q
        configs = ref[np.linspace(0, len(ref) - 1, max(int(samples), 1)).astype(int)]
        worst, at = 0.0, configs[0]
        for q in configs:
            a, b = arm.linearize(q, np.zeros(len(q)))
            ad, bd = discretize_rk4(a[None], b[None], self.dt)
            rho = float(np.max(np.abs(np.linalg.eigvals(ad[0] - bd[0] @ k))))
            if rho > worst:
                worst, at = rho, q
        if worst >= 1.0:
            raise InputError(
                f"dt, kd: the sampled PD feedback (kp {self.kp}, kd {self.kd}) is unstable at "
                f"dt = {self.dt:g} s: its discrete closed loop linearised at q = "
                f"{np.round(at, 3).tolist()} has spectral radius {worst:.3g} >= 1; lower the "
                "derivative gain or the sample time (--fb-kd, --dt)",
                "dt",
            )
        return worst

    def inverse_dynamics(self, arm: Arm) -> np.ndarray:
        r"""Torques ``(N, 2)`` [N m] that make ``arm`` follow the reference exactly:
        :math:`\tau_j = M(r_j)\ddot r_j + C(r_j, \dot r_j)\dot r_j + G(r_j) + D \dot r_j`."""
        import pinocchio as pin

        ref = self.make_reference()
        data = arm.model.createData()
        n = self.n_samples
        tau = np.array([pin.rnea(arm.model, data, ref.q[j], ref.v[j], ref.a[j]) for j in range(n)])
        return tau + ref.v[:n] * arm.damping

    def build(self) -> tuple[ilc.Plant, np.ndarray, Arm]:
        """``(plant, reference (N, 2), model_arm)``: what :func:`ilc.run` needs, and the model."""
        from twolink_pin.learning.arm_plant import ArmPlant
        from twolink_pin.sim.records import PDFeedback

        true, model = self.arms()
        self.check_feedback(true)
        ref = self.make_reference()
        if self.plant == "linear":
            lp = self.linear_model(true)
            x_ref = np.hstack([ref.q - np.array(Q0), ref.v])[: self.n_samples]
            shifted = _ShiftedPlant(lp, x_ref @ self._feedback_matrix().T)
            return shifted, ref.outputs(0) - np.array(Q0), model
        feedback = PDFeedback(kp=self.kp, kd=self.kd) if self.feedback else None
        plant = ArmPlant(true, self.dt, self.n_samples, q0=Q0, feedback=feedback, reference=ref)
        return plant, plant.output_reference, model

    def run(self, callback: Callable[..., None] | None = None) -> ilc.ILCResult:
        """Build and run: the :class:`ilc.ILCResult` (``extra["plant"]`` holds the plant)."""
        import ilc

        plant, ref, model = self.build()
        law = self.law.build(self, model)
        u0 = self.inverse_dynamics(model) if self.u0 == "model" else None
        result = ilc.run(
            plant, ref, law, u0, max_trials=self.trials, tol=self.tol, stop="rms",
            callback=callback,
        )  # fmt: skip
        result.extra["plant"] = plant
        return result


class _ShiftedPlant:
    """An LTI closed loop whose reference enters as a fixed extra input: ``y = G (u + w)``."""

    def __init__(self, linear: ilc.LinearPlant, w: np.ndarray) -> None:
        self.linear, self.w = linear, w
        self.n_samples, self.n_inputs = linear.n_samples, linear.n_inputs
        self.n_outputs, self.dt = linear.n_outputs, linear.dt
        self.relative_degree = 1

    def initial_output(self) -> np.ndarray:
        return np.zeros(self.n_outputs)

    def simulate(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(self.linear.simulate(np.asarray(u) + self.w))
