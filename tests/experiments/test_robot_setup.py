"""ILCSetup on any arm: robots by name or path, edit specs, default moves, the designed PD loop,
the sampled-loop diagnosis, reference files and the scaled model-based weight."""

from __future__ import annotations

import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from twolink_pin.exceptions import InputError, ModelError
from twolink_pin.experiments.setup import GOAL, Q0, ILCSetup, LawSpec
from twolink_pin.learning.feedback_design import (
    check_sampled_pd,
    design_pd,
    largest_stable_scale,
    sampled_maps,
)
from twolink_pin.learning.model_based import R_WEIGHT, default_r_weight
from twolink_pin.model.edits import (
    apply_edits,
    check_names,
    format_edits,
    parse_edits,
    parse_key,
    parse_vary,
)
from twolink_pin.model.resources import bundled_urdf_path
from twolink_pin.model.robots import default_move, load_robot

UR5 = "ur5_robot"


def test_robots_by_name_and_path_with_default_locked_joints(tmp_path: Path) -> None:
    assert load_robot().joint_names == ["joint1", "joint2"]
    assert load_robot(UR5).nv == 6
    panda = load_robot("panda")
    assert panda.nv == 7 and not any("finger" in j for j in panda.joint_names)
    path = tmp_path / "arm.urdf"
    path.write_text(bundled_urdf_path().read_text())
    assert load_robot(str(path)).nv == 2
    a, b = load_robot(UR5), load_robot(UR5)
    assert a.data is not b.data  # copies: threads never share a pin.Data


def test_an_unknown_robot_lists_the_available_ones() -> None:
    with pytest.raises(
        InputError, match=r"robot: unknown robot 'ur6'; available: paper, .*ur5_robot"
    ):
        load_robot("ur6")
    with pytest.raises(InputError, match=r"robot: URDF file not found: 'nowhere/arm\.urdf'"):
        load_robot("nowhere/arm.urdf")


def test_floating_base_and_mimic_joints_say_how_to_fix_them(tmp_path: Path) -> None:
    text = bundled_urdf_path().read_text()
    floating = tmp_path / "floating.urdf"
    floating.write_text(
        text.replace('name="joint1" type="revolute"', 'name="joint1" type="floating"')
    )
    with pytest.raises(InputError, match=r"has a floating base \(joint 'joint1'.*make that joint"):
        load_robot(str(floating))
    slider = tmp_path / "slider.urdf"  # a prismatic joint is an arm joint [m]
    slider.write_text(
        text.replace('name="joint2" type="revolute"', 'name="joint2" type="prismatic"')
    )
    assert load_robot(str(slider)).joint_names == ["joint1", "joint2"]
    assert load_robot(str(slider), ["joint2"]).joint_names == ["joint1"]
    with pytest.raises(
        InputError, match=r"mimic joints \('panda_finger_joint2'\).*--lock panda_finger_joint2 "
    ):
        load_robot("panda", [])


def test_edit_keys_text_round_trip_and_grammar() -> None:
    text = "payload=1@tool0,forearm_link.mass*=1.2,elbow_joint.damping=0.3,armature=0.01"
    edits = parse_edits(text)
    assert edits == {"payload@tool0": 1.0, "forearm_link.mass*": 1.2,
                     "elbow_joint.damping": 0.3, "armature": 0.01}  # fmt: skip
    assert format_edits(edits) == text
    assert parse_key("forearm_link.mass*").scales and parse_key("payload@tool0").name == "tool0"
    with pytest.raises(InputError, match="true_params: unknown arm parameter 'mass'"):
        parse_key("mass")
    with pytest.raises(InputError, match="--true: expected key=number items"):
        parse_edits("payload=heavy@tool0")
    assert parse_vary("payload=0:2@tool0") == ("payload@tool0", (0.0, 2.0))
    assert parse_vary("forearm_link.mass*=0.8:1.2") == ("forearm_link.mass*", (0.8, 1.2))
    with pytest.raises(InputError, match=r"--vary: payload@tool0: expected MIN <= MAX, got '2:0'"):
        parse_vary("payload=2:0@tool0")
    with pytest.raises(InputError, match="--vary: unknown arm parameter 'mass'"):
        parse_vary("mass=1:2")


@pytest.mark.parametrize("value", [-1.0, math.nan])
def test_a_negative_or_nan_payload_is_refused(value: float) -> None:
    with pytest.raises(
        InputError, match=r"true_params: payload=-?nan|payload=-1@tool0: expected a mass"
    ):
        ILCSetup(robot=UR5, true_params={"payload@tool0": value})


