"""The arms' dynamics held to an independent implementation: MuJoCo compiling the same URDF.

MuJoCo parses the URDF text with its own parser and computes the joint-space inertia
(``mj_fullM``) and the bias forces (``qfrc_bias``: Coriolis, centrifugal and gravity) with its
own algorithms. For every fixed-base arm of example-robot-data that :meth:`Arm.from_urdf` loads,
both must equal Pinocchio's ``M(q)`` and ``rnea(q, v, 0)`` to 1e-9 of their largest entry at
seeded random states; and each edit of :mod:`twolink_pin.model.arm_edits` (payload, link
scale, damping, armature) must equal MuJoCo's reading of the same URDF edited by hand.

For the comparison the URDF is given to MuJoCo with the inertias taken exactly as written
(``inertiafromgeom="false" balanceinertia="false"``), without visuals and collisions (so
meshes need not resolve and there are no contacts), without joint dynamics and limits (zero
damping, friction and armature unless compared on purpose; constraints disabled), with
gravity ``-g`` along ``z`` set to the arm's ``g``. Locked joints stay movable in MuJoCo at their
locked position with zero velocity: the arm's ``M`` is then the block of MuJoCo's ``M`` for the
arm's joints, and its bias forces are the same rows of MuJoCo's.

An arm that MuJoCo cannot compile is in :data:`MUJOCO_CANNOT_COMPILE` with the reason, and the
test asserts that it still fails that way: nothing is skipped at run time.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from twolink_pin import Arm
from twolink_pin.exceptions import ModelWarning
from twolink_pin.model.example_robots import FIXED_BASE_ARMS, example_robot_urdf, robots_dir

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is in the test extra: pip install mujoco")

#: Fixed-base arms of example-robot-data beyond FIXED_BASE_ARMS that Arm.from_urdf loads, with
#: the joints to lock. Left out: robots with a floating base in reality (legged robots,
#: humanoids, flying arms), whose URDF also loads as a fixed tree.
MORE_ARMS: dict[str, tuple[str, ...]] = {
    "ur3_joint_limited_robot": (),
    "ur5_joint_limited_robot": (),
    "ur10_joint_limited_robot": (),
    "ur3_gripper": (),
    "ur5_gripper": (),
    "talos_left_arm": (),
    "finger_edu": (),
    "TwoDofs": (),
}
ALL_ARMS = {**FIXED_BASE_ARMS, **MORE_ARMS}

#: Arms that MuJoCo does not compile, and the start of its error message.
MUJOCO_CANNOT_COMPILE = {
    # finger_lower_link has izz = 0 (a thin rod); Pinocchio takes a singular link inertia,
    # MuJoCo's compiler requires positive principal moments
    "finger_edu": "Error: error 'inertia must have positive eigenvalues'",
    # the same: the bundled paper arm's links are thin rods (ixx = 0)
    "paper": "Error: error 'inertia must have positive eigenvalues'",
}

N_STATES = 8
RTOL = 1e-9


def _mujoco_text(text: str, fusestatic: bool = False) -> str:
    """The URDF for MuJoCo: inertias as written, nothing but the kinematics and inertials."""
    root = ET.fromstring(text)
    for tag in ("material", "gazebo", "transmission"):
        for el in root.findall(tag):
            root.remove(el)
    for parent, tags in (("link", ("visual", "collision")), ("joint", ("dynamics", "limit"))):
        for el in root.findall(parent):
            for tag in tags:
                for child in el.findall(tag):
                    el.remove(child)
    for joint in root.findall("joint"):  # MuJoCo reads a revolute joint without limits too
        if joint.get("type") == "revolute":
            joint.set("type", "continuous")
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(
        extension,
        "compiler",
        inertiafromgeom="false",
        balanceinertia="false",
        discardvisual="true",
        fusestatic=str(fusestatic).lower(),
        angle="radian",
    )
    return ET.tostring(root, encoding="unicode")


def _compile(text: str, arm: Arm, fusestatic: bool = False) -> object:
    model = mujoco.MjModel.from_xml_string(_mujoco_text(text, fusestatic))
    model.opt.gravity[:] = (0.0, 0.0, -arm.gravity_constant)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return model


def _indices(mj: object, arm: Arm) -> tuple[list[int], list[int]]:
    """MuJoCo's qpos and dof addresses of the arm's joints."""
    ids = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name) for name in arm.joint_names]
    assert min(ids) >= 0, "a joint of the arm is missing in MuJoCo's model"
    return [int(mj.jnt_qposadr[i]) for i in ids], [int(mj.jnt_dofadr[i]) for i in ids]


def _locked_qpos(mj: object, arm: Arm, locked: dict[str, float]) -> np.ndarray:
    qpos = np.zeros(mj.nq)
    for name, value in locked.items():
        qpos[mj.jnt_qposadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)]] = value
    assert mj.nv == arm.nv + len(locked)  # every other MuJoCo joint is one of the arm's
    return qpos


def _states(arm: Arm, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    lo = np.maximum(arm.model.lowerPositionLimit, -np.pi)
    hi = np.minimum(arm.model.upperPositionLimit, np.pi)
    return [(rng.uniform(lo, hi), rng.uniform(-3.0, 3.0, arm.nv)) for _ in range(N_STATES)]


def _worst(
    arm: Arm, mj: object, seed: int, locked: dict[str, float] | None = None,
    tau: bool = False,
) -> dict[str, float]:  # fmt: skip
    """Largest differences of M, the bias forces (and, with ``tau``, the accelerations)
    between the arm and MuJoCo, relative to the largest entry."""
    data = mujoco.MjData(mj)
    qadr, vadr = _indices(mj, arm)
    base = _locked_qpos(mj, arm, locked or {})
    rng = np.random.default_rng(seed + 1000)
    worst = {"M": 0.0, "bias": 0.0, "ddq": 0.0}
    for q, v in _states(arm, seed):
        data.qpos[:], data.qvel[:] = base, 0.0
        data.qpos[qadr], data.qvel[vadr] = q, v
        torque = rng.uniform(-5.0, 5.0, arm.nv) if tau else np.zeros(arm.nv)
        data.qfrc_applied[:] = 0.0
        data.qfrc_applied[vadr] = torque
        mujoco.mj_forward(mj, data)
        full = np.zeros((mj.nv, mj.nv))
        if hasattr(data, "qM"):  # MuJoCo 3: mj_fullM(m, dst, qM)
            mujoco.mj_fullM(mj, full, data.qM)
        else:  # MuJoCo 4: mj_fullM(m, d, dst)
            mujoco.mj_fullM(mj, data, full)
        theirs = {"M": full[np.ix_(vadr, vadr)], "bias": data.qfrc_bias[vadr]}
        ours = {"M": arm.mass_matrix(q), "bias": pin.rnea(arm.model, arm.data, q, v, 0 * v)}
        if tau:
            theirs["ddq"], ours["ddq"] = data.qacc[vadr], arm.forward_dynamics(q, v, torque)
        for key, value in theirs.items():
            scale = max(float(np.abs(value).max()), 1e-300)
            worst[key] = max(worst[key], float(np.abs(ours[key] - value).max()) / scale)
    return worst


def _load(name: str) -> tuple[Arm, dict[str, float]]:
    """An arm of example-robot-data, with its locked joints at their positions (0 clipped)."""
    locked = list(ALL_ARMS[name])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)  # joint friction (z1, xarm7)
        arm = Arm.from_urdf(example_robot_urdf(name), locked_joints=locked or None)
    root = ET.fromstring(arm.urdf_text)
    positions = {}
    for joint in root.findall("joint"):
        if joint.get("name") in locked:
            limit = joint.find("limit")
            lo = float(limit.get("lower", "0")) if limit is not None else -np.inf
            hi = float(limit.get("upper", "0")) if limit is not None else np.inf
            positions[str(joint.get("name"))] = min(max(0.0, lo), hi)
    return arm, positions


@pytest.mark.skipif(robots_dir() is None, reason="example-robot-data not installed")
@pytest.mark.parametrize("name", sorted(ALL_ARMS))
def test_example_arm_dynamics_equal_mujoco(name: str) -> None:
    arm, locked = _load(name)
    if name in MUJOCO_CANNOT_COMPILE:
        with pytest.raises(ValueError, match=MUJOCO_CANNOT_COMPILE[name].replace("(", r"\(")):
            _compile(arm.urdf_text, arm)
        return
    for fusestatic in (False, True):
        worst = _worst(arm, _compile(arm.urdf_text, arm, fusestatic), seed=7, locked=locked)
        assert max(worst.values()) < RTOL, (fusestatic, worst)


def _paper_with_thick_rods() -> str:
    """The bundled paper arm's URDF with ixx = 1e-5 kg m^2 instead of 0 (rods of some
    thickness), which MuJoCo compiles; the edits below are held to MuJoCo on this text."""
    text = Arm.paper().urdf_text
    assert text.count('ixx="0"') == 2
    return text.replace('ixx="0"', 'ixx="1e-05"')


def test_the_paper_arm_needs_thick_rods_for_mujoco() -> None:
    arm = Arm.paper()
    with pytest.raises(ValueError, match=MUJOCO_CANNOT_COMPILE["paper"].replace("(", r"\(")):
        _compile(arm.urdf_text, arm)
    thick = Arm.from_urdf(_paper_with_thick_rods(), g=arm.gravity_constant)
    assert max(_worst(thick, _compile(thick.urdf_text, thick), seed=1).values()) < RTOL


def _hand_payload(text: str, parent: str, mass: str, xyz: str, inertia: str) -> str:
    snippet = f"""
  <link name="hand_payload">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="{mass}"/>
      <inertia {inertia}/>
    </inertial>
  </link>
  <joint name="hand_payload_joint" type="fixed">
    <parent link="{parent}"/>
    <child link="hand_payload"/>
    <origin xyz="{xyz}" rpy="0 0 0"/>
  </joint>
