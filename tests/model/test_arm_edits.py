"""Parameter edits of an arm (``with_payload``, ``with_link``, ``with_damping``, ``with_armature``,
``with_dynamic_parameters``, ``parameter_diff``): each held to the same URDF edited by hand, to
rigid-body identities, and to the rollout kernels; and their errors."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pinocchio as pin
import pytest

from twolink_pin import Arm, RolloutOptions, simulate
from twolink_pin.exceptions import FrameNotFound, ModelError
from twolink_pin.model.example_robots import FIXED_BASE_ARMS, example_robot_urdf, robots_dir

needs_erd = pytest.mark.skipif(robots_dir() is None, reason="example-robot-data not installed")


def _paper() -> Arm:
    return Arm.paper()


def _ur5() -> Arm:
    return Arm.from_urdf(example_robot_urdf("ur5_robot"))


def _panda() -> Arm:
    return Arm.from_urdf(example_robot_urdf("panda"), locked_joints=list(FIXED_BASE_ARMS["panda"]))


def _states(arm: Arm, seed: int, n: int = 6) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    lo = np.maximum(arm.model.lowerPositionLimit, -np.pi)
    hi = np.minimum(arm.model.upperPositionLimit, np.pi)
    return [(rng.uniform(lo, hi), rng.uniform(-2.0, 2.0, arm.nv)) for _ in range(n)]


def _assert_same_dynamics(a: Arm, b: Arm, seed: int = 0) -> None:
    """M and the bias forces of two arms agree to 1e-12 (relative to the largest entry)."""
    for q, v in _states(a, seed):
        ma, mb = a.mass_matrix(q), b.mass_matrix(q)
        np.testing.assert_allclose(ma, mb, rtol=0, atol=1e-12 * np.abs(mb).max())
        ba = pin.rnea(a.model, a.data, q, v, np.zeros(a.nv))
        bb = pin.rnea(b.model, b.data, q, v, np.zeros(b.nv))
        np.testing.assert_allclose(ba, bb, rtol=0, atol=1e-12 * np.abs(bb).max())


def _hand_payload(text: str, parent: str, mass: float, xyz: str, inertia: str) -> str:
    """The URDF with a payload link added by hand (``inertia``: the six URDF attributes)."""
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
    assert text.rstrip().endswith("</robot>")
    return text.rstrip()[: -len("</robot>")] + snippet


PAYLOAD_CASES = [
    ("paper", "tip"),
    pytest.param("ur5", "tool0", marks=needs_erd),
    pytest.param("panda", "panda_hand_tcp", marks=needs_erd),
]
ARMS = {"paper": _paper, "ur5": _ur5, "panda": _panda}


@pytest.mark.parametrize(("name", "frame"), PAYLOAD_CASES)
def test_payload_equals_the_hand_edited_urdf(name: str, frame: str) -> None:
    arm = ARMS[name]()
    six = 'ixx="0.003" ixy="0.0004" ixz="-0.0002" iyy="0.002" iyz="0.0001" izz="0.0025"'
    inertia = [[0.003, 0.0004, -0.0002], [0.0004, 0.002, 0.0001], [-0.0002, 0.0001, 0.0025]]
    edited = arm.with_payload(0.8, frame, offset=(0.01, -0.02, 0.05), inertia=inertia)
    by_hand = _hand_payload(arm.urdf_text, frame, 0.8, "0.01 -0.02 0.05", six)
    kwargs = {"locked_joints": list(FIXED_BASE_ARMS["panda"])} if name == "panda" else {}
    _assert_same_dynamics(edited, Arm.from_urdf(by_hand, g=arm.gravity_constant, **kwargs))
    point = arm.with_payload(0.8, frame)  # the default: a point mass at the frame
    zero = 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'
    hand_point = _hand_payload(arm.urdf_text, frame, 0.8, "0 0 0", zero)
    _assert_same_dynamics(point, Arm.from_urdf(hand_point, g=arm.gravity_constant, **kwargs))
    assert edited.joint_names == arm.joint_names


@needs_erd
def test_point_mass_payload_adds_m_jt_j_and_its_weight() -> None:
    arm, m = _ur5(), 1.5
    edited = arm.with_payload(m, "tool0", offset=(0.0, 0.03, 0.1))
    fid = edited.frame_id("payload")
    for q, _ in _states(arm, 1):
        jac = pin.computeFrameJacobian(
            edited.model, edited.data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )[:3]
        np.testing.assert_allclose(
            edited.mass_matrix(q), arm.mass_matrix(q) + m * jac.T @ jac, rtol=0, atol=1e-13
        )
        weight = m * arm.gravity_constant * jac[2]
        np.testing.assert_allclose(edited.gravity(q), arm.gravity(q) + weight, atol=1e-12)


def test_paper_payload_at_the_tip_is_from_params_payload() -> None:
    edited = Arm.paper().with_payload(0.5, "tip")
    _assert_same_dynamics(edited, Arm.from_params(payload=0.5))
    assert edited.params is None and edited.urdf_path is None
    assert Arm.paper().with_payload(0.5, "tip_joint").urdf_text == edited.urdf_text  # joint frame


def test_payload_is_a_visible_link_with_unique_names() -> None:
    arm = Arm.paper()
    one = arm.with_payload(0.5, "tip")
    two = one.with_payload(0.2, "link1", offset=(0.1, 0.0, 0.0))
    assert {"payload", "payload_joint"} <= set(one.frame_names)
    assert {"payload_2", "payload_2_joint"} <= set(two.frame_names)
    vis0, vis1, vis2 = arm.visual_model, one.visual_model, two.visual_model
    assert vis0 is not None and vis1 is not None and vis2 is not None
    assert (vis1.ngeoms, vis2.ngeoms) == (vis0.ngeoms + 1, vis0.ngeoms + 2)
    sphere = vis1.geometryObjects[vis1.ngeoms - 1]
    assert type(sphere.geometry).__name__ == "Sphere" and sphere.geometry.radius > 0.01
    assert sphere.meshColor[0] > 0.8 and sphere.meshColor[1] < 0.2  # magenta, not the links'
    q = np.array([0.4, -0.7])
    gdata = vis2.createData()
    pin.forwardKinematics(two.model, two.data, q)
    pin.updateGeometryPlacements(two.model, two.data, vis2, gdata)
    for k, frame in ((vis2.ngeoms - 2, "payload"), (vis2.ngeoms - 1, "payload_2")):
        np.testing.assert_allclose(
            gdata.oMg[k].translation, two.frame_position(q, frame), atol=1e-15
        )  # the sphere is drawn where the payload is
    reloaded = Arm.from_urdf(two.urdf_text)  # the text alone gives the same arm
    _assert_same_dynamics(two, reloaded)


@needs_erd
def test_edits_keep_gravity_damping_armature_and_locked_joints() -> None:
    base = Arm.from_urdf(
        example_robot_urdf("panda"), g=9.81, locked_joints={"panda_finger_joint1": 0.02,
                                                            "panda_finger_joint2": 0.01},
    ).with_damping(np.linspace(0.1, 0.7, 7)).with_armature(np.full(7, 0.05))  # fmt: skip
    edited = base.with_payload(0.8, "panda_hand_tcp").with_link("panda_link4", scale=1.2)
    assert edited.gravity_constant == 9.81 and edited.joint_names == base.joint_names
    np.testing.assert_array_equal(edited.damping, base.damping)
    np.testing.assert_array_equal(edited.armature, base.armature)
    assert Arm.from_urdf(edited.urdf_text, locked_joints=list(FIXED_BASE_ARMS["panda"])).damping[
        3
    ] == pytest.approx(0.4)
    # the fingers stay locked where they were (not at 0): the hand body is unchanged
    body = 6
    np.testing.assert_allclose(
        base.with_link("panda_link4", scale=1.0).dynamic_parameters()[body],
        base.dynamic_parameters()[body],
        rtol=1e-14,
    )
    assert edited.visual_model is not None  # package dirs kept: the meshes load


@needs_erd
def test_with_link_scale_doubles_the_body_and_keeps_its_com() -> None:
    arm = _ur5()
    k = arm.joint_names.index("elbow_joint")  # moves forearm_link alone
    before, after = (
        arm.dynamic_parameters(),
        arm.with_link("forearm_link", scale=2).dynamic_parameters(),
    )
    np.testing.assert_allclose(after[k], 2 * before[k], rtol=1e-14)
    np.testing.assert_allclose(after[k, 1:4] / after[k, 0], before[k, 1:4] / before[k, 0])
    np.testing.assert_array_equal(np.delete(after, k, 0), np.delete(before, k, 0))


@needs_erd
def test_with_link_sets_mass_com_and_inertia_in_the_link_frame() -> None:
    arm = _ur5()
    k = arm.joint_names.index("elbow_joint")
    m, c = 3.0, np.array([0.01, -0.02, 0.2])
    inertia = np.array([[0.05, 0.001, 0.0], [0.001, 0.04, 0.002], [0.0, 0.002, 0.02]])
    edited = arm.with_link("forearm_link", mass=m, com=c, inertia=inertia)
    expected = pin.Inertia(m, c, inertia).toDynamicParameters()
    np.testing.assert_allclose(edited.dynamic_parameters()[k], expected, rtol=1e-14)
    six = arm.with_link("forearm_link", inertia=[0.05, 0.001, 0.0, 0.04, 0.002, 0.02])
    moved = six.with_link("forearm_link", mass=m, com=c)
    _assert_same_dynamics(moved, edited)
    diag = arm.with_link("forearm_link", inertia=[0.05, 0.04, 0.02]).dynamic_parameters()[k]
    assert (diag[5], diag[7], diag[8]) == (0.0, 0.0, 0.0)


def test_an_inertial_with_rpy_is_read_in_the_link_frame() -> None:
    text = Arm.paper().urdf_text.replace(
        """<origin xyz="0.14999999999999999 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0074999999999999997" iyz="0" """
        """izz="0.0074999999999999997"/>""",
        """<origin xyz="0.15 0.01 0" rpy="0.3 -0.2 0.5"/>
      <mass value="1"/>
      <inertia ixx="0.002" ixy="0.0003" ixz="0.0001" iyy="0.006" iyz="-0.0002" izz="0.007"/>""",
        1,
    )
    arm = Arm.from_urdf(text)
    assert 'rpy="0.3 -0.2 0.5"' in text
    rewritten = arm.with_link("link1", mass=1.0)  # rewritten with rpy="0 0 0"
    assert 'rpy="0.3 -0.2 0.5"' not in rewritten.urdf_text
    _assert_same_dynamics(rewritten, arm)
    assert arm.parameter_diff(rewritten) == []


def _random_physical(pi: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Each body scaled by 0.5..2 plus a random point mass: still physical."""
    out = pi * rng.uniform(0.5, 2.0, (len(pi), 1))
    for k in range(len(pi)):
        out[k] += pin.Inertia(
            rng.uniform(0.1, 1.0), rng.uniform(-0.05, 0.05, 3), np.zeros((3, 3))
        ).toDynamicParameters()
    return out


