r"""The real robot as :mod:`ilc` sees it between two trials: :class:`RecordedPlant`.

A learning law is written against an :class:`ilc.Plant` and, for the model-based law, the
plant's last trial (:attr:`twolink_pin.ArmPlant.last_result`: the measured ``q_meas``,
``v_meas`` and the applied ``tau`` it linearises the model arm along). In a session the robot
runs the trial, so this plant never simulates: it holds the grid, the PD loop and the last
*recorded* trial, put there by :meth:`RecordedPlant.load`, and :func:`ilc.run`'s contract is
kept: ``law.setup(plant, reference)`` once, ``law.update(u, e, trial)`` after each trial.

When the log has no applied torque it is rebuilt from the feedforward and the PD loop on the
measured state (:func:`rebuild_torque`):

.. math::
    \tau_k = \mathrm{sat}\big(u_k + K_p (r_k - \tilde q_k) + K_d (\dot r_k - \tilde v_k)\big),

what the sampled loop applies over sample ``k`` (in continuous mode, at the sample's start:
what :class:`~twolink_pin.SimResult` records as ``tau``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from twolink_pin.exceptions import InputError
from twolink_pin.sim.options import RolloutOptions, as_options

FloatArray = NDArray[np.float64]

__all__ = ["RecordedPlant", "RecordedTrajectory", "rebuild_torque"]


@dataclass(frozen=True, eq=False)
class RecordedTrajectory:
    """One recorded trial on the ILC grid, in the shape a model-based law reads.

    Attributes:
        q_meas: measured joint angles [rad], ``(N, n)``.
        v_meas: measured joint velocities [rad/s], ``(N, n)``.
        tau: applied joint torques [N m], ``(N, n)`` (logged, or rebuilt).
    """

    q_meas: FloatArray
    v_meas: FloatArray
    tau: FloatArray


def rebuild_torque(
    u: FloatArray,
    q: FloatArray,
    v: FloatArray,
    q_ref: FloatArray,
    v_ref: FloatArray,
    feedback: Any = None,
    torque_limit: Any = None,
) -> FloatArray:
    """The torque applied over each sample: feedforward plus the PD loop on the measured state.

    Args:
        u: feedforward [N m], ``(N, n)``.
        q: measured angles [rad], ``(N, n)``.
        v: measured velocities [rad/s], ``(N, n)``.
        q_ref: the PD loop's reference angles [rad], ``(N, n)``.
        v_ref: its reference velocities [rad/s], ``(N, n)``.
        feedback: a :class:`~twolink_pin.PDFeedback`, or ``None`` (open loop: ``tau = u``).
        torque_limit: a :class:`~twolink_pin.sim.options.TorqueLimit`, or ``None``.

    Returns:
        ``tau`` [N m], ``(N, n)``.
    """
    tau = np.array(u, dtype=np.float64)
    if feedback is not None:
        kp, kd = feedback.gains(tau.shape[1])
        tau = tau + kp * (q_ref - q) + kd * (v_ref - v)
    if torque_limit is not None:
        lo, hi = torque_limit.bounds(tau.shape[1])
        tau = np.clip(tau, lo, hi)
    return tau


class RecordedPlant:
    """An :class:`ilc.Plant` whose trials are run elsewhere and recorded (see the module doc).

    Args:
        n_samples: samples per trial ``N``.
        n_joints: joints ``n`` (inputs and outputs).
        dt: ILC sample time [s].
        q0: the initial joint angles every trial starts from [rad], ``(n,)``.
        feedback: the robot's PD loop (a :class:`~twolink_pin.PDFeedback`), or ``None``.
        options: a :class:`~twolink_pin.sim.options.RolloutOptions`: its torque limit (clipped
            samples get no input effect in the model's linearisation) and RK4 sub-steps.
        reference: the PD loop's :class:`~twolink_pin.sim.references.Reference` (``N + 1``
            samples), for a law that simulates the loop on its model (the adaptive law's
            twin, :mod:`twolink_pin.learning.adaptive_step`); ``None`` if not known.

    Attributes:
        last_result: the last recorded trial (a :class:`RecordedTrajectory`), ``None`` before.
        offset: 0: output ``j`` is the angle at ``t_j`` (as :class:`~twolink_pin.ArmPlant`).
    """

    offset = 0
    relative_degree = 1

    def __init__(
        self,
        n_samples: int,
        n_joints: int,
        dt: float,
        q0: FloatArray,
        feedback: Any = None,
        options: RolloutOptions | None = None,
        reference: Any = None,
    ) -> None:
        self.n_samples, self.n_inputs, self.n_outputs = int(n_samples), int(n_joints), int(n_joints)
        self.dt = float(dt)
        self.q0 = np.array(q0, dtype=np.float64)
        self.feedback = feedback
        self.options = as_options(options)
        self.reference = reference
        self.last_result: RecordedTrajectory | None = None

    @property
    def initial_output(self) -> Callable[[], FloatArray]:
        """A function giving the fixed ``y_0 = q0``."""
        q0 = self.q0
        return lambda: q0.copy()

    def load(self, q: FloatArray, v: FloatArray, tau: FloatArray) -> None:
        """Make ``(q, v, tau)`` (each ``(N, n)``) the last trial, as a rollout would."""
        shape = (self.n_samples, self.n_inputs)
        for name, arr in (("q", q), ("v", v), ("tau", tau)):
            if np.shape(arr) != shape:
                raise InputError(f"{name}: expected shape {shape}, got {np.shape(arr)}", name)
        self.last_result = RecordedTrajectory(
            np.asarray(q, np.float64), np.asarray(v, np.float64), np.asarray(tau, np.float64)
        )

    def simulate(self, u: np.ndarray) -> np.ndarray:
        """Not available: the robot runs the trial; record its log instead.

        Raises:
            InputError: always.
        """
        raise InputError(
            "plant: a learning session's plant is the robot itself: run the trial on it (or "
            "on a stand-in, twolink_pin.session.stand_in) and record the log",
            "plant",
        )
