"""IK along a tool path (damped least squares): the frame lands on the path (and keeps its
orientation) on a UR5 and a Panda, the joint path is smooth, and every failure names the
sample and the point."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from twolink_pin import InputError
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.task.ik import PathError, solve_path, tool_positions
from twolink_pin.task.paths import circle, line

DT, N = 2e-3, 700
ROBOTS = {
    "ur5_robot": ("tool0", [0.0, -1.2, 1.5, -1.9, -1.57, 0.0]),
    "panda": ("panda_hand_tcp", [0.0, -0.5, 0.0, -2.2, 0.0, 1.7, 0.8]),
}


def _model(robot: str) -> Any:
    return ILCSetup(robot=robot).model_arm().model


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_the_tool_follows_the_path_and_keeps_its_orientation(robot: str) -> None:
    frame, q0 = ROBOTS[robot]
    model = _model(robot)
    p0 = tool_positions(model, frame, np.array([q0]))[0]
    path = circle(p0, 0.05, 0.5, N, DT)
    q = solve_path(model, frame, path, np.array(q0))
    assert q.shape == (N + 1, model.nq)
    np.testing.assert_allclose(tool_positions(model, frame, q), path.position, atol=1e-8)
    data = model.createData()
    fid = model.getFrameId(frame)
    rotations = []
    for qk in q[:: N // 7]:
        pin.forwardKinematics(model, data, qk)
        rotations.append(pin.updateFramePlacement(model, data, fid).rotation.copy())
    for rot in rotations:
        assert np.linalg.norm(pin.log3(rot @ rotations[0].T)) < 1e-8
    step = np.max(np.abs(np.diff(q, axis=0)))
    assert step < 2 * 0.5 * DT / 0.05  # smooth: no jump (a joint moves at most ~2 v / r)
    jerk = np.max(np.abs(np.diff(q, 3, axis=0)))
    assert jerk < 1e-5


def test_position_only_on_a_two_joint_arm_and_its_singularity_is_named() -> None:
    model = ILCSetup().model_arm().model
    q0 = np.array([-1.0, 1.2])
    p0 = tool_positions(model, "tip", q0[None])[0]
    inside = solve_path(model, "tip", line(p0, 0.9 * p0, 0.5, 500, DT), q0)
    np.testing.assert_allclose(tool_positions(model, "tip", inside)[-1], 0.9 * p0, atol=1e-8)
    stretched = 0.6 * p0 / np.linalg.norm(p0)  # full reach: the elbow straight
    with pytest.raises(PathError, match=r"^path: sample \d+ \(t = .* s\) at \(.*\) m passes a "
                       r"singular configuration \(smallest singular value") as info:  # fmt: skip
        solve_path(model, "tip", line(p0, stretched, 0.5, 1000, DT), q0)
    assert info.value.argument == "path" and info.value.sample > 100
    assert info.value.point.shape == (3,)


def test_an_unreachable_point_is_named_with_its_sample() -> None:
    model = ILCSetup().model_arm().model
    q0 = np.array([-1.0, 1.2])
    p0 = tool_positions(model, "tip", q0[None])[0]
    off_plane = line(p0, p0 + np.array([0.0, 0.1, 0.0]), 0.5, 500, DT)
    with pytest.raises(PathError, match=r"^path: sample 5 \(t = 0.01 s\) at \(0.4561, 1\.\d+e-06, "
                       r"-0.1928\) m is out of reach of 'tip' \(residual") as info:  # fmt: skip
        solve_path(model, "tip", off_plane, q0)
    np.testing.assert_allclose(info.value.point, off_plane.position[5])


def test_a_joint_limit_on_the_path_is_named() -> None:
    frame, q0 = ROBOTS["panda"]
    model = _model("panda")
    model.upperPositionLimit[0] = q0[0] + 0.01  # the base joint may hardly turn
    p0 = tool_positions(model, frame, np.array([q0]))[0]
    path = line(p0, p0 + np.array([0.0, 0.2, 0.0]), 0.5, 500, DT)
    with pytest.raises(PathError, match=r"needs joint 'panda_joint1' at 0.01\d* rad, outside its "
                       r"limits \[-2.8\d*, 0.01\]"):  # fmt: skip
        solve_path(model, frame, path, np.array(q0))


def test_bad_frames_and_starts_are_named() -> None:
    model = ILCSetup().model_arm().model
    path = line([0.3, 0, 0.3], [0.3, 0, 0.2], 0.5, 500, DT)
    with pytest.raises(InputError, match=r"^tool: no frame 'nope' on the arm; expected one of"):
        solve_path(model, "nope", path, np.zeros(2))
    with pytest.raises(InputError, match=r"q_start: expected \(2,\) joint positions"):
        solve_path(model, "tip", path, np.zeros(3))