@pytest.mark.parametrize(
    "name", ["paper", pytest.param("ur5", marks=needs_erd), pytest.param("panda", marks=needs_erd)]
)
def test_dynamic_parameters_round_trip(name: str) -> None:
    arm = ARMS[name]()
    pi = arm.dynamic_parameters()
    assert pi.shape == (arm.nv, 10)
    np.testing.assert_array_equal(
        pi[:, 0], [arm.model.inertias[i].mass for i in range(1, arm.nv + 1)]
    )
    same = arm.with_dynamic_parameters(pi)
    assert same.parameter_diff(arm) == []
    target = _random_physical(pi, np.random.default_rng(3))
    edited = arm.with_dynamic_parameters(target)
    got = edited.dynamic_parameters()
    np.testing.assert_allclose(got, target, rtol=0, atol=1e-12 * np.abs(target).max())
    changed = {c.element for c in arm.parameter_diff(edited)}
    assert changed <= set(edited.frame_names) and len(changed) == arm.nv
    if name == "panda":  # links fixed to body 7 keep their inertials; panda_link7 takes the rest
        assert "panda_link7" in changed and not changed & {"panda_hand", "panda_leftfinger"}


def test_parameter_diff_lists_what_changed() -> None:
    arm = Arm.paper()
    assert arm.parameter_diff(arm) == [] and arm.parameter_diff(arm.copy()) == []
    loaded = arm.with_payload(0.4, "tip", offset=(0.02, 0.0, 0.0))
    (record,) = arm.parameter_diff(loaded)
    assert (record.element, record.parameter, record.value) == ("payload", "payload", None)
    assert record.other == {
        "frame": "tip", "offset": [0.02, 0.0, 0.0], "mass": 0.4, "com": [0.0, 0.0, 0.0],
        "inertia": [0.0] * 6,
    }  # fmt: skip
    assert loaded.parameter_diff(arm)[0].value == record.other
    changed = arm.with_link("link2", scale=1.5).with_damping([0.0, 0.2]).with_armature([0.01, 0.0])
    got = {(c.element, c.parameter): (c.value, c.other) for c in arm.parameter_diff(changed)}
    assert set(got) == {
        ("link2", "mass"), ("link2", "inertia"), ("joint2", "damping"), ("joint1", "armature"),
    }  # fmt: skip
    assert got["link2", "mass"] == (1.0, 1.5) and got["joint2", "damping"] == (0.0, 0.2)
    json.dumps([c.to_dict() for c in arm.parameter_diff(changed)])  # JSON-ready
    other_g = Arm.from_urdf(arm.urdf_text, g=3.7)
    assert [(c.element, c.parameter) for c in arm.parameter_diff(other_g)] == [("arm", "g")]


