"""A robot in pure Python: :class:`SimulatedRunner`, the library's arm stepped at the control
rate through the same :class:`~twolink_pin.robots.loop_runner.LoopRunner` as a real robot.

Each control cycle the loop's command is held for one period and the arm's forward dynamics
are integrated with one RK4 step; a robot that compensates gravity itself (a Franka) is
mimicked by adding the arm's gravity torque ``G(q)`` to the command, continuously (in every RK4
stage), as the robot's faster inner loop does. The measured torque it reports is the command.
It needs no server, so it is the second implementation of
:class:`~twolink_pin.robots.runner.TrialRunner` that the protocol's contract tests run against,
beside :class:`~twolink_pin.robots.franka.FrankaRunner`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray
from twolink_pin.robots.loop_runner import Interrupts, LoopRunner
from twolink_pin.robots.runner import HomingOptions, SafetyLimits
from twolink_pin.robots.torque_loop import ABORT, CONTINUE, TorqueLoop

__all__ = ["HOMING_WN", "SimulatedRunner"]

#: The default homing loop's natural frequency [rad/s].
HOMING_WN = 40.0


class SimulatedRunner(LoopRunner):
    """An :class:`~twolink_pin.Arm` as a robot.

    Args:
        arm: the simulated (true) arm, gravity included.
        kp: the trial's PD gains [N m/rad] ``(n,)``.
        kd: the trial's PD gains [N m s/rad] ``(n,)``.
        gravity_compensated: add ``G(q)`` to every command, as a Franka does.
        q0: the arm's angles at start [rad]; default its neutral configuration.
        limits: the safety limits (torque default: the URDF's effort limits).
        homing: the homing options (default gains: each joint critically damped at
            :data:`HOMING_WN` on its effective inertia ``1 / diag(M(q0)^-1)``).
        cycle: the control period [s].
    """

    def __init__(
        self,
        arm: Any,
        kp: ArrayLike,
        kd: ArrayLike,
        *,
        gravity_compensated: bool = True,
        q0: ArrayLike | None = None,
        limits: SafetyLimits | None = None,
        homing: HomingOptions | None = None,
        cycle: float = 1e-3,
    ) -> None:
        self.arm = arm
        n = arm.nv
        effort = np.asarray(arm.model.effortLimit, dtype=np.float64)
        if not np.all(np.isfinite(effort) & (effort > 0)):
            effort = np.full(n, 1e3)
        q_init = np.zeros(n) if q0 is None else np.array(q0, dtype=np.float64).reshape(n)
        # homing: each joint critically damped at HOMING_WN on its effective inertia (the
        # others free), 1 / diag(M^-1), which keeps the sampled loop stable where joints couple
        inertia = 1.0 / np.diag(np.linalg.inv(arm.mass_matrix(q_init)))
        gains = (inertia * HOMING_WN**2, 2.0 * inertia * HOMING_WN)
        super().__init__(tuple(arm.joint_names), kp, kd, effort, limits, homing, gains, cycle)
        self.gravity_compensated = bool(gravity_compensated)
        self.q: FloatArray = q_init
        self.v: FloatArray = np.zeros(n)
        self.time = 0.0

    def _read_q(self) -> FloatArray:
        return self.q.copy()

    def _accel(self, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
        if self.gravity_compensated:  # the robot's own compensation, continuous in time
            tau = tau + self.arm.gravity(q)
        return np.asarray(self.arm.forward_dynamics(q, v, tau), dtype=np.float64)

    def _execute(self, loop: TorqueLoop, what: str, interrupts: Interrupts) -> None:
        h = self.cycle
        t = 0.0
        tau_applied = np.zeros(self.arm.nv)
        while True:
            status = loop.step(t, self.q, self.v, tau_applied, 0)
            if status == ABORT:
                raise self.tracking_abort(loop, what)
            if interrupts.hit:
                raise self.interrupt_abort(loop, what, interrupts.hit)
            if status != CONTINUE:
                break
            tau_applied = loop.tau.copy()
            q, v = self.q, self.v
            a1 = self._accel(q, v, tau_applied)
            a2 = self._accel(q + 0.5 * h * v, v + 0.5 * h * a1, tau_applied)
            a3 = self._accel(q + 0.5 * h * (v + 0.5 * h * a1), v + 0.5 * h * a2, tau_applied)
            a4 = self._accel(q + h * (v + 0.5 * h * a2), v + h * a3, tau_applied)
            self.q = q + h * v + h * h / 6.0 * (a1 + a2 + a3)
            self.v = v + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
            t += h
            self.time += h

    def close(self) -> None:
        """Nothing to release."""