def test_edits_map_onto_the_arm_edit_methods() -> None:
    base = load_robot(UR5)
    old = 2.275  # forearm_link's mass in the URDF [kg]
    edited = apply_edits(UR5, {"payload@tool0": 1.0, "forearm_link.mass*": 1.2,
                               "damping": 0.1, "wrist_3_joint.armature": 0.02})  # fmt: skip
    by_hand = (
        base.with_link("forearm_link", mass=1.2 * old).with_payload(1.0, "tool0")
        .with_damping(np.full(6, 0.1)).with_armature([0, 0, 0, 0, 0, 0.02])
    )  # fmt: skip
    assert edited.parameter_diff(by_hand) == []
    q = np.linspace(-0.5, 0.5, 6)
    np.testing.assert_allclose(edited.mass_matrix(q), by_hand.mass_matrix(q), rtol=1e-12)
    scaled = apply_edits(UR5, {"forearm_link.scale": 2.0})
    assert {c.parameter for c in scaled.parameter_diff(base)} == {"mass", "inertia"}
    # the paper arm's template keys still go through Arm.from_params
    assert apply_edits("paper", {"m1": 1.3}).params.m1 == 1.3  # type: ignore[union-attr]
    assert apply_edits("paper", {"m1*": 2.0}).params.m1 == 2.0  # type: ignore[union-attr]


@pytest.mark.parametrize(
    ("edits", "message"),
    [
        (
            {"forearm_lnk.mass": 1.0},
            r"forearm_lnk.mass=1: no link 'forearm_lnk'; valid links: base_link, ",
        ),
        ({"payload@tool9": 1.0}, r"payload=1@tool9: no frame 'tool9'; valid frames: .*tool0"),
        (
            {"elbow.damping": 1.0},
            r"elbow.damping=1: no joint 'elbow'; valid joints: shoulder_pan_joint",
        ),
        ({"m1": 1.3}, r"'m1' is a parameter of the paper arm's template; for ur5_robot edit"),
    ],
)
def test_an_edit_naming_an_unknown_element_lists_the_valid_names(
    edits: dict[str, float], message: str
) -> None:
    with pytest.raises(InputError, match="true_params: " + message):
        ILCSetup(robot=UR5, true_params=edits).arms()
    with pytest.raises(InputError, match=message.split(":")[0].split("=")[0].replace("*", "")):
        check_names(UR5, list(edits), argument="true_params")


def test_a_non_physical_edit_is_named() -> None:
    with pytest.raises(ModelError, match=r"true_params: wrist_3_link.scale=0: joint 'wrist_3_j"):
        apply_edits(UR5, {"wrist_3_link.scale": 0.0})


def test_setups_are_json_and_pickle_friendly() -> None:
    setup = ILCSetup(robot="panda", true_params={"payload@panda_hand_tcp": 0.8}, horizon=0.5)
    again = pickle.loads(pickle.dumps(setup))
    assert again == setup
    data = json.loads(json.dumps(setup.to_dict()))
    assert data["robot"] == "panda" and data["true_params"] == {"payload@panda_hand_tcp": 0.8}
    assert len(data["kp"]) == len(data["kd"]) == 7 and data["locked_joints"] is None


def test_default_moves_stay_inside_the_limits_and_move_every_joint() -> None:
    for name in (UR5, "panda"):
        arm = load_robot(name)
        start, goal = default_move(arm)
        lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
        assert np.all((lo <= start) & (start <= hi) & (lo <= goal) & (goal <= hi))
        assert np.all(np.abs(goal - start) > 0.1)
        ref = ILCSetup(robot=name, horizon=1.0).make_reference()
        np.testing.assert_allclose(ref.q[0], start)
        np.testing.assert_allclose(ref.q[-1], goal)
    paper = ILCSetup(horizon=1.0).make_reference()
    np.testing.assert_allclose(paper.q[[0, -1]], [Q0, GOAL])
    with pytest.raises(
        InputError, match=r"q_goal: joint 'elbow_joint' at 4 rad is outside its limits"
    ):
        ILCSetup(robot=UR5, q_goal=(0, 0, 4, 0, 0, 0)).make_reference()
    with pytest.raises(
        InputError, match=r"q_start: expected 6 values \(one per joint of ur5_robot: sh"
    ):
        ILCSetup(robot=UR5, q_start=(0.0, 0.0)).make_reference()


def test_the_pd_design_follows_the_mass_matrix_and_the_paper_keeps_its_gains() -> None:
    arm = load_robot(UR5)
    q = default_move(arm)[0]
    kp, kd = design_pd(arm, q, wn=12.0, zeta=0.8)
    m = np.diag(arm.mass_matrix(q))
    np.testing.assert_allclose(kp, m * 144.0)
    np.testing.assert_allclose(kd, 2 * 0.8 * 12.0 * m)
    setup = ILCSetup(robot=UR5)
    np.testing.assert_allclose(setup.feedback_gains(arm)[0], design_pd(arm, q)[0])
    paper = load_robot()
    assert [g.tolist() for g in ILCSetup().feedback_gains(paper)] == [[50.0, 20.0], [5.0, 2.0]]
    designed = ILCSetup(wn=10.0).feedback_gains(paper)[0]
    np.testing.assert_allclose(designed, 100.0 * np.diag(paper.mass_matrix(Q0)))
    # the defaults are stable sampled at 1 ms on the three arms, true arms with payloads too
    setups = [
        ILCSetup(horizon=1.0),
        ILCSetup(robot=UR5, true_params={"payload@tool0": 1.5}),
        ILCSetup(robot="panda", true_params={"payload@panda_hand_tcp": 0.8}),
    ]
    for setup in setups:
        assert setup.check_feedback(setup.arms()[0]) < 1.0