def test_with_damping_is_written_into_the_urdf() -> None:
    arm = Arm.paper().with_damping([0.3, 0.1])
    np.testing.assert_array_equal(arm.damping, [0.3, 0.1])
    np.testing.assert_array_equal(Arm.from_urdf(arm.urdf_text).damping, [0.3, 0.1])
    q, v, tau = np.array([0.2, -0.4]), np.array([1.0, -2.0]), np.array([0.5, 0.1])
    expected = Arm.from_params(damping=(0.3, 0.1)).forward_dynamics(q, v, tau)
    np.testing.assert_allclose(arm.forward_dynamics(q, v, tau), expected, rtol=1e-13)


@needs_erd
def test_armature_is_in_m_forward_dynamics_linearization_and_the_kernel() -> None:
    arm = _ur5().with_damping(np.full(6, 0.2))
    armature = np.array([0.3, 0.3, 0.2, 0.05, 0.05, 0.02])
    rotor = arm.with_armature(armature)
    np.testing.assert_array_equal(rotor.armature, armature)
    assert arm.parameter_diff(rotor)[0].parameter == "armature"
    for q, v in _states(arm, 4):
        mass = arm.mass_matrix(q) + np.diag(armature)
        np.testing.assert_allclose(rotor.mass_matrix(q), mass, rtol=0, atol=1e-14)
        tau = np.linspace(-1.0, 1.0, 6)
        bias = pin.rnea(arm.model, arm.data, q, v, np.zeros(6)) + arm.damping * v
        np.testing.assert_allclose(
            rotor.forward_dynamics(q, v, tau), np.linalg.solve(mass, tau - bias), atol=1e-10
        )
        _, b_mat = rotor.linearize(q, v, tau)
        np.testing.assert_allclose(b_mat[6:], np.linalg.inv(mass), atol=1e-10)
    t = np.arange(400)[:, None] * 1e-3
    u = rotor.gravity(np.zeros(6)) + 2.0 * np.sin(8.0 * t + np.arange(6))
    fast = simulate(rotor, u, 1e-3, options=RolloutOptions(method="numba"))
    slow = simulate(rotor, u, 1e-3, options=RolloutOptions(method="pinocchio"))
    plain = simulate(arm, u, 1e-3, options=RolloutOptions(method="numba"))
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12)
    assert np.abs(fast.q - plain.q).max() > 1e-6  # the kernel does use the armature


