"""A learning session's trials so far: :class:`SessionHistory` and :class:`TrialOutcome`.

Trial ``k >= 1`` of a session is the ``k``-th trial run on the robot: it ran the input stored
with trial ``k - 1`` (trial 0 holds only the first input) and holds what came back. So for
``K`` recorded trials the history has ``K + 1`` inputs (``u_0 .. u_K``, the last one the input
to run next) and ``K`` outputs, errors and torques.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from twolink_pin.session.feedforward_io import Feedforward

FloatArray = NDArray[np.float64]

__all__ = ["SessionHistory", "TrialOutcome"]


@dataclass(frozen=True, eq=False)
class TrialOutcome:
    """What :meth:`~twolink_pin.session.learning_session.LearningSession.record` returns.

    Attributes:
        index: the trial's number (1 for the first trial run on the robot).
        rms_error: RMS of ``r - q`` over the samples the input can change [rad].
        max_error: the largest ``|r - q|`` over those samples [rad].
        next_input: the feedforward to run next (trial ``index + 1``).
        resampled: whether the log was interpolated onto the grid (false: on the grid).
        v_from_log: whether the velocities came from the log (false: a smoothed derivative).
        tau_from_log: whether the applied torques came from the log (false: rebuilt from the
            feedforward and the PD loop on the measured state).
        unit: the unit of the errors: ``"rad"``, ``"m"`` (prismatic joints only) or
            ``"rad or m"`` (:func:`~twolink_pin.model.joint_units.positions_unit`).
        tool_rms_mm: the tool sensor's RMS distance to the session's tool path [mm], when the
            log had tool readings and the set-up a tool path; else ``None``.
        tool_max_mm: its largest distance [mm], or ``None``.
    """

    index: int
    rms_error: float
    max_error: float
    next_input: Feedforward
    resampled: bool
    v_from_log: bool
    tau_from_log: bool
    unit: str = "rad"
    tool_rms_mm: float | None = None
    tool_max_mm: float | None = None

    def summary(self) -> str:
        """``"trial k: rms ... max ..."`` (and ``"; tool rms ... mm, max ... mm"``): the line
        ``twolink-ilc session record`` prints."""
        u = self.unit
        line = f"trial {self.index}: rms {self.rms_error:.3e} {u}, max {self.max_error:.3e} {u}"
        if self.tool_rms_mm is not None and self.tool_max_mm is not None:
            line += f"; tool rms {self.tool_rms_mm:.4f} mm, max {self.tool_max_mm:.4f} mm"
        return line


@dataclass(frozen=True, eq=False)
class SessionHistory:
    """Every recorded trial of a session, on the ILC grid.

    Attributes:
        t: grid times [s], ``(N,)``.
        joint_names: the joints, the columns' order.
        reference: ``r`` [rad], ``(N, n)``.
        inputs: feedforwards ``u_0 .. u_K`` [N m], ``(K + 1, N, n)``: ``inputs[k]`` is what
            trial ``k + 1`` runs; the last is the input to run next.
        outputs: measured angles of trials ``1..K`` [rad], ``(K, N, n)``.
        velocities: their velocities [rad/s], ``(K, N, n)``.
        torques: their applied torques [N m], ``(K, N, n)`` (logged or rebuilt).
        errors: ``r - q`` [rad], ``(K, N, n)``.
        rms_error: per trial [rad], ``(K,)``.
        max_error: per trial [rad], ``(K,)``.
        sources: where each trial's log came from (the file name given to ``record``).
    """

    t: FloatArray
    joint_names: tuple[str, ...]
    reference: FloatArray
    inputs: FloatArray
    outputs: FloatArray
    velocities: FloatArray
    torques: FloatArray
    errors: FloatArray
    rms_error: FloatArray
    max_error: FloatArray
    sources: tuple[str, ...]

    @property
    def n_trials(self) -> int:
        """Recorded trials ``K`` (0 before the first)."""
        return int(self.rms_error.shape[0])
