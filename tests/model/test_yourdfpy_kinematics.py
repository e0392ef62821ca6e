"""An independent check of the models' kinematics: yourdfpy's forward kinematics of the same URDF.

yourdfpy parses the URDF on its own (in Python, no Pinocchio) and composes the joints'
transforms in a scene graph. Every link's world placement that Pinocchio computes for an
:class:`~twolink_pin.Arm` (``pin.framesForwardKinematics`` on ``arm.model``/``arm.data``) must
match yourdfpy's ``get_transform(link, root link)`` to 1e-9 at seeded random configurations:
this checks the URDF checks' rewriting (continuous joints become wide revolute ones), joint
locking, and the bundled and generated URDFs, against a second reading of the file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy  # test extra: a required dependency of the suite, never skipped

from twolink_pin.model.arm import Arm
from twolink_pin.model.example_robots import FIXED_BASE_ARMS, example_robot_urdf

#: example-robot-data arms checked (serial chains, a 7-DoF arm with locked fingers, continuous)
EXAMPLES = ["ur5_robot", "z1", "panda", "xarm7", "kinova", "double_pendulum_continuous"]
N_CONFIGS = 8
ATOL = 1e-9


def _configurations(arm: Arm, rng: np.random.Generator) -> np.ndarray:
    lower = np.maximum(arm.model.lowerPositionLimit, -np.pi)
    upper = np.minimum(arm.model.upperPositionLimit, np.pi)
    return rng.uniform(lower, upper, size=(N_CONFIGS, arm.nq))


def _locked_values(urdf: Any, arm: Arm) -> dict[str, float]:
    """yourdfpy values of the joints the arm locked: 0, clipped to the joint's limits."""
    moving = set(arm.joint_names)
    values = {}
    for joint in urdf.robot.joints:
        if joint.type == "fixed" or joint.name in moving or joint.mimic is not None:
            continue
        lower = -np.inf if joint.limit is None or joint.limit.lower is None else joint.limit.lower
        upper = np.inf if joint.limit is None or joint.limit.upper is None else joint.limit.upper
        values[joint.name] = float(min(max(0.0, lower), upper))
    return values


def _compare(arm: Arm, path: Path, seed: int, locked_at: dict[str, float] | None = None) -> int:
    """Compare every link placement at random configurations; return the number compared.

    ``locked_at``: positions of joints locked elsewhere than at 0 [rad].
    """
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=True)
    root = urdf.base_link
    links = {link.name for link in urdf.robot.links}
    frames = [
        (fid, frame.name)
        for fid, frame in enumerate(arm.model.frames)
        if frame.type == pin.FrameType.BODY and frame.name in links
    ]
    assert {name for _, name in frames} == links  # every URDF link is a Pinocchio body frame
    locked = {**_locked_values(urdf, arm), **(locked_at or {})}
    rng = np.random.default_rng(seed)
    compared = 0
    for q in _configurations(arm, rng):
        pin.framesForwardKinematics(arm.model, arm.data, q)
        urdf.update_cfg({**locked, **dict(zip(arm.joint_names, q.tolist(), strict=True))})
        for fid, name in frames:
            ours = arm.data.oMf[fid].homogeneous
            theirs = urdf.get_transform(name, root)
            np.testing.assert_allclose(ours, theirs, rtol=0.0, atol=ATOL, err_msg=name)
            compared += 1
    return compared


def test_bundled_arm_matches_yourdfpy() -> None:
    arm = Arm.paper()
    assert arm.urdf_path is not None
    assert _compare(arm, arm.urdf_path, seed=0) == N_CONFIGS * 4  # base, link1, link2, tip


def test_generated_arm_matches_yourdfpy(tmp_path: Path) -> None:
    arm = Arm.from_params(m1=2.0, m2=0.7, l1=0.45, l2=0.2, payload=0.5, damping=(0.1, 0.2))
    path = tmp_path / "generated.urdf"
    path.write_text(arm.urdf_text, encoding="utf-8")
    assert _compare(arm, path, seed=1) == N_CONFIGS * 4
    # the tip is where the paper's geometry puts it
    q = np.array([0.3, -0.9])
    tip = arm.frame_position(q, "tip")
    np.testing.assert_allclose(
        tip[[0, 2]],
        [0.45 * np.cos(0.3) + 0.2 * np.cos(-0.6), 0.45 * np.sin(0.3) + 0.2 * np.sin(-0.6)],
    )


def test_arm_with_a_joint_locked_away_from_zero_matches_yourdfpy() -> None:
    arm = Arm.from_urdf(Arm.paper().urdf_text, locked_joints={"joint2": 0.5})
    assert arm.joint_names == ["joint1"]
    path = Arm.paper().urdf_path
    assert path is not None
    assert _compare(arm, path, seed=3, locked_at={"joint2": 0.5}) == N_CONFIGS * 4


@pytest.mark.filterwarnings("ignore::twolink_pin.exceptions.ModelWarning")  # z1/xarm7 friction
@pytest.mark.parametrize("name", EXAMPLES)
def test_example_robot_matches_yourdfpy(name: str) -> None:
    path = example_robot_urdf(name)
    arm = Arm.from_urdf(path, locked_joints=list(FIXED_BASE_ARMS[name]))
    assert _compare(arm, path, seed=2) >= N_CONFIGS * (arm.nv + 1)


def test_continuous_joint_beyond_a_turn_matches_yourdfpy(tmp_path: Path) -> None:
    text = Arm.from_params().urdf_text.replace(
        '<joint name="joint1" type="revolute">', '<joint name="joint1" type="continuous">'
    )
    assert 'type="continuous"' in text
    arm = Arm.from_urdf(text)
    path = tmp_path / "continuous.urdf"
    path.write_text(text, encoding="utf-8")
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=True)
    q = np.array([10.0, -0.5])  # more than a turn on the continuous joint
    pin.framesForwardKinematics(arm.model, arm.data, q)
    urdf.update_cfg({"joint1": 10.0, "joint2": -0.5})
    np.testing.assert_allclose(
        arm.data.oMf[arm.frame_id("tip")].homogeneous,
        urdf.get_transform("tip", urdf.base_link),
        rtol=0.0,
        atol=ATOL,
    )
