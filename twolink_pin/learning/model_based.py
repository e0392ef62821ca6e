r"""Model-based nonlinear ILC: linearise the *model* arm along the last trial, take a norm-optimal
step.

After trial :math:`k` with error :math:`e_k` the true arm's measured trajectory
:math:`(q_t, v_t, \tau_t)` is used to linearise a **separate model arm** (e.g.
:meth:`Arm.paper() <twolink_pin.Arm.paper>` while the plant has other masses and a payload):
the closed-loop LTV model :math:`G_k` of :func:`twolink_pin.learning.ltv.linearize_trial` maps
a change of the feedforward to a change of the joint angles. The next input is the norm-optimal step
(Amann et al., 1996) on that model:

.. math::

    u_{k+1} = u_k + \arg\min_{\delta u}\;
        \lVert e_k - G_k \delta u \rVert_Q^2 + \lVert \delta u \rVert_R^2
      = u_k + (G_k^\top Q G_k + R)^{-1} G_k^\top Q e_k,

a damped Gauss-Newton step on the tracking error, solved by :func:`ilc.norm_optimal_step`, whose
``method=`` picks the back end: ``"auto"`` (default) and ``"numba"`` the compiled backward Riccati
recursion (:math:`O(N)` time and memory, any horizon), ``"riccati"`` the same recursion in NumPy,
``"lifted"`` the closed form with :math:`G_k` formed (:math:`O(N^2)` memory, for short horizons
and tests). All give the same step to rounding. :func:`ltv_norm_optimal_step` is that step on an
:class:`~twolink_pin.learning.ltv.LTVModel`, with this package's weights and errors.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilc.exceptions import NonFiniteError
from ilc.law import LearningLaw, Trial
from ilc.optimal_step import LIFTED_MAX_SAMPLES, STEP_METHODS, StepMethod, norm_optimal_step
from ilc.plant import Plant
from twolink_pin._validation import as_choice, as_weight
from twolink_pin.exceptions import InputError
from twolink_pin.learning.adaptive import AdaptiveModel
from twolink_pin.learning.adaptive_step import predicted_update
from twolink_pin.learning.ltv import LTVModel, feedback_matrix, linearize_trial
from twolink_pin.model.arm_like import ArmLike, arm_parts
from twolink_pin.sim.records import FeedbackMode

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.learning.arm_plant import ArmPlant

FloatArray = NDArray[np.float64]
#: Input-change weight of the model-based law on the paper's arm [1/(N m)^2] ...
R_WEIGHT = 1e-8
#: ... whose mean diagonal inertia at the start, ``M(q0)`` of ``Arm.paper()``, is this [kg m^2].
R_INERTIA = 0.135


def default_r_weight(model_arm: ArmLike, q_start: ArrayLike) -> float:
    r"""The model-based law's default input-change weight [1/(N m)^2] on ``model_arm``.

    .. math::
        R = R_0 \left(\frac{\bar m_0}{\bar m}\right)^2, \qquad
        \bar m = \tfrac{1}{n} \operatorname{tr} M(q_s),

    with :math:`R_0` = :data:`R_WEIGHT` at :math:`\bar m_0` = :data:`R_INERTIA` (the paper's arm):
    the step trades :math:`\lVert e \rVert^2` [rad^2] against :math:`R \lVert \delta u
    \rVert^2`, and the angle a torque change moves scales as :math:`1/M`, so a weight fixed in
    [1/(N m)^2] that suits the paper's light arm is some :math:`10^4` times too stiff for a UR5
    (which then stalls near the ends of the horizon, see ``docs/nonlinear-ilc.md``). This is
    the default of :class:`ModelBasedILC` however it is built (directly or by name through
    :class:`~twolink_pin.experiments.law_spec.LawSpec`).
    """
    mass_matrix = getattr(model_arm, "mass_matrix", None)
    if callable(mass_matrix):
        m = np.asarray(mass_matrix(q_start), dtype=float)
    else:
        import pinocchio as pin

        model, _ = arm_parts(model_arm, "model_arm")
        m = np.asarray(pin.crba(model, model.createData(), np.asarray(q_start, dtype=float)))
    mean = float(np.trace(m)) / m.shape[0]
    return R_WEIGHT * (R_INERTIA / mean) ** 2


def ltv_norm_optimal_step(
    ltv: LTVModel,
    e: ArrayLike,
    q_weight: ArrayLike = 1.0,
    r_weight: ArrayLike = 1e-8,
    *,
    mask: ArrayLike | None = None,
    method: StepMethod = "auto",
) -> FloatArray:
    r"""The input change :math:`\delta u = (G^\top Q G + R)^{-1} G^\top Q e` on an LTV model.

    Args:
        ltv: the LTV model of the last trial (input change -> output change).
        e: error of the last trial ``r - y``, shape ``(N, ny)`` [rad].
        q_weight: error weight :math:`Q` [1/rad^2]: scalar, ``(ny,)`` or ``(ny, ny)``, PSD.
        r_weight: input-change weight :math:`R` [1/(N m)^2]: scalar, ``(nu,)`` or
            ``(nu, nu)``, positive definite.
        mask: ``(N, ny)`` bool, the output samples counted in the cost (default all); samples no
            input can influence should be left out.
        method: the back end of :func:`ilc.norm_optimal_step`: ``"auto"`` (default, compiled),
            ``"numba"``, ``"riccati"`` (NumPy) or ``"lifted"`` (O(N^2) memory, N <= 2000).

    Returns:
        :math:`\delta u`, shape ``(N, nu)`` [N m]; NaN where the step overflows (``ilc.run``
        then reports the run as diverged).

    Raises:
        InputError: bad shapes, weights that are not PSD / PD, or an unknown method.
    """
    n, ny, nu = ltv.n_samples, ltv.ny, ltv.nu
    e = np.asarray(e, dtype=float)
    if e.shape != (n, ny) or not np.all(np.isfinite(e)):
        raise InputError(f"e: expected finite values of shape ({n}, {ny}), got {e.shape}", "e")
    q = as_weight("q_weight", q_weight, ny, definite=False)
    r = as_weight("r_weight", r_weight, nu, definite=True)
    m = np.ones((n, ny), dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if m.shape != (n, ny):
        raise InputError(f"mask: expected shape ({n}, {ny}), got {m.shape}", "mask")
    as_choice("method", method, STEP_METHODS)
    if method == "lifted" and n > LIFTED_MAX_SAMPLES:
        raise InputError(
            f"method: 'lifted' forms a ({n * ny}, {n * nu}) matrix; expected N <= "
            f"{LIFTED_MAX_SAMPLES}, got N = {n} (use method='auto')",
            "method",
        )
    try:
        return norm_optimal_step(ltv.A, ltv.B, ltv.C, q, r, e, mask=m, method=method)
    except NonFiniteError:  # the model or error overflowed: the law's update diverges
        return np.full((n, nu), np.nan)


class ModelBasedILC(LearningLaw):
    r"""Norm-optimal ILC on the model arm's LTV linearisation along the last trial.

    The plant must expose the last trial's full trajectory the way
    :class:`twolink_pin.ArmPlant` does (see :func:`trial_trajectory`).

    Args:
        model_arm: the arm used for learning (an :class:`~twolink_pin.Arm`; need not be the
            plant's arm).
        q_weight: error weight :math:`Q` [1/rad^2] (scalar, ``(ny,)`` or ``(ny, ny)``).
        r_weight: input-change weight :math:`R` [1/(N m)^2] (scalar, ``(nu,)`` or ``(nu, nu)``);
            smaller is faster and less robust to model error. ``None`` (the default):
            :func:`default_r_weight` of the model arm at the plant's start, set in
            :meth:`setup` (the weight scaled with the arm's inertia).
        method: the step's back end (:func:`ilc.norm_optimal_step`): ``"auto"`` (default, the
            compiled Riccati recursion), ``"numba"``, ``"riccati"`` (NumPy) or ``"lifted"``
            (short horizons).
        step: factor on the norm-optimal step, in ``(0, 1]`` [-].
        lag: an actuator lag the model assumes, time constants [s] (scalar or ``(nv,)``), or
            ``None`` (the default: the rigid model arm alone); see
            :mod:`~twolink_pin.learning.ltv_actuator`.
        delay: a transport delay of the command the model assumes [samples], >= 0.
        adapt: unknown parameters of the model arm to re-identify after every trial from the
            trials so far (:func:`twolink_pin.identify`'s vocabulary: ``"payload@tool0"``,
            ``"links"``, ``"friction"``, ...); the step then linearises the identified arm
            (:class:`~twolink_pin.learning.adaptive.AdaptiveModel`, kept in :attr:`adaptive`;
            its estimates per trial in :attr:`estimates`), on its predicted error by default
            (:mod:`~twolink_pin.learning.adaptive_step`). ``None``: a fixed model.
        adapt_options: options of the identification (``prior_weight``, ``cutoff``,
            ``decimation``, ``threshold``, ``formulation``) and of the adaptive step
            (``error``, ``iterations``, ``residual_cutoff``): see
            :class:`~twolink_pin.learning.adaptive.AdaptiveModel`.
    """

    def __init__(
        self,
        model_arm: ArmLike,
        *,
        q_weight: ArrayLike = 1.0,
        r_weight: ArrayLike | None = None,
        method: StepMethod = "auto",
        step: float = 1.0,
        lag: ArrayLike | None = None,
        delay: int = 0,
        adapt: str | Sequence[str] | None = None,
        adapt_options: Mapping[str, Any] | None = None,
    ) -> None:
        from twolink_pin.learning.ltv_actuator import check_delay, lag_constants

        if not hasattr(model_arm, "model"):
            raise InputError(
                f"model_arm: expected an Arm (with a .model), got {type(model_arm).__name__}",
                "model_arm",
            )
        as_choice("method", method, STEP_METHODS)
        if not (isinstance(step, (int, float)) and 0.0 < float(step) <= 1.0):
            raise InputError(f"step: expected a number in (0, 1], got {step!r}", "step")
        as_weight("q_weight", q_weight, definite=False)
        if r_weight is not None:
            as_weight("r_weight", r_weight, definite=True)
        self.model_arm = model_arm
        self.q_weight = q_weight
        #: the input-change weight in use (``None`` until :meth:`setup` sets the default)
        self.r_weight: ArrayLike | None = r_weight
        self._r_given = r_weight
        self.method: StepMethod = method
        self.step = float(step)
        lag_constants(lag, int(model_arm.model.nv))
        self.lag = lag
        self.delay = check_delay(delay)
        self.last_model: LTVModel | None = None
        self.adaptive: AdaptiveModel | None = None
        if adapt is not None:
            self.adaptive = AdaptiveModel(model_arm, adapt, adapt_options)

    @property
    def estimates(self) -> list[dict[str, Any]]:
        """The adaptive law's estimates, one dict per trial learnt from (empty when fixed)."""
        return [] if self.adaptive is None else self.adaptive.estimates

    def setup(self, plant: Plant, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind to an arm plant; checks that it records its trajectories."""
        super().setup(plant, reference, mask)
        if not hasattr(plant, "last_result"):
            raise InputError(
                f"plant: the model-based law needs an arm plant that records its last trial "
                f"(.last_result), got {type(plant).__name__}",
                "plant",
            )
        offset = getattr(plant, "offset", 0)
        if offset != 0:
            raise InputError(
                f"plant: the model-based law needs outputs y_j = q(t_j) (offset 0), got offset "
                f"{offset}",
                "plant",
            )
        if int(plant.n_inputs) != int(self.model_arm.model.nv):
            raise InputError(
                f"model_arm: expected {plant.n_inputs} joints (the plant's inputs), got "
                f"{self.model_arm.model.nv}",
                "model_arm",
            )
        if self._r_given is None:
            start = getattr(plant, "q0", None)
            start = np.asarray(reference)[0] if start is None else start
            self.r_weight = default_r_weight(self.model_arm, start)
        if self.adaptive is not None:
            self.adaptive.setup(self.n_samples, self.dt)

    def _r(self) -> ArrayLike:
        """The input-change weight in use (set by :meth:`setup`)."""
        if self.r_weight is None:  # pragma: no cover - setup sets it before any update
            raise InputError("r_weight: the law is not set up yet", "r_weight")
        return self.r_weight

    def linearize(self, u: np.ndarray, trial: Trial) -> LTVModel:
        """The model arm's (adaptive: the identified arm's) closed-loop LTV model along the
        trial just run."""
        arm = self.model_arm if self.adaptive is None else self.adaptive.arm
        plant = cast("ArmPlant", trial.plant)  # checked in setup
        return trial_ltv(arm, plant, lag=self.lag, delay=self.delay)

    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """``u + step * du``, ``du`` the norm-optimal step on the model along ``trial``."""
        self._require_setup()
        if self.adaptive is not None:
            self.adaptive.observe(trial.plant, trial.index + 1, u)
            if self.adaptive.predicts:
                linearize = functools.partial(trial_ltv, lag=self.lag, delay=self.delay)
                u_next = predicted_update(
                    self, np.asarray(u, dtype=float), trial, linearize, ltv_norm_optimal_step
                )
                if u_next is not None:
                    return u_next
        ltv = self.linearize(u, trial)
        self.last_model = ltv
        du = ltv_norm_optimal_step(
            ltv, e, self.q_weight, self._r(), mask=self.mask, method=self.method
        )
        return np.asarray(u, dtype=float) + self.step * du


def trial_ltv(
    model_arm: ArmLike, plant: ArmPlant, *, lag: ArrayLike | None = None, delay: int = 0
) -> LTVModel:
    r"""The model arm's closed-loop LTV model along the last trial the arm plant ran.

    The linearisation point of sample :math:`t` is the *measured* state of the true arm and the
    torque it was given (``plant.last_result``: ``q_meas``, ``v_meas``, ``tau``); the feedback, its
    mode, the torque limits (clipped samples get no input effect) and the RK4 sub-steps are the
    plant's, so the model is what the simulation does to a change of the feedforward.

    Args:
        model_arm: the arm used for learning.
        plant: an :class:`~twolink_pin.ArmPlant` that has run at least one trial.
        lag: an actuator lag the model assumes [s] (:func:`~twolink_pin.learning.ltv.
            linearize_trial`); the plant's own effects are the true arm's and not read.
        delay: a command delay the model assumes [samples].

    Returns:
        The :class:`~twolink_pin.learning.ltv.LTVModel` over the plant's horizon.

    Raises:
        InputError: the plant has not run a trial yet.
    """
    result = getattr(plant, "last_result", None)
    if result is None:
        raise InputError("plant: no trial recorded yet (last_result is None)", "plant")
    if getattr(plant, "offset", 0) != 0:
        raise InputError(
            f"plant: the model-based law needs outputs y_j = q(t_j) (offset 0), got offset "
            f"{plant.offset}",
            "plant",
        )
    n, nv = int(plant.n_samples), int(model_arm.model.nv)
    q, v, tau = result.q_meas[:n], result.v_meas[:n], result.tau[:n]
    feedback = getattr(plant, "feedback", None)
    k_fb: FloatArray | None = None
    mode: FeedbackMode = "continuous"
    if feedback is not None:
        kp, kd = feedback.gains(nv)
        k_fb, mode = feedback_matrix(kp, kd, nv), feedback.mode
    saturated = None
    options = getattr(plant, "options", None)
    limit = getattr(options, "torque_limit", None)
    if limit is not None:
        lim = np.broadcast_to(np.asarray(limit.peak, dtype=float), (nv,))
        command = tau if result.tau_cmd is None else result.tau_cmd[:n]  # before delay / lag
        saturated = np.abs(command) >= lim * (1.0 - 1e-12)
    return linearize_trial(
        model_arm, q, v, tau, float(plant.dt), feedback=k_fb, feedback_mode=mode,
        saturated=saturated, substeps=int(getattr(options, "substeps", 1)), lag=lag, delay=delay,
    )  # fmt: skip
