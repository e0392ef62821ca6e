"""example-robot-data's fixed-base arms load, with sound dynamics and visual geometry."""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from twolink_pin.exceptions import ModelError, ModelWarning
from twolink_pin.model.arm import Arm
from twolink_pin.model.example_robots import (
    FIXED_BASE_ARMS,
    available,
    example_robot_urdf,
    package_dirs,
)


def _frictional_joints(name: str) -> set[str]:
    """Joints of an example arm with <dynamics friction> != 0, the locked ones left out."""
    root = ET.fromstring(example_robot_urdf(name).read_text(encoding="utf-8"))
    return {
        str(joint.get("name"))
        for joint in root.findall("joint")
        if joint.get("type") != "fixed"
        and joint.get("name") not in FIXED_BASE_ARMS[name]
        and float(getattr(joint.find("dynamics"), "attrib", {}).get("friction", 0.0)) != 0.0
    }


@pytest.mark.parametrize("name", sorted(FIXED_BASE_ARMS))
def test_fixed_base_arm_loads_with_sound_dynamics(name: str) -> None:
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        arm = Arm.from_urdf(example_robot_urdf(name), locked_joints=list(FIXED_BASE_ARMS[name]))
    # the Coulomb friction the dynamics ignore is warned about, joint by joint, and only it
    frictional = _frictional_joints(name)
    assert [type(w.message) for w in record] == ([ModelWarning] if frictional else [])
    for joint in frictional:
        assert f"'{joint}' " in str(record[0].message)
    assert arm.nq == arm.nv >= 2
    rng = np.random.default_rng(7)
    lower = np.maximum(arm.model.lowerPositionLimit, -np.pi)
    upper = np.minimum(arm.model.upperPositionLimit, np.pi)
    for _ in range(3):
        q = rng.uniform(lower, upper)
        v = rng.normal(0.0, 1.0, arm.nv)
        mass = arm.mass_matrix(q)
        assert np.linalg.eigvalsh(mass)[0] > 0.0
        h = 1e-6
        mdot = (arm.mass_matrix(q + h * v) - arm.mass_matrix(q - h * v)) / (2 * h)
        skew = mdot - 2 * arm.coriolis_matrix(q, v)
        scale = np.abs(mass).max() * (1.0 + np.abs(v).max())  # FD noise ~ 1e-10 |M|
        assert np.abs(skew + skew.T).max() < 1e-7 * scale
        a_mat, b_mat = arm.linearize(q, v)
        assert np.isfinite(a_mat).all() and np.isfinite(b_mat).all()
        np.testing.assert_allclose(b_mat[arm.nv :] @ mass, np.eye(arm.nv), atol=1e-8)


@pytest.mark.parametrize("name", ["double_pendulum_simple", "ur5_robot", "panda"])
def test_visual_geometry_loads_meshes(name: str) -> None:
    arm = Arm.from_urdf(example_robot_urdf(name), locked_joints=list(FIXED_BASE_ARMS[name]))
    vis = arm.visual_model
    assert vis is not None, arm.visual_model_error
    assert vis.ngeoms > 0
    parents = {obj.parentJoint for obj in vis.geometryObjects}
    assert parents <= set(range(arm.model.njoints))


def test_double_pendulum_simple_is_a_double_pendulum() -> None:
    arm = Arm.from_urdf(example_robot_urdf("double_pendulum_simple"))
    assert arm.joint_names == ["joint1", "joint2"]
    # at rest straight down (its neutral pose), gravity holds no torque
    np.testing.assert_allclose(arm.gravity(np.zeros(2)), 0.0, atol=1e-12)


def test_continuous_double_pendulum_has_angles() -> None:
    arm = Arm.from_urdf(example_robot_urdf("double_pendulum_continuous"))
    assert arm.nq == arm.nv == 2
    q = np.array([10.0, -7.0])  # beyond a turn: still one angle per joint
    np.testing.assert_allclose(
        arm.mass_matrix(q), arm.mass_matrix(np.mod(q + np.pi, 2 * np.pi) - np.pi), atol=1e-12
    )


def test_panda_mimic_finger_needs_locking_the_other_is_a_prismatic_joint() -> None:
    with pytest.raises(
        ModelError,
        match=r"joint 'panda_finger_joint2' mimics joint 'panda_finger_joint1'.*locked_joints=",
    ):
        Arm.from_urdf(example_robot_urdf("panda"))
    arm = Arm.from_urdf(example_robot_urdf("panda"), locked_joints=["panda_finger_joint2"])
    assert arm.nv == 8 and arm.joint_names[-1] == "panda_finger_joint1"
    assert arm.model.upperPositionLimit[-1] == pytest.approx(0.04)  # its travel [m]


def test_unknown_example_name_lists_valid_ones() -> None:
    with pytest.raises(
        ModelError, match=r"no example-robot-data URDF named 'ur7'; valid names: .*"
    ):
        example_robot_urdf("ur7")
    assert "double_pendulum_simple" in available()
    assert example_robot_urdf("ur5_robot.urdf") == example_robot_urdf("ur5_robot")
    assert "anymal_b_simple_description/anymal" in available()
    assert package_dirs()


def test_xml_string_source_equals_path_source() -> None:
    path = example_robot_urdf("ur3_robot")
    by_path, by_text = Arm.from_urdf(path), Arm.from_urdf(path.read_text(encoding="utf-8"))
    q = np.linspace(-1.0, 1.0, 6)
    np.testing.assert_array_equal(by_path.mass_matrix(q), by_text.mass_matrix(q))
    assert by_path.urdf_path == path.resolve() and by_text.urdf_path is None
