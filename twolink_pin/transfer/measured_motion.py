r"""What a trial says about the arm, read along the motion it made: :func:`measured_motion`.

A converged trial follows its reference to its tolerance, so its feedforward is what that
reference needs. A trial that has not converged (a few trials in, or with effects the learning
law's model lacks) still holds exact information: the actuators' torque ``tau`` made the arm
move as measured, an algebraic function of the measured state. So, when the trial has it, the
fit reads it along the measured motion: positions ``q_meas`` and their central differences for
velocities and accelerations, after an optional zero-phase low-pass (4th-order Butterworth
forwards and backwards) of positions and torques alike, for noisy logs. An actuator lag between
the command and that torque is fitted apart (:func:`lag_constants`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError
from twolink_pin.transfer.trial_record import TransferTrial


def measured_motion(trial: TransferTrial, cutoff: float | None = None) -> TransferTrial:
    """``trial`` with its measured motion as the reference and its applied torque as the
    feedforward (``N - 1`` samples); the trial itself when it has no applied torque.

    Args:
        trial: the record.
        cutoff: low-pass cutoff [Hz] of positions and torques, below Nyquist; ``None``: none.

    Raises:
        InputError: a cutoff at or above Nyquist, or not > 0.
    """
    if trial.tau is None:
        return trial
    q, tau, dt = trial.q_meas, trial.tau, trial.dt
    if cutoff is not None:
        from scipy.signal import butter, sosfiltfilt

        if not (np.isfinite(cutoff) and 0 < cutoff < 0.5 / dt):
            raise InputError(
                f"cutoff: expected a frequency in (0, {0.5 / dt:g}) Hz (Nyquist), got {cutoff!r}",
                "cutoff",
            )
        sos = butter(4, cutoff, fs=1.0 / dt, output="sos")
        q, tau = sosfiltfilt(sos, q, axis=0), sosfiltfilt(sos, tau, axis=0)
    v = np.gradient(q, dt, axis=0)
    a = np.gradient(v, dt, axis=0)
    n = q.shape[0] - 1
    return replace(trial, q_ref=q, v_ref=v, a_ref=a, u=tau[:n], q_meas=q[:n], tau=None,
                   tau_cmd=None)  # fmt: skip


def lag_constants(trials: list[TransferTrial]) -> FloatArray | None:
    r"""Per joint, the weight :math:`T` of :math:`c_k - \tau_k = T (\tau_{k+1} - \tau_k) /
    \Delta t` by least squares over the trials that log both the command ``tau_cmd`` and the
    actuators' torque ``tau`` (a first-order lag held over each sample gives it exactly, with
    :math:`T = \Delta t / (1 - e^{-\Delta t / T_a}) \approx T_a + \Delta t / 2`) [s];
    ``None`` if none does."""
    both = [t for t in trials if t.tau is not None and t.tau_cmd is not None]
    if not both:
        return None
    num = sum(np.sum((t.tau_cmd[:-1] - t.tau[:-1]) * np.diff(t.tau, axis=0) / t.dt, axis=0)
              for t in both if t.tau_cmd is not None and t.tau is not None)  # fmt: skip
    den = sum(np.sum((np.diff(t.tau, axis=0) / t.dt) ** 2, axis=0)
              for t in both if t.tau is not None)  # fmt: skip
    return np.asarray(np.where(den > 0, num / np.maximum(den, 1e-300), 0.0))
