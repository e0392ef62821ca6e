"""Bad URDFs are rejected with a ModelError naming the link or joint, before Pinocchio parses."""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from twolink_pin.exceptions import ModelError, ModelWarning, TwoLinkError
from twolink_pin.model import urdf_template
from twolink_pin.model.arm import Arm
from twolink_pin.model.urdf_prepare import CONTINUOUS_LIMIT, prepare_urdf

GOOD = urdf_template.render(payload=0.2)


def _edit(xpath: str, **attrs: str) -> str:
    root = ET.fromstring(GOOD)
    el = root.find(xpath)
    assert el is not None, xpath
    for key, value in attrs.items():
        el.set(key, value)
    return ET.tostring(root, encoding="unicode")


def _remove(parent_xpath: str, child: str) -> str:
    root = ET.fromstring(GOOD)
    parent = root.find(parent_xpath)
    assert parent is not None
    el = parent.find(child)
    assert el is not None
    parent.remove(el)
    return ET.tostring(root, encoding="unicode")


BAD = {
    "not-xml": (GOOD[:200], r"does not parse as XML"),
    "not-robot": ("<world/>", r"root element must be <robot>, got <world>"),
    "planar": (
        _edit("joint[@name='joint2']", type="planar"),
        r"joint 'joint2' has type 'planar'; only revolute, continuous, prismatic and fixed",
    ),
    "floating": (_edit("joint[@name='joint1']", type="floating"), r"joint 'joint1'.*'floating'"),
    "unknown-type": (_edit("joint[@name='joint1']", type="hinge"), r"unknown joint type 'hinge'"),
    "negative-mass": (_edit("link[@name='link2']/inertial/mass", value="-1"), r"'link2'.*negat"),
    "nan-mass": (_edit("link[@name='link1']/inertial/mass", value="nan"), r"'link1' mass.*fin"),
    "not-psd": (
        _edit("link[@name='link1']/inertial/inertia", ixx="0.01", ixy="0.02", iyy="0.01"),
        r"link 'link1'.*not positive semi-definite",
    ),
    "triangle": (
        _edit("link[@name='link2']/inertial/inertia", ixx="1", iyy="0.1", izz="0.1"),
        r"link 'link2'.*triangle inequality",
    ),
    "missing-inertia": (_remove("link[@name='link1']/inertial", "inertia"), r"'link1'.*<inert"),
    "bad-origin": (
        _edit("joint[@name='joint2']/origin", xyz="0.3 0"),
        r"joint 'joint2' origin xyz: expected 3",
    ),
    "zero-axis": (_edit("joint[@name='joint1']/axis", xyz="0 0 0"), r"joint 'joint1': axis"),
    "no-limit": (_remove("joint[@name='joint1']", "limit"), r"'joint1'.*needs a <limit>"),
    "missing-parent": (
        _edit("joint[@name='joint2']/parent", link="nowhere"),
        r"joint 'joint2': parent link 'nowhere' is not defined",
    ),
    "negative-damping": (
        _edit("joint[@name='joint2']/dynamics", damping="-0.1"),
        r"joint 'joint2': negative damping",
    ),
    "mimic": (
        GOOD.replace(
            '<joint name="joint2" type="revolute">',
            '<joint name="joint2" type="revolute"><mimic joint="joint1" multiplier="2"/>',
        ),
        r"joint 'joint2' mimics joint 'joint1' \(<mimic>\).*wrong dynamics; lock it with "
        r"locked_joints=\['joint2'\]",
    ),
    "lower-above-upper": (
        _edit("joint[@name='joint1']/limit", lower="1", upper="-1"),
        r"joint 'joint1': limit lower=1 is above upper=-1; expected lower <= upper",
    ),
    "negative-radius": (
        GOOD.replace('radius="0.016"', 'radius="-0.016"'),
        r"link 'link2' visual: <cylinder> radius='-0.016'; expected a value > 0 \[m\]",
    ),
    "zero-length": (
        GOOD.replace('radius="0.02" length="0.29999999999999999"', 'radius="0.02" length="0"'),
        r"link 'link1' visual: <cylinder> length='0'; expected a value > 0",
    ),
    "zero-box": (
        GOOD.replace('<box size="0.06 0.06 0.06"/>', '<box size="0.06 0 0.06"/>'),
        r"link 'base_link' visual: <box> size='0.06 0 0.06'; expected sizes > 0",
    ),
    "negative-sphere": (
        GOOD.replace('<box size="0.06 0.06 0.06"/>', '<sphere radius="-1"/>'),
        r"link 'base_link' visual: <sphere> radius='-1'; expected a value > 0",
    ),
    "zero-mesh-scale": (
        GOOD.replace('<box size="0.06 0.06 0.06"/>', '<mesh filename="b.stl" scale="1 0 1"/>'),
        r"link 'base_link' visual: <mesh> scale='1 0 1'; expected non-zero scales",
    ),
    "two-roots": (
        GOOD.replace("</robot>", '<link name="stray"/></robot>'),
        r"one tree: found 2 roots",
    ),
    "no-movable": (
        _edit("joint[@name='joint1']", type="fixed").replace(
            '<joint name="joint2" type="revolute"', '<joint name="joint2" type="fixed"'
        ),
        r"no movable joint",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_urdf_raises_model_error(case: str) -> None:
    text, match = BAD[case]
    with pytest.raises(ModelError, match=match):
        prepare_urdf(text)
    with pytest.raises(ModelError, match=match):
        Arm.from_urdf(text)


def test_model_error_is_a_value_error_naming_the_element() -> None:
    text, _ = BAD["negative-mass"]
    with pytest.raises(ValueError) as info:
        Arm.from_urdf(text)
    assert isinstance(info.value, ModelError)
    assert info.value.element == "link2"


def test_massless_moving_subtree_is_singular() -> None:
    massless = (
        GOOD.replace('<mass value="1"/>', '<mass value="0"/>')
        .replace('iyy="0.0074999999999999997"', 'iyy="0"')
        .replace('izz="0.0074999999999999997"', 'izz="0"')
    )
    no_payload = massless.replace('<mass value="0.20000000000000001"/>', '<mass value="0"/>')
    with pytest.raises(ModelError, match=r"joint 'joint1' moves links .* no mass"):
        prepare_urdf(no_payload)


def test_point_mass_on_the_axis_is_singular_after_parsing() -> None:
    # link 1 has mass, but joint 2 moves only a point mass lying on its own axis
    text = urdf_template.render(l2=0.3).replace(
        '<origin xyz="0.14999999999999999 0 0" rpy="0 0 0"/>\n      <mass value="1"/>\n'
        '      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0074999999999999997" iyz="0" '
        'izz="0.0074999999999999997"/>\n    </inertial>\n    <visual>\n      <origin '
        'xyz="0.14999999999999999 0 0" rpy="0 1.5707963267948966 0"/>\n      <geometry>'
        '<cylinder radius="0.016"',
        '<origin xyz="0 0 0" rpy="0 0 0"/>\n      <mass value="1"/>\n'
        '      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>\n    </inertial>\n'
        '    <visual>\n      <origin xyz="0.14999999999999999 0 0" rpy="0 1.5707963267948966 '
        '0"/>\n      <geometry><cylinder radius="0.016"',
    )
    assert text != urdf_template.render()
    with pytest.raises(
        ModelError, match=r"mass matrix is singular.*joint 'joint2' moves no inertia"
    ) as info:
        Arm.from_urdf(text)
    assert info.value.element == "joint2"


def test_massless_fixed_frames_are_fine() -> None:
    text = GOOD.replace(
        "</robot>",
        '<link name="tool"/><joint name="tool_joint" type="fixed"><parent link="tip"/>'
        '<child link="tool"/><origin xyz="0.05 0 0"/></joint></robot>',
    )
    arm = Arm.from_urdf(text)
    assert "tool" in arm.frame_names
    assert arm.nv == 2


def test_continuous_joints_become_wide_revolute() -> None:
    text = _remove("joint[@name='joint1']", "limit").replace(
        '<joint name="joint1" type="revolute"', '<joint name="joint1" type="continuous"'
    )
    prepared = prepare_urdf(text)
    joint = ET.fromstring(prepared).find("joint[@name='joint1']")
    assert joint is not None and joint.get("type") == "revolute"
    arm = Arm.from_urdf(text)
    assert arm.nq == arm.nv == 2
    assert arm.model.upperPositionLimit[0] == CONTINUOUS_LIMIT
    reference = Arm.from_params(payload=0.2)
    q = np.array([0.3, -0.4])
    np.testing.assert_allclose(arm.mass_matrix(q), reference.mass_matrix(q), rtol=1e-14)


def test_visuals_are_stripped_for_the_dynamics_only() -> None:
    dynamics = ET.fromstring(prepare_urdf(GOOD))
    assert dynamics.find("link/visual") is None
    assert len(dynamics.findall("joint")) == 3
    visuals = ET.fromstring(prepare_urdf(GOOD, keep_visuals=True))
    assert len(visuals.findall("link/visual")) == 3


def test_malformed_visual_leaves_dynamics_usable() -> None:
    text = GOOD.replace('<box size="0.06 0.06 0.06"/>', '<box size="0.06 0.06"/>')
    arm = Arm.from_urdf(text)
    np.testing.assert_array_equal(arm.gravity([0.1, 0.2]), Arm.from_urdf(GOOD).gravity([0.1, 0.2]))
    with pytest.warns(UserWarning, match=r"link 'base_link' visual: <box> size='0.06 0.06'"):
        assert arm.visual_model is None
    assert arm.visual_model_error is not None and "box" in arm.visual_model_error


def test_a_locked_mimic_joint_is_fine() -> None:
    text, _ = BAD["mimic"]
    arm = Arm.from_urdf(text, locked_joints=["joint2"])
    assert arm.joint_names == ["joint1"]
    assert "mimic" not in prepare_urdf(text, locked=["joint2"])


def test_equal_limits_and_mirrored_meshes_are_fine() -> None:
    equal = prepare_urdf(_edit("joint[@name='joint1']/limit", lower="0.5", upper="0.5"))
    assert 'lower="0.5"' in equal and 'upper="0.5"' in equal
    assert Arm.from_urdf(equal).nv == 2
    mirrored = GOOD.replace(
        '<box size="0.06 0.06 0.06"/>', '<mesh filename="b.stl" scale="-1 1 1"/>'
    )
    assert "b.stl" in prepare_urdf(mirrored, keep_visuals=True)


def test_coulomb_friction_is_warned_about() -> None:
    text = _edit("joint[@name='joint2']/dynamics", friction="0.5")
    with pytest.warns(
        ModelWarning,
        match=r"joint friction is ignored: the dynamics model viscous damping only, not the "
        r"Coulomb friction of <dynamics friction=\.\.\.> \[N m\]: 'joint2' 0\.5$",
    ) as record:
        arm = Arm.from_urdf(text)
    assert len(record) == 1 and record[0].filename == __file__  # points at the caller
    assert isinstance(record[0].message, TwoLinkError)
    np.testing.assert_array_equal(arm.gravity([0.1, 0.2]), Arm.from_urdf(GOOD).gravity([0.1, 0.2]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Arm.from_urdf(GOOD)  # friction="0": no warning
        Arm.from_urdf(text, locked_joints=["joint2"])  # a locked joint's friction is moot


def test_locked_joint_names_must_exist() -> None:
    with pytest.raises(ModelError, match=r"locked_joints: no joint named 'finger'; joints: "):
        Arm.from_urdf(GOOD, locked_joints=["finger"])


def test_locking_a_prismatic_joint_removes_it() -> None:
    text = _edit("joint[@name='joint2']", type="prismatic")
    arm = Arm.from_urdf(text, locked_joints={"joint2": 0.0})
    assert arm.nv == 1 and arm.joint_names == ["joint1"]


def test_locking_a_revolute_joint_at_a_value() -> None:
    full = Arm.from_params()
    arm = Arm.from_urdf(full.urdf_text, g=9.8, locked_joints={"joint2": 0.5})
    assert arm.nv == 1
    q1 = 0.2
    tip_full = full.frame_position(np.array([q1, 0.5]), "tip")
    np.testing.assert_allclose(arm.frame_position(np.array([q1]), "tip"), tip_full, atol=1e-14)


_FUZZ_VALUES = ["", "nan", "-1", "abc", "1 2", "1e400", "0", "0 0 0", "continuous", "fixed"]
_FUZZ_VALUES += ["prismatic", "link1", "base_link", "joint1", "-inf", "3.5"]


def _mutate(text: str, rng: np.random.Generator) -> str:
    root = ET.fromstring(text)
    parents = {child: parent for parent in root.iter() for child in parent}
    for _ in range(int(rng.integers(1, 4))):
        elements = list(root.iter())
        el = elements[int(rng.integers(len(elements)))]
        action = rng.random()
        if action < 0.25 and el in parents and el in list(parents[el]):
            parents[el].remove(el)
        elif el.attrib:
            key = list(el.attrib)[int(rng.integers(len(el.attrib)))]
            if action < 0.8:
                el.set(key, _FUZZ_VALUES[int(rng.integers(len(_FUZZ_VALUES)))])
            else:
                del el.attrib[key]
    return ET.tostring(root, encoding="unicode")


@pytest.mark.filterwarnings("ignore::twolink_pin.exceptions.ModelWarning")  # mutants may warn
def test_mutated_urdfs_fail_in_python_never_in_pinocchio() -> None:
    """Random edits of valid URDFs: either a model or our ModelError, never the C++ parser's."""
    from twolink_pin.model.example_robots import example_robot_urdf

    bases = [GOOD, example_robot_urdf("double_pendulum_continuous").read_text(encoding="utf-8")]
    rng = np.random.default_rng(1234)
    outcomes = {"loaded": 0, "rejected": 0}
    for trial in range(300):
        text = _mutate(bases[trial % len(bases)], rng)
        try:
            arm = Arm.from_urdf(text)
        except ModelError as exc:
            assert "Pinocchio's parser rejected it" not in str(exc), str(exc)
            outcomes["rejected"] += 1
        else:
            assert np.isfinite(arm.linearize(np.zeros(arm.nv))[0]).all()
            outcomes["loaded"] += 1
    assert min(outcomes.values()) > 30, outcomes