</robot>"""
    return text.rstrip()[: -len("</robot>")] + snippet


SIX = 'ixx="0.003" ixy="0.0004" ixz="-0.0002" iyy="0.002" iyz="0.0001" izz="0.0025"'
INERTIA = [0.003, 0.0004, -0.0002, 0.002, 0.0001, 0.0025]
ZERO = 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'


@pytest.mark.parametrize("fusestatic", [False, True])
@pytest.mark.parametrize(
    "name", ["paper", "ur5_robot", "panda"] if robots_dir() is not None else ["paper"]
)
def test_payload_equals_mujoco_on_the_hand_edited_urdf(name: str, fusestatic: bool) -> None:
    if name == "paper":
        arm, locked, frame = Arm.from_urdf(_paper_with_thick_rods(), g=9.8), {}, "tip"
    else:
        arm, locked = _load(name)
        frame = {"ur5_robot": "tool0", "panda": "panda_hand_tcp"}[name]
    edited = arm.with_payload(1.2, frame, offset=(0.02, -0.01, 0.06), inertia=INERTIA)
    by_hand = _hand_payload(arm.urdf_text, frame, "1.2", "0.02 -0.01 0.06", SIX)
    worst = _worst(edited, _compile(by_hand, arm, fusestatic), seed=2, locked=locked)
    assert max(worst.values()) < RTOL, worst
    point = arm.with_payload(0.7, frame)
    hand_point = _hand_payload(arm.urdf_text, frame, "0.7", "0 0 0", ZERO)
    worst = _worst(point, _compile(hand_point, arm, fusestatic), seed=3, locked=locked)
    assert max(worst.values()) < RTOL, worst


#: (arm, link, scale, the link's inertial as in the file, the same scaled by hand)
SCALED = [
    (
        "ur5_robot",
        "forearm_link",
        2.0,
        '<mass value="2.275"/>',
        '<mass value="4.55"/>',
        'ixx="0.049443313556" ixy="0.0" ixz="0.0" iyy="0.049443313556" iyz="0.0" izz="0.004095"',
        'ixx="0.098886627112" ixy="0.0" ixz="0.0" iyy="0.098886627112" iyz="0.0" izz="0.00819"',
    ),
    (
        "panda",
        "panda_link4",
        1.2,
        '<mass value="3.587895"/>',
        '<mass value="4.305474"/>',
        'ixx="0.025853" ixy="0.007796" ixz="-0.001332" iyy="0.019552" iyz="0.008641" '
        'izz="0.028323"',
        'ixx="0.0310236" ixy="0.0093552" ixz="-0.0015984" iyy="0.0234624" iyz="0.0103692" '
        'izz="0.0339876"',
    ),
]


@pytest.mark.skipif(robots_dir() is None, reason="example-robot-data not installed")
@pytest.mark.parametrize("case", SCALED, ids=[c[0] for c in SCALED])
def test_link_scale_equals_mujoco_on_the_hand_edited_urdf(case: tuple[str, ...]) -> None:
    name, link, scale, mass, mass2, inertia, inertia2 = case
    arm, locked = _load(name)
    original = example_robot_urdf(name).read_text(encoding="utf-8")
    assert original.count(mass) == 1 and original.count(inertia) == 1  # the link's own lines
    by_hand = original.replace(mass, mass2).replace(inertia, inertia2)
    edited = arm.with_link(link, scale=float(scale))
    worst = _worst(edited, _compile(by_hand, arm), seed=4, locked=locked)
    assert max(worst.values()) < RTOL, worst


@pytest.mark.skipif(robots_dir() is None, reason="example-robot-data not installed")
def test_armature_and_damping_equal_mujoco() -> None:
    arm, _ = _load("ur5_robot")
    armature = np.array([0.4, 0.4, 0.2, 0.05, 0.05, 0.03])
    damping = np.array([1.0, 1.0, 0.5, 0.2, 0.2, 0.1])
    edited = arm.with_armature(armature).with_damping(damping)
    mj = _compile(arm.urdf_text, arm)
    _, vadr = _indices(mj, arm)
    mj.dof_armature[vadr] = armature  # MuJoCo's own joint armature and damping
    mj.dof_damping[vadr] = damping
    worst = _worst(edited, mj, seed=5, tau=True)
    assert max(worst.values()) < RTOL, worst
    assert _worst(arm, mj, seed=5, tau=True)["M"] > 1e-3  # without them the arms differ
