"""Arm.from_urdf on hostile sources (issue 14): every class ends in a ModelError naming the
argument, link or joint, or in a loaded arm; never a bare UnicodeDecodeError, RecursionError,
OSError, LinAlgError or MemoryError."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from twolink_pin import Arm
from twolink_pin.exceptions import ModelError, ModelWarning, VisualGeometryWarning
from twolink_pin.model import model_bounds
from twolink_pin.model.resources import bundled_urdf_path

GOOD = bundled_urdf_path().read_text(encoding="utf-8")
DECL = '<?xml version="1.0"?>'
J2_ORIGIN = '<origin xyz="0.29999999999999999 0 0" rpy="0 0 0"/>\n    <axis'


def _chain(n: int) -> str:
    """A valid chain of ``n`` revolute joints."""
    inertial = (
        '<inertial><origin xyz="0.05 0 0"/><mass value="1"/>'
        '<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>'
    )
    links = ['<link name="base"/>'] + [f'<link name="l{i}">{inertial}</link>' for i in range(n)]
    joints = [
        f'<joint name="j{i}" type="revolute"><parent link="{"base" if i == 0 else f"l{i - 1}"}"/>'
        f'<child link="l{i}"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-3" upper="3" effort="10" velocity="10"/></joint>'
        for i in range(n)
    ]
    return '<robot name="chain">' + "".join(links + joints) + "</robot>"


# ------------------------------------------------------------------ encodings
def test_a_latin1_file_is_decoded_as_declared(tmp_path: Path) -> None:
    text = GOOD.replace(DECL, '<?xml version="1.0" encoding="ISO-8859-1"?>')
    text = text.replace('"tip"', '"tip_\xe9"')
    path = tmp_path / "latin.urdf"
    path.write_bytes(text.encode("latin-1"))
    arm = Arm.from_urdf(path)
    assert "tip_\xe9" in arm.frame_names
    assert 'encoding="' not in arm.urdf_text.splitlines()[0]  # a str has no encoding
    # the text written back as UTF-8 reads the same
    again = tmp_path / "again.urdf"
    again.write_text(arm.urdf_text, encoding="utf-8")
    assert "tip_\xe9" in Arm.from_urdf(again).frame_names


@pytest.mark.parametrize("codec", ["utf-16", "utf-16-le", "utf-16-be", "utf-8-sig"])
def test_utf16_and_bom_files_load(tmp_path: Path, codec: str) -> None:
    enc = "UTF-8" if codec == "utf-8-sig" else "UTF-16"
    text = GOOD.replace(DECL, f'<?xml version="1.0" encoding="{enc}"?>')
    path = tmp_path / "a.urdf"
    path.write_bytes(text.encode(codec))
    assert Arm.from_urdf(path).joint_names == ["joint1", "joint2"]
    assert Arm.from_urdf(path.read_bytes()).joint_names == ["joint1", "joint2"]  # bytes source


def test_stray_bytes_name_the_file_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "stray.urdf"
    path.write_bytes(GOOD.encode().replace(b'name="tip"', b'name="tip\xff\xfe"'))
    with pytest.raises(ModelError, match=r"^URDF does not parse as XML \(file '.*stray\.urdf'\):"
                       r" not well-formed \(invalid token\): line \d+, column \d+$"):  # fmt: skip
        Arm.from_urdf(path)


def test_an_unknown_declared_encoding_is_a_model_error(tmp_path: Path) -> None:
    path = tmp_path / "x.urdf"
    path.write_bytes(GOOD.replace(DECL, '<?xml version="1.0" encoding="klingon"?>').encode())
    with pytest.raises(ModelError, match=r"^URDF does not parse as XML \(file .*klingon"):
        Arm.from_urdf(path)


# ------------------------------------------------------------------ structure and strings
def test_xml_nested_2000_deep_is_refused() -> None:
    deep = "<a>" * 2000 + "</a>" * 2000
    text = GOOD.replace('<link name="tip"/>', f'<link name="tip">{deep}</link>')
    with pytest.raises(ModelError, match=r"^URDF nests XML elements more than 100 levels deep "
                       r"\(a URDF needs about 6\): <a> at level 101$"):  # fmt: skip
        Arm.from_urdf(text)


def test_a_long_string_that_is_neither_path_nor_xml() -> None:
    with pytest.raises(ModelError, match=r"^source: expected a URDF file path or XML text "
                       r"\(starting with '<'\), got a 5000-character string 'xxx.*\.\.\.' \(5000 "
                       r"characters\), which is neither \(File name too long\)$"):  # fmt: skip
        Arm.from_urdf("x" * 5000)


def test_bom_prefixed_text_loads() -> None:
    arm = Arm.from_urdf("\ufeff" + GOOD)
    assert arm.nv == 2 and not arm.urdf_text.startswith("\ufeff")


def test_a_lone_surrogate_is_a_model_error() -> None:
    text = GOOD.replace('name="tip"', 'name="tip\udcff"')
    with pytest.raises(ModelError, match=r"^URDF text holds '\\udcff' at index \d+, a lone "
                       r"surrogate \(not valid Unicode\)"):  # fmt: skip
        Arm.from_urdf(text)
    with pytest.raises(ModelError, match=r"^source: URDF file not found: 'a\\udcffb'$"):
        Arm.from_urdf("a\udcffb")


# ------------------------------------------------------------------ bounded values
@pytest.mark.parametrize(
    ("old", "new", "joint"),
    [(J2_ORIGIN, J2_ORIGIN.replace("0.29999999999999999", "1e200"), "joint2"),
     ('<origin xyz="0 0 0" rpy="0 0 0"/>\n    <axis', '<origin xyz="0 -1e200 0"/>\n    <axis',
      "joint1")],
)  # fmt: skip
def test_an_absurd_joint_origin_names_that_joint(old: str, new: str, joint: str) -> None:
    assert old in GOOD
    with pytest.raises(ModelError, match=rf"^joint '{joint}' origin xyz: expected a value <= "
                       r"10000 \[m\] in magnitude, got -?1e\+200") as info:  # fmt: skip
        Arm.from_urdf(GOOD.replace(old, new))
    assert info.value.element == joint


def test_an_absurd_inertial_origin_names_the_link() -> None:
    text = GOOD.replace('<origin xyz="0.14999999999999999 0 0" rpy="0 0 0"/>\n      <mass',
                        '<origin xyz="0 0 3e5"/>\n      <mass', 1)  # fmt: skip
    with pytest.raises(ModelError, match=r"^link 'link1' inertial origin xyz: expected a value "
                       r"<= 10000 \[m\]"):  # fmt: skip
        Arm.from_urdf(text)


def test_overflowing_axis_is_refused() -> None:
    text = GOOD.replace('<axis xyz="0 -1 0"/>', '<axis xyz="0 -1e300 1e300"/>', 1)
    with pytest.raises(ModelError, match=r"^joint 'joint1': axis xyz='0 -1e300 1e300' cannot "
                       r"be normalised"):  # fmt: skip
        Arm.from_urdf(text)


def test_too_long_a_chain_is_refused_quickly_and_a_long_one_loads() -> None:
    with pytest.raises(ModelError, match=r"^URDF has 400 movable joints \(not fixed, not "
                       r"locked\); at most 100 are supported"):  # fmt: skip
        Arm.from_urdf(_chain(400))
    with pytest.raises(ModelError, match=r"^URDF has 1001 <link> elements; at most 1000$"):
        Arm.from_urdf(_chain(1000))
    arm = Arm.from_urdf(_chain(model_bounds.MAX_JOINTS))
    assert arm.nv == 100
    assert np.isfinite(arm.forward_dynamics(np.zeros(100), np.zeros(100), np.zeros(100))).all()


def test_the_arm_reuses_the_loaders_data(monkeypatch: pytest.MonkeyPatch) -> None:
    """One pin.Data per load (each is O(nv^3) in memory), handed from the loader to the arm."""
    from twolink_pin.model import arm as arm_module

    built = []
    real = arm_module.build_model

    def spy(*args: object, **kwargs: object) -> object:
        built.append(real(*args, **kwargs))  # type: ignore[arg-type]
        return built[-1]

    monkeypatch.setattr(arm_module, "build_model", spy)
    arm = Arm.from_urdf(GOOD)
    assert len(built) == 1 and arm.data is built[0].data
    assert arm.copy().data is not arm.data


@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.0, np.inf]])
def test_nan_damping_is_a_model_error(bad: list[float]) -> None:
    with pytest.raises(ModelError, match=r"^damping: expected finite values of shape \(2,\), got"
                       r" \[(nan, 0|0, inf)\] \(non-finite at index [01]\)$") as info:  # fmt: skip
        Arm.from_urdf(GOOD, damping=bad)
    assert info.value.argument == "damping"


@pytest.mark.parametrize(("key", "unit"), [("effort", "N m"), ("velocity", "rad/s")])
def test_negative_effort_or_velocity_limit_names_the_joint(key: str, unit: str) -> None:
    text = GOOD.replace(f'{key}="1000"', f'{key}="-5"', 3)  # joint1 gets both, joint2 one
    with pytest.raises(ModelError, match=rf"^joint 'joint1': limit {key}=-5 is negative; "
                       rf"expected a value >= 0 \[{unit}\]$") as info:  # fmt: skip
        Arm.from_urdf(text)
    assert info.value.element == "joint1"


def test_a_50_mb_attribute_is_cut_in_the_message() -> None:
    huge = "9" * 50_000_000
    with pytest.raises(ModelError, match=r"^link 'link1' mass: expected 1 finite numbers, got "
                       r"'9{50,60}\.\.\.' \(50000000 characters\)$") as info:  # fmt: skip
        Arm.from_urdf(GOOD.replace('<mass value="1"/>', f'<mass value="{huge}"/>', 1))
    assert len(str(info.value)) < 200
    long_name = "n" * 100_000
    with pytest.raises(ModelError, match=r"^link name 'n+\.\.\.' \(100000 characters\) is too "
                       r"long \(at most 256 characters\)$") as info:  # fmt: skip
        Arm.from_urdf(GOOD.replace('name="tip"', f'name="{long_name}"'))
    assert len(str(info.value)) < 200


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"damping": [1e308, 0.0]}, r"^damping: expected a value <= 1e\+09 \[N m s/rad\] in "
      r"magnitude, got 1e\+308"),
     ({"g": 1e308}, r"^g: expected a value <= 1e\+06 \[m/s\^2\] in magnitude, got 1e\+308")],
)  # fmt: skip
def test_huge_damping_or_gravity_is_refused(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ModelError, match=match):
        Arm.from_urdf(GOOD, **kwargs)  # type: ignore[arg-type]
    with pytest.raises(ModelError, match=match.replace("damping", r"damping\[0\]")):
        Arm.from_params(**kwargs)  # type: ignore[arg-type]


def test_huge_urdf_damping_names_the_joint() -> None:
    text = GOOD.replace('damping="0"', 'damping="1e300"', 1)
    with pytest.raises(ModelError, match=r"^joint 'joint1' damping: expected a value <= 1e\+09"):
        Arm.from_urdf(text)


def test_the_largest_bounds_keep_forward_dynamics_finite() -> None:
    arm = Arm.from_urdf(GOOD, g=model_bounds.MAX_GRAVITY, damping=[model_bounds.MAX_DAMPING] * 2)
    acc = arm.forward_dynamics([0.3, -0.2], [1.0, -1.0], [5.0, 5.0])
    assert np.isfinite(acc).all()
    assert np.isfinite(arm.linearize([0.3, -0.2])[0]).all()


def test_values_far_apart_in_scale_are_refused_after_parsing() -> None:
    # each number finite and in range; the acceleration D v / M is not
    with pytest.raises(ModelError, match=r"^the model's acceleration at v = 1 rad/s, tau = 0 "
                       r"\[rad/s\^2\] is not finite at the neutral configuration \(joint "
                       r"'joint2'\): its masses .* are too far apart in scale$"):  # fmt: skip
        Arm.from_params(m1=1e-300, m2=1e-300, damping=(1e9, 1e9))
    match = r"^mass matrix is not finite at the neutral configuration \(M\[0, 0\] = nan "
    with pytest.raises(ModelError, match=match + r"\[kg m\^2\], joint 'joint1'\)"):
        Arm.from_params(m1=1e300, m2=1e300)


def test_zero_mass_with_inertia_warns_and_loads() -> None:
    text = GOOD.replace('<mass value="1"/>', '<mass value="0"/>', 1)
    match = r"^links with zero mass but a non-zero inertia \(no body has that; Pinocchio "
    with pytest.warns(ModelWarning, match=match + r"takes the inertia as given\): 'link1'$"):
        arm = Arm.from_urdf(text)
    assert arm.nv == 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Arm.from_urdf(GOOD)  # the bundled arm: no warning


def test_a_joint_locked_twice_is_a_model_error() -> None:
    # found by the fuzz corpus: Pinocchio's "Several frames match the filter" ValueError
    with pytest.raises(ModelError, match=r"^locked_joints: expected each joint once, got "
                       r"'joint2' twice$") as info:  # fmt: skip
        Arm.from_urdf(GOOD, locked_joints=["joint2", "joint2"])
    assert info.value.argument == "locked_joints"


# -- issue 19: counts bounded before the tree is built; the viewer's geometry within a budget ---


def test_too_many_attributes_or_elements_are_refused_before_parsing() -> None:
    text = Arm.paper().urdf_text
    attrs = " ".join(f'a{i}="1"' for i in range(100_000))
    with pytest.raises(ModelError, match=r"^URDF element <link> has 100001 attributes, more than"):
        Arm.from_urdf(text.replace('<link name="link1"', f'<link {attrs} name="link1"', 1))
    many = "<!-- -->" + "<x/>" * 200_001
    with pytest.raises(ModelError, match=r"^URDF has more than 200000 XML elements"):
        Arm.from_urdf(text.replace("</robot>", many + "</robot>", 1))


def test_too_many_visuals_get_no_visual_model_and_a_warning() -> None:
    text = Arm.paper().urdf_text
    box = '<visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>' * 600
    arm = Arm.from_urdf(text.replace('<link name="link2">', '<link name="link2">' + box, 1))
    with pytest.warns(VisualGeometryWarning, match=r"more than the 500 whose geometry is built"):
        assert arm.visual_model is None
    assert arm.nv == 2  # the dynamics are fine


def test_an_edit_that_breaks_the_arm_names_the_edit() -> None:
    arm = Arm.paper()
    with pytest.raises(ModelError, match=r"mass matrix is ill-conditioned") as info:
        arm.with_payload(1e30, "link2")
    assert info.value.argument == "mass"
    with pytest.raises(ModelError, match=r"gravity torque \[N m\] is not finite") as info:
        arm.with_link("link2", scale=1e308)
    assert info.value.argument == "scale"
    from twolink_pin import ILCSetup

    with pytest.raises(ModelError, match=r"^mass matrix is ill-conditioned") as info:
        ILCSetup(true_params={"m1": 1e308}).arms()
    assert info.value.argument == "true_params"
