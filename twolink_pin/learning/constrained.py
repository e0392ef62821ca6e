r"""Model-based ILC with torque limits: :class:`ConstrainedModelBasedILC`.

The law of :class:`~twolink_pin.learning.model_based.ModelBasedILC` (the model arm linearised
along the last trial, :func:`~twolink_pin.learning.model_based.trial_ltv`), with the step
solved by :func:`ilc.constrained_norm_optimal_step` on that trial's LTV model:

.. math::

    u_{k+1} = \arg\min_{u'} \lVert e_k - G_k (u' - u_k) \rVert_Q^2
        + \lVert u' - u_k \rVert_R^2
    \quad\text{s.t.}\quad u_{\min} \le u'_j \le u_{\max},\;
        \lvert u'_{j+1} - u'_j \rvert \le \Delta u_{\max},

a sparse QP over the horizon with the LTV states as variables (a banded KKT system, never the
:math:`N \times N` lifted :math:`G_k`), warm-started from the previous trial's solution.

**What the limits bound** (``limit_on``). By default (``"total"``) the limits bound the
*predicted total torque* :math:`\tau = u + K (x_{ref} - x)` the actuator must deliver, which is
what saturates: the QP's variable is the total torque on the model arm's *open-loop* LTV model
along the trial (the PD loop is sampled, so the torque held over a sample is the input of the
open-loop step), and the feedforward is recovered from the predicted state change
:math:`\delta x`:

.. math::

    u_{k+1} = u_k + \delta\tau + K \delta x

(on samples the actuator clipped in trial k: :math:`u_{k+1} = \tau_{k+1} + K (x_k + \delta x
- x_{ref})`, the feedforward that demands :math:`\tau_{k+1}`). The applied torque is then
within the limits up to the model's prediction error of the feedback share. With
``limit_on="feedforward"`` the limits bound the feedforward :math:`u` only (the QP on the
closed-loop LTV model, as :class:`ModelBasedILC` steps): the feedback may add to it, and the
actuator's limit clips the total. ``margin`` [N m] tightens the amplitude bounds either way.

Measured limitation: ``"total"`` needs the true arm's actuator to clip at the limit too
(``RolloutOptions(torque_limit=...)``). On an arm without that clip, the feedback share the
open-loop prediction misses is applied unclipped and the error grew trial over trial
(2 s quintic on the paper arm, 80 % limit: 5.6e-2 -> 2.4 rad in 10 trials); with the clip it
fell 0.45 -> 0.13 rad while the clipped law stayed at 0.56 rad.

With ``limit_on="feedforward"`` and no active limit the step equals the unconstrained
``ModelBasedILC`` step (measured 2.5e-11 N m apart): the staged solve of
:func:`ilc.constrained_norm_optimal_step` takes the unconstrained KKT solution when it is
feasible. ``"total"`` weighs :math:`R` on :math:`\delta\tau` instead of :math:`\delta u`, a
different regularisation of the same Gauss-Newton step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ilc.law import LearningLaw, Trial
from ilc.plant import Plant
from twolink_pin._validation import as_choice, as_weight
from twolink_pin.exceptions import InputError
from twolink_pin.learning.model_based import ModelBasedILC
from twolink_pin.model.arm_like import ArmLike

#: what the limits bound: the predicted applied torque, or the feedforward alone
LIMIT_ON = ("total", "feedforward")


def _limit(name: str, value: Any, *, nonnegative: bool = False) -> np.ndarray | None:
    """A limit as a float array (scalar or 1-D), checked: finite or +-inf, no NaN."""
    if value is None:
        return None
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(
            f"{name}: expected a number or one per joint, got {value!r}", name
        ) from None
    if arr.ndim > 1 or np.any(np.isnan(arr)) or (nonnegative and np.any(arr < 0)):
        what = "numbers >= 0" if nonnegative else "numbers"
        raise InputError(f"{name}: expected {what}, a scalar or one per joint, got {value!r}", name)
    return arr


def _check_joint_count(law: Any, nv: int) -> None:
    """Raise unless each of ``law``'s limits is a scalar or one per joint; ``u_max`` is checked
    first, since ``u_min`` may be ``-u_max`` (the error names the limit the caller gave)."""
    for name in ("u_max", "u_min", "du_max"):
        value = getattr(law, name)
        if value is not None and value.ndim == 1 and value.shape != (nv,):
            raise InputError(
                f"{name}: expected a scalar or ({nv},) (one per joint), got shape {value.shape}",
                name,
            )


class ConstrainedModelBasedILC(ModelBasedILC):
    r"""Model-based ILC whose feedforward respects amplitude and rate limits (a sparse QP).

    Args:
        model_arm: the arm used for learning (an :class:`~twolink_pin.Arm`).
        u_min: lower feedforward limit [N m], a scalar or one per joint; None: ``-u_max``.
        u_max: upper feedforward limit [N m], a scalar or one per joint; None: none.
        du_max: largest change of the feedforward between samples [N m per sample], >= 0;
            None: none (a torque-rate limit :math:`r` [N m/s] is ``du_max = r dt``).
        margin: amount [N m] >= 0 the amplitude limits are tightened by, for the feedback.
        q_weight: error weight :math:`Q` [1/rad^2].
        r_weight: input-change weight :math:`R` [1/(N m)^2]; ``None``: the scaled default
            (:func:`~twolink_pin.learning.model_based.default_r_weight`).
        limit_on: ``"total"`` (default: the predicted applied torque) or ``"feedforward"``.
        lag: an actuator lag the model assumes [s] (as :class:`ModelBasedILC`;
            ``limit_on="feedforward"`` only).
        delay: a command delay the model assumes [samples] (``"feedforward"`` only).
        warm_start: start each QP from the previous trial's solution (default True).

    Attributes:
        last_info: the :class:`ilc.StepInfo` of the last update (None before).
    """

    def __init__(
        self,
        model_arm: ArmLike,
        *,
        u_min: ArrayLike | None = None,
        u_max: ArrayLike | None = None,
        du_max: ArrayLike | None = None,
        margin: float = 0.0,
        limit_on: str = "total",
        q_weight: ArrayLike = 1.0,
        r_weight: ArrayLike | None = None,
        lag: ArrayLike | None = None,
        delay: int = 0,
        warm_start: bool = True,
    ) -> None:
        super().__init__(model_arm, q_weight=q_weight, r_weight=r_weight, lag=lag, delay=delay)
        self.limit_on = as_choice("limit_on", limit_on, LIMIT_ON)
        if self.limit_on == "total" and (lag is not None or delay != 0):
            raise InputError(
                "limit_on: 'total' takes no model lag or delay (the open-loop model is the rigid "
                "arm); use limit_on='feedforward' with lag= / delay=",
                "limit_on",
            )
        hi = _limit("u_max", u_max)
        lo = _limit("u_min", u_min)
        if lo is None and hi is not None:
            lo = -hi
        if not (isinstance(margin, (int, float)) and np.isfinite(margin) and margin >= 0):
            raise InputError(
                f"margin: expected a finite number >= 0 [N m], got {margin!r}", "margin"
            )
        if hi is not None and lo is not None:
            try:
                bad = bool(np.any(lo + margin > hi - margin))
            except ValueError:
                bad = False  # shapes are checked against the joints in setup
            if bad:
                raise InputError(
                    f"u_min, u_max: expected u_min + margin <= u_max - margin, got u_min {lo}, "
                    f"u_max {hi}, margin {margin}",
                    "u_max",
                )
        self.u_min, self.u_max = lo, hi
        self.du_max = _limit("du_max", du_max, nonnegative=True)
        self.margin = float(margin)
        self.use_warm_start = bool(warm_start)
        self.last_info: Any = None
        self._warm: Any = None

    def setup(self, plant: Plant, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind to an arm plant (as :class:`ModelBasedILC`); check the limits' joint count."""
        super().setup(plant, reference, mask)
        _check_joint_count(self, int(plant.n_inputs))
        feedback = getattr(plant, "feedback", None)
        if self.limit_on == "total" and feedback is not None and feedback.mode != "sampled":
            raise InputError(
                f"plant: limit_on='total' needs a sampled PD loop (PDFeedback(mode='sampled')), "
                f"got mode {feedback.mode!r}; use limit_on='feedforward'",
                "plant",
            )
        self._warm = None
        self.last_info = None

    def bounds(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """``(u_min + margin, u_max - margin)`` as used by the QP (None where unbounded)."""
        lo = None if self.u_min is None else self.u_min + self.margin
        hi = None if self.u_max is None else self.u_max - self.margin
        return lo, hi

    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """The QP's next feedforward on the model along ``trial``, within the limits.

        The first update projects its input ``u`` onto the limits first (a first input outside
        them, e.g. the model's inverse dynamics, is clipped before the step).

        Raises:
            ilc.QPSolveError: the QP solver failed.
        """

        self._require_setup()
        if self.limit_on == "total":
            return self._total_update(np.asarray(u, dtype=float), np.asarray(e, dtype=float), trial)
        ltv = self.linearize(u, trial)
        self.last_model = ltv
        lo, hi = self.bounds()
        uu = np.asarray(u, dtype=float)
        if trial.index == 0 and (lo is not None or hi is not None):
            uu = np.clip(uu, -np.inf if lo is None else lo, np.inf if hi is None else hi)
        return self._step(ltv, np.asarray(e, dtype=float), uu)

    def _step(self, ltv: Any, e: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The constrained step on ``ltv`` (masked cost) from ``u``; keeps the warm start."""
        import ilc

        lo, hi = self.bounds()
        mask = np.ones((ltv.n_samples, ltv.ny), dtype=bool) if self.mask is None else self.mask
        q = as_weight("q_weight", self.q_weight, ltv.ny, definite=False)
        r = as_weight("r_weight", self._r(), ltv.nu, definite=True)
        u_next, info = ilc.constrained_norm_optimal_step(
            ltv.A, ltv.B, mask[:, :, None] * ltv.C, e * mask, u, q, r, u_min=lo,
            u_max=hi, du_max=self.du_max, warm_start=self._warm if self.use_warm_start else None,
        )  # fmt: skip
        self._warm, self.last_info = info.warm_start, info
        return np.asarray(u_next, dtype=float)

    def _total_update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """The step with the total torque as the QP's variable (``limit_on="total"``)."""
        from ilc.limits import input_limits
        from twolink_pin.learning.ltv import feedback_matrix, linearize_trial

        plant: Any = trial.plant
        result = plant.last_result
        n, nv = int(plant.n_samples), int(self.model_arm.model.nv)
        qm, vm, tau = result.q_meas[:n], result.v_meas[:n], result.tau[:n]
        options = getattr(plant, "options", None)
        ltv = linearize_trial(
            self.model_arm, qm, vm, tau, float(plant.dt), feedback=None,
            substeps=int(getattr(options, "substeps", 1)),
        )  # fmt: skip
        self.last_model = ltv
        lo, hi = self.bounds()
        start = input_limits(lo, hi, self.du_max, nv).project(tau)  # a feasible point
        tau_next = self._step(ltv, e, start)
        dtau = tau_next - tau
        dx = np.zeros((n, ltv.nx))  # the open-loop model's predicted state change
        for j in range(n - 1):
            dx[j + 1] = ltv.A[j] @ dx[j] + ltv.B[j] @ dtau[j]
        feedback = getattr(plant, "feedback", None)
        if feedback is None:
            return tau_next
        kp, kd = feedback.gains(nv)
        k = feedback_matrix(kp, kd, nv)
        ref = plant.reference
        x_err = np.hstack([qm - ref.q[:n], vm - ref.v[:n]])  # x_k - x_ref
        u_next = u + dtau + dx[:, : 2 * nv] @ k.T
        limit = getattr(options, "torque_limit", None)
        if limit is not None:  # where the actuator clipped: the feedforward that demands tau
            command = tau if result.tau_cmd is None else result.tau_cmd[:n]
            peak = np.broadcast_to(np.asarray(limit.peak, dtype=float), (nv,))
            clipped = np.abs(command) >= peak * (1.0 - 1e-12)
            demand = tau_next + (x_err + dx[:, : 2 * nv]) @ k.T
            u_next = np.where(clipped, demand, u_next)
        return u_next

    def __repr__(self) -> str:
        return (
            f"ConstrainedModelBasedILC(u_min={self.u_min}, u_max={self.u_max}, "
            f"du_max={self.du_max}, margin={self.margin:g})"
        )


class ClippedILC(LearningLaw):
    """Any law with its next input merely clipped to the limits (the baseline of the QP law).

    ``u_{k+1} = project(law(u_k, e_k))``: amplitude clip, then one forward pass of the rate
    limit (:meth:`ilc.limits.InputLimits.project`); the inner law does not know the limits.

    Args:
        law: the inner :class:`ilc.LearningLaw`.
        u_min, u_max, du_max: as :class:`ConstrainedModelBasedILC` (``u_min`` None: ``-u_max``).
    """

    def __init__(
        self,
        law: LearningLaw,
        *,
        u_min: ArrayLike | None = None,
        u_max: ArrayLike | None = None,
        du_max: ArrayLike | None = None,
    ) -> None:
        if not isinstance(law, LearningLaw):
            raise InputError(f"law: expected an ilc.LearningLaw, got {type(law).__name__}", "law")
        hi = _limit("u_max", u_max)
        lo = _limit("u_min", u_min)
        self.law = law
        self.u_min = -hi if lo is None and hi is not None else lo
        self.u_max = hi
        self.du_max = _limit("du_max", du_max, nonnegative=True)
        self.input_identity = law.input_identity

    def setup(self, plant: Plant, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind the inner law; check the limits against the inputs."""
        from ilc.limits import input_limits

        super().setup(plant, reference, mask)
        self.law.setup(plant, reference, self.mask)
        _check_joint_count(self, int(plant.n_inputs))
        try:
            self.limits = input_limits(self.u_min, self.u_max, self.du_max, int(plant.n_inputs))
        except ValueError as exc:  # ilc's message starts with the limit's name
            raise InputError(str(exc), getattr(exc, "argument", None) or "u_max") from None

    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """The inner law's next input, projected onto the limits."""
        self._require_setup()
        return self.limits.project(np.asarray(self.law.update(u, e, trial), dtype=float))