def test_an_unstable_pd_names_the_joint_and_its_largest_stable_kd() -> None:
    setup = ILCSetup(robot="panda", wn=20.0, horizon=1.0)
    true, model = setup.arms()
    pattern = (
        r"dt, kd: .*unstable at dt = 0.001 s.* a mode of joint 'panda_joint\d' \(index \d\): "
        r"its largest stable kd is [0-9.]+ N m s/rad"
    )
    with pytest.raises(InputError, match=pattern) as info:
        setup.check_feedback(true)
    message = str(info.value)
    assert "(--fb-kd, --dt)" in message and "\n" not in message
    joint = int(message.split("(index ")[1].split(")")[0])
    limit = float(message.split("largest stable kd is ")[1].split(" ")[0])
    kp, kd = setup.feedback_gains(model)
    ref = setup.make_reference(model).q
    configs = ref[np.linspace(0, len(ref) - 1, 9).astype(int)]
    below, above = kd.copy(), kd.copy()
    below[joint], above[joint] = 0.99 * limit, 1.01 * limit
    assert check_sampled_pd(true, configs, kp, below, setup.dt) < 1.0
    with pytest.raises(InputError):
        check_sampled_pd(true, configs, kp, above, setup.dt)
    maps = sampled_maps(true, configs, setup.dt)
    assert largest_stable_scale(maps, kp, kd, joint) == pytest.approx(limit / kd[joint], rel=1e-3)


def test_a_reference_file_is_splined_onto_the_grid(tmp_path: Path) -> None:
    path = tmp_path / "waypoints.csv"
    path.write_text("t,q:joint2,q:joint1\n0.5,0,-1.5708\n1.0,0.8,-1.0\n1.5,1.5708,0\n")
    setup = ILCSetup(reference_file=str(path), horizon=2.0, dt=1e-3)
    assert setup.reference == "file"
    ref = setup.make_reference()
    assert ref.q.shape == (2001, 2)
    np.testing.assert_allclose(ref.q[0], [-1.5708, 0.0])  # times relative to the first row
    np.testing.assert_allclose(ref.q[500], [-1.0, 0.8], atol=1e-12)  # through the waypoints
    np.testing.assert_allclose(ref.q[1000:], np.tile([0.0, 1.5708], (1001, 1)))  # then held
    np.testing.assert_allclose(ref.v[[0, 1000]], 0.0, atol=1e-12)  # at rest at both ends
    np.testing.assert_allclose(
        np.gradient(ref.q[:900], 1e-3, axis=0)[5:-5], ref.v[5:895], atol=1e-5
    )
    result = ILCSetup(reference_file=str(path), horizon=2.0, dt=2e-3, trials=3,
                      law=LawSpec("model-based"), true_params={"m1": 1.2}).run()  # fmt: skip
    assert result.rms_error[-1] < result.rms_error[0] / 20


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,q:joint1\n0,0\n1,1\n", r"missing .*joint2|joint2.*missing"),
        ("t,q:joint1,q:joint2\n0,0,0\n0,1,1\n", r"t must increase, but row 1 has t = 0 after 0"),
        ("t,q:joint1,q:joint2\n0,0,0\n", "expected at least 2 rows, got 1"),
    ],
)
def test_a_bad_reference_file_is_named(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "ref.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=rf"reference_file: .*{message}"):
        ILCSetup(reference_file=str(path), horizon=1.0).make_reference()
    with pytest.raises(InputError, match="reference_file: the file is the reference"):
        ILCSetup(reference_file=str(path), q_goal=(0.0, 0.0))


def test_the_model_based_weight_scales_with_the_inertia() -> None:
    paper = load_robot()
    assert default_r_weight(paper, Q0) == pytest.approx(R_WEIGHT, rel=1e-12)
    arm = load_robot(UR5)
    heavy = arm
    for link in ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link",
                 "wrist_2_link", "wrist_3_link", "base_link", "ee_link"):  # fmt: skip
        heavy = heavy.with_link(link, scale=3.0)
    q = np.full(6, 0.3)
    assert default_r_weight(heavy, q) == pytest.approx(default_r_weight(arm, q) / 9, rel=1e-9)


def test_model_based_on_ur5_with_a_payload_learns_fast() -> None:
    setup = ILCSetup(robot=UR5, true_params={"payload@tool0": 1.0}, horizon=1.0, trials=4)
    rms = setup.run().rms_error
    assert rms[-1] < rms[0] / 1000


def test_a_urdf_file_changed_on_disk_is_read_again(tmp_path: Path) -> None:
    import os

    path = tmp_path / "arm.urdf"
    text = bundled_urdf_path().read_text()
    path.write_text(text)
    assert apply_edits(str(path), {}).nv == 2
    path.write_text(text.replace('name="joint2" type="revolute"', 'name="joint2" type="fixed"'))
    stat = path.stat()
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
    assert apply_edits(str(path), {}).nv == load_robot(str(path)).nv == 1
