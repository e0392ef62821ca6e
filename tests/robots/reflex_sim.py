"""franky-sim with the FR3's joint-torque collision reflex emulated, for the reflex test.

franky-sim 1.0.4 acknowledges ``set_collision_behavior`` but simulates no reflex (its
``SetCollisionBehaviorCommand.handle`` only replies, and its automatic error recovery always
succeeds). This script runs the same server (``franky_sim.run_server.main``, same options)
with the robot's behaviour added on the server's side, as a real FR3 behaves: when a commanded
joint torque passes the upper nominal torque threshold during a motion, the motion ends with
``kReflexAborted`` and the robot stays in reflex mode (refusing new motions) until an
``automatic_error_recovery``. The client (libfranka, twolink_pin) is untouched.
"""

from __future__ import annotations

import numpy as np
from franky_sim import franka_robot_protocol as protocol
from franky_sim.franka_robot_server import ControlMode, FrankaRobotServer
from franky_sim.run_server import main

_state: dict[str, object] = {"upper": None, "reflex": False}


def _collision(self: protocol.SetCollisionBehaviorCommand, server: object) -> None:
    _state["upper"] = np.abs(np.array(self.upper_torque_thresholds_nominal))
    self.reply(0)


def _recover(self: protocol.AutomaticErrorRecoveryCommand, server: object) -> None:
    _state["reflex"] = False
    self.reply(protocol.AutomaticErrorRecoveryStatus.kSuccess)


_move = protocol.MoveCommand.handle


def _move_unless_reflex(self: protocol.MoveCommand, server: object) -> None:
    if _state["reflex"]:
        self.reply(protocol.MoveStatus.kCommandRejectedDueToActivatedSafetyFunctions)
        return
    _move(self, server)


_post = FrankaRobotServer._post_process_commands


def _post_with_reflex(self: FrankaRobotServer) -> None:
    upper = _state["upper"]
    if upper is not None and self._FrankaRobotServer__control_mode == ControlMode.TORQUE:  # type: ignore[attr-defined]
        tau = np.array(self._FrankaRobotServer__current_control_command.tau_J_d)  # type: ignore[attr-defined]
        if np.any(np.abs(tau) > upper):
            _state["reflex"] = True
            motion = self.current_motion_id
            self.stop_motion(send_preemption_signal=False)
            if motion:
                protocol.BaseCommand.send_response(
                    self._tcp_socket, protocol.RobotCommand.kMove, motion,
                    protocol.MoveStatus.kReflexAborted,
                )  # fmt: skip
                self.reset_current_motion_id()
    _post(self)


_robot_state = FrankaRobotServer.robot_state.fget


def _robot_state_with_reflex(self: FrankaRobotServer) -> object:
    state = _robot_state(self)  # type: ignore[misc]
    if _state["reflex"]:
        return state.replace(robot_mode=protocol.RobotMode.kReflex)
    return state


protocol.SetCollisionBehaviorCommand.handle = _collision  # type: ignore[method-assign]
protocol.AutomaticErrorRecoveryCommand.handle = _recover  # type: ignore[method-assign]
protocol.MoveCommand.handle = _move_unless_reflex  # type: ignore[method-assign]
FrankaRobotServer._post_process_commands = _post_with_reflex  # type: ignore[method-assign]
FrankaRobotServer.robot_state = property(_robot_state_with_reflex)  # type: ignore[assignment]

if __name__ == "__main__":
    main()
