"""A simulated robot in place of the real one: :class:`StandInRobot` and :func:`simulate_next`.

The stand-in does what the robot cell does, through the same files: it reads a next-input file
(:mod:`~twolink_pin.session.feedforward_io`), runs it on a simulated *true* arm (the
session's robot with any-arm edits, e.g. an unknown payload) under the same PD loop, and writes
the joint log a real controller would (``t``, ``q:<joint>``, ``v:<joint>``, ``tau:<joint>``,
on the ILC grid; :mod:`~twolink_pin.session.trial_io`). :func:`simulate_next` then records
that log through :meth:`LearningSession.record
<twolink_pin.session.learning_session.LearningSession.record>`, the path a real log takes, so the
whole loop runs without hardware.

Noise (:class:`~twolink_pin.Noise` in the rollout options: torque disturbance, position and
velocity measurement noise) is drawn afresh for every trial from
``SeedSequence([seed, trial])``: a trial run again (after a rollback, or a crash) sees the
same draws.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from twolink_pin.exceptions import SimulationError
from twolink_pin.session.feedforward_io import Feedforward, read_feedforward, write_feedforward
from twolink_pin.session.measured import MeasuredTrial
from twolink_pin.session.trial_io import write_trial
from twolink_pin.sim.options import RolloutOptions, as_options
from twolink_pin.sim.records import Noise

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.session.history import TrialOutcome
    from twolink_pin.session.learning_session import LearningSession
    from twolink_pin.task.sensor import ToolSensor

__all__ = ["StandInRobot", "simulate_next"]


class StandInRobot:
    """A simulated arm that runs feedforward files and logs its joints.

    Args:
        arm: the true arm (an :class:`~twolink_pin.Arm`; its joints named as the session's).
        feedback: its PD loop (a :class:`~twolink_pin.PDFeedback`), or ``None``.
        options: a :class:`~twolink_pin.sim.options.RolloutOptions` (torque limit, noise,
            sub-steps), or ``None``.
        seed: the noise seed; trial ``k`` draws from ``SeedSequence([seed, k])``.
        log_velocity: write ``v:<joint>`` columns.
        log_torque: write ``tau:<joint>`` columns (the total applied torque).
        tool: a tool frame: also log an ideal tool sensor's readings at the ILC rate (columns
            ``x:<frame>``, ``y:<frame>``, ``z:<frame>`` [m], the link side's frame position),
            or ``None``.
        sensor: the tool sensor instead of the ideal one (a
            :class:`~twolink_pin.task.sensor.ToolSensor` on ``tool``): a reading every
            ``1 / rate`` s from the trial's start (and at its last sample), each the latest one
            arrived by then (``latency`` s old), with its noise (seeded by the trial).
    """

    def __init__(
        self,
        arm: Any,
        feedback: Any = None,
        *,
        options: RolloutOptions | None = None,
        seed: int = 0,
        log_velocity: bool = True,
        log_torque: bool = True,
        tool: str | None = None,
        sensor: ToolSensor | None = None,
    ) -> None:
        self.arm, self.feedback, self.options = arm, feedback, as_options(options)
        self.tool = tool if sensor is None else sensor.frame
        self.sensor = sensor
        self.seed = int(seed)
        self.log_velocity, self.log_torque = bool(log_velocity), bool(log_torque)

    @classmethod
    def for_session(
        cls, session: LearningSession, arm: Any = None, *, noise: Noise | None = None, **kwargs: Any
    ) -> StandInRobot:
        """The stand-in for ``session``: its PD loop and rollout options, on ``arm``.

        Args:
            session: the session.
            arm: the true arm; default the set-up's true arm.
            noise: a :class:`~twolink_pin.Noise` added to the session's rollout options.
            **kwargs: :class:`StandInRobot`'s other keyword arguments (seed, log_torque, ...;
                ``tool`` and ``sensor`` default to the set-up's tool frame and sensor).
        """
        plan = session.plan
        true = plan.setup.arms()[0] if arm is None else arm
        options = kwargs.pop("options", None) or plan.options
        if noise is not None:
            options = dataclasses.replace(options, noise=noise)
        kwargs.setdefault("tool", plan.setup.tool)
        if plan.setup.tool is not None and kwargs["tool"] == plan.setup.tool:
            from twolink_pin.experiments.task_setup import tool_sensor

            kwargs.setdefault("sensor", tool_sensor(plan.setup))
        return cls(true, plan.feedback, options=options, **kwargs)

    def run(self, ff: Feedforward, trial: int = 0) -> MeasuredTrial:
        """Run one trial of ``ff`` from rest at ``ff.q_ref[0]``; the log on the ILC grid.

        Args:
            ff: the input (its joints in any order; the arm's names are used).
            trial: the trial number, which picks the noise draws.

        Raises:
            SimulationError: the rollout diverged.
        """
        from twolink_pin.learning.arm_plant import ArmPlant
        from twolink_pin.sim.references import Reference
        from twolink_pin.task.ik import tool_positions

        names = tuple(self.arm.joint_names)
        n = ff.t.shape[0]
        q_ref = np.vstack([ff.q_ref, ff.q_ref[-1:]])  # row N is never used by the loop
        v_ref = np.vstack([ff.v_ref, ff.v_ref[-1:]])
        reference = Reference(q=q_ref, v=v_ref, a=np.zeros_like(q_ref), dt=ff.dt)
        plant = ArmPlant(
            self.arm, ff.dt, n, q0=ff.q_ref[0], feedback=self.feedback, reference=reference,
            options=self.options, seed=np.random.SeedSequence([self.seed, int(trial)]),
        )  # fmt: skip
        plant.simulate(ff.tau_ff)
        result = plant.last_result
        assert result is not None
        if result.status != "ok":
            at = result.diverged_at
            raise SimulationError(
                f"stand-in: the trial diverged at sample {at}", at if isinstance(at, int) else None
            )
        tool, tool_t = None, None
        if self.sensor is not None:
            rng = np.random.default_rng(np.random.SeedSequence([self.seed, int(trial), 1]))
            every = self.sensor.grid(ff.dt)[0]
            rows = np.unique(np.r_[np.arange(0, n, every), n - 1])
            tool = self.sensor.read(self.arm.model, result.q[:n], ff.dt, rng)[rows]
            tool_t = ff.t[rows]
        elif self.tool is not None:
            tool = tool_positions(self.arm.model, self.tool, result.q[:n])
        return MeasuredTrial(
            ff.t, result.q_meas[:n], names,
            result.v_meas[:n] if self.log_velocity else None,
            result.tau[:n] if self.log_torque else None,
            "stand-in", tool, tool_t, tool_frame=self.tool,
        )  # fmt: skip

    def run_file(
        self,
        input_path: str | os.PathLike[str],
        log_path: str | os.PathLike[str],
        trial: int = 0,
    ) -> Path:
        """Read a next-input file, run it, write the joint log (CSV or ``.npz`` by suffix).

        Returns:
            The log's path.
        """
        ff = read_feedforward(input_path, tuple(self.arm.joint_names))
        return write_trial(log_path, self.run(ff, trial))


def simulate_next(
    session: LearningSession,
    robot: StandInRobot,
    log_path: str | os.PathLike[str] | None = None,
) -> TrialOutcome:
    """Run the session's next trial on ``robot`` and record it, through files only.

    The next input is written as a CSV file, the stand-in reads it and writes its CSV log
    (to ``log_path``, default a temporary file), and the log is recorded with
    :meth:`LearningSession.record <twolink_pin.session.learning_session.LearningSession.record>`.

    Returns:
        The recorded trial's outcome.
    """
    trial = session.n_trials + 1
    with tempfile.TemporaryDirectory(prefix="twolink-stand-in-") as tmp:
        input_path = write_feedforward(Path(tmp) / "next_input.csv", session.next_input())
        log = Path(tmp) / "measured.csv" if log_path is None else Path(log_path)
        robot.run_file(input_path, log, trial)
        return session.record(log)
