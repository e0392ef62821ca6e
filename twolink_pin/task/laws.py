r"""Task-space ILC laws: the tool position is the output learnt on.

:class:`TaskSpaceILC` (``--law model-based-task``) is the model-based law
(:class:`~twolink_pin.learning.model_based.ModelBasedILC`) with the tool sensor's readings as
the error: after each trial it linearises the model arm along the trial (with the elastic
joints it assumes, :func:`~twolink_pin.learning.ltv_elastic.elastic_ltv`, or rigid), turns the
output into the tool position through the link side's frame Jacobian
(:func:`~twolink_pin.learning.ltv_elastic.tool_output`) and takes the norm-optimal step on the
tool error. It sees only what a real cell measures: the motor encoders (``q_meas``, the
linearisation point, with the link side estimated as :math:`\hat q = \theta - K^{-1}\tau`, the
static deflection of the torque applied) and the sensor. A sensor slower than the ILC rate or
with a latency is honoured: only fresh readings count, shifted by the latency.

:class:`InverseJacobianILC` is the simple, industrial baseline: an outer loop corrects the
joint reference from the tool error, :math:`\delta r_{k+1} = \delta r_k + \gamma
Q(\hat J^{+} e_k)` (``Q`` a zero-phase low-pass), and the inner PD loop turns the corrected
reference into torque: the feedforward gains :math:`K_p \delta r + K_d \dot{\delta r}` on top of
the inner joint-space law's input (``inner``, by default none).
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from ilc.law import LearningLaw, Trial
from ilc.plant import Plant
from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError
from twolink_pin.learning.ltv import feedback_matrix, linearize_trial
from twolink_pin.learning.ltv_elastic import elastic_ltv, frame_jacobians, tool_output
from twolink_pin.learning.model_based import ltv_norm_optimal_step
from twolink_pin.sim.effects import JointElasticity, per_joint
from twolink_pin.sim.records import FeedbackMode
from twolink_pin.task.ik import frame_id


def _check_plant(plant: Any, law: str) -> None:
    if not hasattr(plant, "last_result") or int(plant.n_outputs) != 3:
        raise InputError(
            f"plant: the {law} law needs a tool plant (3 outputs, the tool position, and its "
            f"last rollout), got {type(plant).__name__} with {plant.n_outputs} outputs",
            "plant",
        )


class TaskSpaceILC(LearningLaw):
    """Norm-optimal ILC on the tool error (the module's model-based task-space law).

    Args:
        model_arm: the arm learnt with (an :class:`~twolink_pin.Arm`).
        frame: the tool frame the sensor measures.
        elasticity: the elastic joints the model assumes, or ``None`` (rigid model).
        q_weight: error weight [1/m^2]; r_weight: input-change weight [1/(N m)^2].
        step: factor on the step, in ``(0, 1]``.
    """

    def __init__(
        self,
        model_arm: Any,
        frame: str,
        *,
        elasticity: JointElasticity | None = None,
        q_weight: ArrayLike = 1.0,
        r_weight: ArrayLike = 1e-9,
        step: float = 1.0,
    ) -> None:
        frame_id(model_arm.model, frame)
        if elasticity is not None and not isinstance(elasticity, JointElasticity):
            raise InputError(f"elasticity: expected a JointElasticity or None, got "
                             f"{type(elasticity).__name__}", "elasticity")  # fmt: skip
        if not (isinstance(step, (int, float)) and 0.0 < float(step) <= 1.0):
            raise InputError(f"step: expected a number in (0, 1], got {step!r}", "step")
        self.model_arm, self.frame, self.elasticity = model_arm, frame, elasticity
        self.q_weight, self.r_weight, self.step = q_weight, r_weight, float(step)

    def setup(self, plant: Plant, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind to a tool plant (:class:`~twolink_pin.task.sensor.ToolPlant`)."""
        _check_plant(plant, "model-based-task")
        super().setup(plant, reference, mask)

    def _linear_point(self, result: Any, n: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Where to linearise: the encoders, the link estimated from the static deflection."""
        q, v, tau = result.q_meas[:n], result.v_meas[:n], result.tau[:n]
        if self.elasticity is not None:
            nv = q.shape[1]
            q = q - tau / per_joint("elasticity.stiffness", self.elasticity.stiffness, nv)
        return q, v, tau

    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """``u + step * du``, ``du`` the norm-optimal step on the tool error."""
        self._require_setup()
        plant = cast(Any, trial.plant)
        n = self.n_samples
        q, v, tau = self._linear_point(plant.last_result, n)
        model = self.model_arm.model
        nv = int(model.nv)
        feedback = plant.feedback
        k_fb: FloatArray | None = None
        mode: FeedbackMode = "sampled"
        if feedback is not None:
            kp, kd = feedback.gains(nv)
            k_fb, mode = feedback_matrix(kp, kd, nv), feedback.mode
        substeps = int(getattr(plant.options, "substeps", 1))
        if self.elasticity is not None:
            ltv = elastic_ltv(self.model_arm, q, v, tau, self.dt, self.elasticity,
                              feedback=k_fb, feedback_mode=mode, substeps=substeps)  # fmt: skip
        else:
            ltv = linearize_trial(self.model_arm, q, v, tau, self.dt, feedback=k_fb,
                                  feedback_mode=mode, substeps=substeps)  # fmt: skip
        task = tool_output(ltv, frame_jacobians(model, self.frame, q))
        err, mask = _sensor_error(plant, np.asarray(e, dtype=float), self.mask)
        du = ltv_norm_optimal_step(task, err, self.q_weight, self.r_weight, mask=mask)
        return np.asarray(u, dtype=float) + self.step * du


def _sensor_error(plant: Any, e: FloatArray, mask: Any) -> tuple[FloatArray, Any]:
    """The error as the model's output sees it: shifted back by the sensor's latency, only
    fresh readings counted."""
    sensor = getattr(plant, "sensor", None)
    n = e.shape[0]
    keep = np.ones((n, 3), dtype=bool) if mask is None else np.array(mask, dtype=bool)
    if sensor is None:
        return e, keep
    lag = sensor.grid(plant.dt)[1]
    fresh = sensor.fresh(n, plant.dt)
    err = np.zeros_like(e)
    use = np.zeros((n, 3), dtype=bool)
    err[: n - lag] = e[lag:]
    use[: n - lag] = keep[lag:] & fresh[lag:, None]
    return err, use


class InverseJacobianILC(LearningLaw):
    """The nested joint / inverse-Jacobian baseline (the module's outer loop on the PD loop).

    Args:
        model_arm: the arm whose Jacobian maps the tool error to joints.
        frame: the tool frame.
        gain: :math:`\\gamma`, in ``(0, 2)``.
        cutoff: the Q-filter's cut-off [Hz] (zero-phase Butterworth), > 0.
        damping: :math:`\\lambda` of the damped pseudo-inverse [m].
    """

    def __init__(
        self, model_arm: Any, frame: str, *, gain: float = 0.8, cutoff: float = 10.0,
        damping: float = 1e-3,
    ) -> None:  # fmt: skip
        frame_id(model_arm.model, frame)
        if not (isinstance(gain, (int, float)) and 0.0 < gain < 2.0):
            raise InputError(f"gain: expected a number in (0, 2), got {gain!r}", "gain")
        if not (isinstance(cutoff, (int, float)) and cutoff > 0):
            raise InputError(f"cutoff: expected a number > 0 [Hz], got {cutoff!r}", "cutoff")
        self.model_arm, self.frame = model_arm, frame
        self.gain, self.cutoff, self.damping = float(gain), float(cutoff), float(damping)
        self.correction: FloatArray | None = None  # the joint reference's correction [rad]

    def setup(self, plant: Plant, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind to a tool plant; the correction starts at zero."""
        _check_plant(plant, "inverse-Jacobian")
        super().setup(plant, reference, mask)
        self.correction = np.zeros((self.n_samples, self.n_inputs))

    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """The input with the corrected reference's PD torque added."""
        from scipy.signal import butter, sosfiltfilt

        self._require_setup()
        assert self.correction is not None
        plant = cast(Any, trial.plant)
        result = plant.last_result
        n, nv = self.n_samples, self.n_inputs
        jac = frame_jacobians(self.model_arm.model, self.frame, result.q_meas[:n])
        jt = np.transpose(jac, (0, 2, 1))
        gram = jac @ jt + self.damping**2 * np.eye(3)
        err, _ = _sensor_error(plant, np.nan_to_num(np.asarray(e, dtype=float)), None)
        dq = (jt @ np.linalg.solve(gram, err[:, :, None]))[:, :, 0]
        nyquist = 0.5 / self.dt
        if self.cutoff < nyquist:
            sos = butter(2, self.cutoff / nyquist, output="sos")
            dq = sosfiltfilt(sos, dq, axis=0)
        previous = self.correction.copy()
        self.correction = previous + self.gain * dq
        change = self.correction - previous
        kp, kd = (np.ones(nv), np.zeros(nv)) if plant.feedback is None else plant.feedback.gains(nv)
        rate = np.gradient(change, self.dt, axis=0)
        return np.asarray(u, dtype=float) + change * kp + rate * kd