def test_bad_edits_name_what_is_wrong() -> None:
    arm = Arm.paper()
    with pytest.raises(ModelError, match=r"mass: expected a value >= 0, got -1"):
        arm.with_payload(-1.0, "tip")
    with pytest.raises(ModelError, match=r"mass: expected a finite number, got nan"):
        arm.with_payload(float("nan"), "tip")
    with pytest.raises(FrameNotFound, match=r"frame 'hand' not found; valid frames: .*link1.*tip"):
        arm.with_payload(1.0, "hand")
    with pytest.raises(ModelError, match=r"offset: expected shape \(3,\), got shape \(2,\)"):
        arm.with_payload(1.0, "tip", offset=(0.0, 0.1))
    with pytest.raises(ModelError, match=r"link 'payload': inertia is not positive semi-definite"):
        arm.with_payload(1.0, "tip", inertia=[0.01, -0.01, 0.01])
    with pytest.raises(ModelError, match=r"link 'payload': inertia violates the triangle"):
        arm.with_payload(1.0, "tip", inertia=[0.01, 0.01, 0.05])
    with pytest.raises(ModelError, match=r"inertia: expected a symmetric 3x3 matrix"):
        arm.with_payload(1.0, "tip", inertia=[[1, 0.1, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ModelError, match=r"inertia: expected a 3x3 matrix, 6 numbers"):
        arm.with_link("link1", inertia=[1.0, 2.0])
    with pytest.raises(
        ModelError, match=r"link 'forearm' not found; valid links: base_link, link1"
    ):
        arm.with_link("forearm", scale=2.0)
    with pytest.raises(ModelError, match=r"link 'link1': mass must be >= 0 \[kg\], got -2"):
        arm.with_link("link1", mass=-2.0)
    with pytest.raises(ModelError, match=r"link 'link1': mass: expected a finite number"):
        arm.with_link("link1", mass=float("nan"))
    with pytest.raises(ModelError, match=r"link 'link1': scale: expected a value >= 0, got -1"):
        arm.with_link("link1", scale=-1.0)
    with pytest.raises(ModelError, match=r"give scale, or mass and inertia, not both"):
        arm.with_link("link1", scale=2.0, mass=1.0)
    with pytest.raises(ModelError, match=r"give mass, com, inertia or scale"):
        arm.with_link("link1")
    with pytest.raises(
        ModelError, match=r"joint 'joint2' moves links \['link2', 'tip'\] that have no mass"
    ):
        arm.with_link("link2", scale=0.0)
    with pytest.raises(ModelError, match=r"damping: expected values >= 0, got 'joint2' -0.1"):
        arm.with_damping([0.0, -0.1])
    with pytest.raises(ModelError, match=r"armature: expected shape \(2,\), got shape \(3,\)"):
        arm.with_armature([0.0, 0.1, 0.2])
    with pytest.raises(ModelError, match=r"armature: expected finite values"):
        arm.with_armature([0.0, float("inf")])
    pi = arm.dynamic_parameters()
    with pytest.raises(ModelError, match=r"pi: expected shape \(2, 10\), got shape \(2, 9\)"):
        arm.with_dynamic_parameters(pi[:, :9])
    bad = pi.copy()
    bad[1, 0] = -1.0
    with pytest.raises(ModelError, match=r"pi\[1\] \(body of joint 'joint2'\): link 'link2'"):
        arm.with_dynamic_parameters(bad)
    bad = pi.copy()
    bad[0, 4] = 10.0  # Ixx about the origin far above Iyy + Izz
    with pytest.raises(ModelError, match=r"pi\[0\].*triangle inequality"):
        arm.with_dynamic_parameters(bad)
    with pytest.raises(ModelError, match=r"other: expected an Arm, got str"):
        arm.parameter_diff("arm")  # type: ignore[arg-type]


def test_a_main_link_that_cannot_take_the_difference_is_named() -> None:
    arm = Arm.paper().with_payload(2.0, "tip")  # body 2: link2 (1 kg) + payload (2 kg)
    pi = arm.dynamic_parameters()
    pi[1] *= 0.5  # 1.5 kg in all, but the payload alone has 2 kg
    with pytest.raises(ModelError, match=r"the links fixed to 'link2' carry 2 kg.*'link2'"):
        arm.with_dynamic_parameters(pi)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        arm.with_payload(0.1, "link1")  # an edit warns about nothing new


def test_a_scalar_damping_or_armature_applies_to_every_joint() -> None:
    arm = Arm.paper()
    np.testing.assert_array_equal(arm.with_armature(0.01).armature, [0.01, 0.01])
    np.testing.assert_array_equal(arm.with_damping(0.2).damping, [0.2, 0.2])
    with pytest.raises(ModelError, match=r"armature: expected values >= 0"):
        arm.with_armature(-1.0)
