"""``twolink-ilc run/sweep --robot``: UR5 and Panda runs, results.json's robot keys, and every
bad input as one line, exit status 1 and nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from twolink_pin.cli import main
from twolink_pin.model.resources import bundled_urdf_path

SHORT = ["--horizon", "0.5", "--quiet"]


def test_ur5_with_a_payload_learns_and_records_the_robot(tmp_path: Path) -> None:
    out = tmp_path / "out"
    rc = main(["run", "--robot", "ur5_robot", "--true", "payload=1.0@tool0",
               "--law", "model-based", "--trials", "3", "--out", str(out), *SHORT])  # fmt: skip
    assert rc == 0
    data = json.loads((out / "results.json").read_text())
    for key in ("law", "status", "reason", "trials", "rms_error", "max_error", "reduction",
                "best_rms_error", "best_trial", "reduction_best", "wall_time_s",
                "setup_time_s", "wall_time_per_trial_s", "parameters"):  # fmt: skip
        assert key in data
    assert data["robot"] == "ur5_robot" and data["parameters"]["robot"] == "ur5_robot"
    assert data["joint_names"][0] == "shoulder_pan_joint" and len(data["joint_names"]) == 6
    (change,) = data["parameter_diff"]
    assert change["parameter"] == "payload" and change["value"]["frame"] == "tool0"
    assert change["value"]["mass"] == 1.0 and change["other"] is None
    assert data["parameters"]["true_params"] == {"payload@tool0": 1.0}
    assert len(data["parameters"]["kp"]) == 6
    assert data["rms_error"][-1] < data["rms_error"][0] / 100


def test_panda_pd_with_two_edits_and_the_paper_arm_keeps_its_keys(tmp_path: Path) -> None:
    rc = main(["run", "--robot", "panda", "--true", "payload=0.8@panda_hand_tcp,"
               "panda_link4.mass*=1.2", "--law", "pd", "--trials", "2", "--out",
               str(tmp_path / "panda"), *SHORT])  # fmt: skip
    assert rc == 0
    data = json.loads((tmp_path / "panda" / "results.json").read_text())
    assert len(data["joint_names"]) == 7  # the fingers are locked by default
    assert {c["element"] for c in data["parameter_diff"]} == {"payload", "panda_link4"}
    rc = main(["run", "--law", "pd", "--true", "m1=1.3", "--trials", "2", "--dt", "0.004",
               "--out", str(tmp_path / "paper"), *SHORT])  # fmt: skip
    assert rc == 0
    data = json.loads((tmp_path / "paper" / "results.json").read_text())
    assert data["robot"] == "paper" and data["joint_names"] == ["joint1", "joint2"]
    assert data["parameters"]["kp"] == [50.0, 20.0] and data["parameters"]["kd"] == [5.0, 2.0]
    assert [c["element"] for c in data["parameter_diff"]] == ["link1", "link1"]


def test_gains_starts_goals_and_a_reference_file_take_one_value_per_joint(tmp_path: Path) -> None:
    ref = tmp_path / "ref.csv"
    ref.write_text("t,q:joint1,q:joint2\n0,-1.5708,0\n0.4,-1.2,0.3\n")
    for extra in (["--fb-kp", "40,15", "--fb-kd", "4"], ["--fb-wn", "12", "--fb-zeta", "0.9"],
                  ["--q-start=-1.5708,0", "--q-goal=-1,0.5"],
                  ["--reference-file", str(ref)]):  # fmt: skip
        out = tmp_path / extra[0].strip("-")
        rc = main(["run", "--law", "p", "--trials", "1", "--out", str(out), *SHORT, *extra])
        assert rc == 0, extra
        params = json.loads((out / "results.json").read_text())["parameters"]
        assert len(params["kp"]) == len(params["kd"]) == 2
    assert params["reference"] == "file" and params["reference_file"] == str(ref)


def test_a_ur5_sweep_over_a_payload_and_a_link_mass(tmp_path: Path) -> None:
    rc = main(["sweep", "--robot", "ur5_robot", "--vary", "payload=0:2@tool0", "--vary",
               "forearm_link.mass*=0.8:1.2", "--samples", "2", "--laws", "model-based",
               "--trials", "2", "--horizon", "0.3", "--tol", "1e-4", "--workers", "1",
               "--no-progress", "--out", str(tmp_path)])  # fmt: skip
    assert rc == 0
    data = json.loads((tmp_path / "sweep.json").read_text())
    assert data["ranges"] == {"payload@tool0": [0.0, 2.0], "forearm_link.mass*": [0.8, 1.2]}
    assert data["setup"]["robot"] == "ur5_robot"
    for outcome in data["outcomes"]:
        assert set(outcome["params"]) == {"payload@tool0", "forearm_link.mass*"}
        assert 0.0 <= outcome["params"]["payload@tool0"] <= 2.0
        assert outcome["status"] != "failed"


def _urdf(path: Path, joint: str, kind: str) -> str:
    text = bundled_urdf_path().read_text()
    path.write_text(
        text.replace(f'name="{joint}" type="revolute"', f'name="{joint}" type="{kind}"')
    )
    return str(path)


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--robot", "ur6"], "--robot: robot: unknown robot 'ur6'; available: paper, "),
        (["--robot", "FLOATING"], "has a floating base (joint 'joint1' of type floating or plan"),
        (
            ["--robot", "panda", "--lock", "none"],
            "has mimic joints ('panda_finger_joint2'), which the model cannot follow: lock them "
            "with --lock panda_finger_joint2",
        ),
        (
            ["--robot", "ur5_robot", "--true", "payload=1@tool9"],
            "--true: true_params: payload=1@tool9: no frame 'tool9'; valid frames: ",
        ),
        (
            ["--robot", "ur5_robot", "--true", "forearm_lnk.mass*=1.2"],
            "--true: true_params: forearm_lnk.mass*=1.2: no link 'forearm_lnk'; valid links: ",
        ),
        (
            ["--robot", "ur5_robot", "--model", "elbow.damping=1"],
            "--model: model_params: elbow.damping=1: no joint 'elbow'; valid joints: ",
        ),
        (
            ["--robot", "ur5_robot", "--true", "payload=-1@tool0"],
            "--true: true_params: payload=-1@tool0: expected a mass [kg] >= 0, got -1",
        ),
        (
            ["--robot", "ur5_robot", "--true", "payload=nan@tool0"],
            "--true: true_params: payload=nan@tool0: expected a mass [kg] >= 0, got nan",
        ),
        (
            ["--robot", "ur5_robot", "--fb-kp", "1,2"],
            "--fb-kp: kp: expected 6 values (one per joint of ur5_robot: shoulder_pan_joint, ",
        ),
        (
            ["--robot", "ur5_robot", "--q-goal", "0,0,4,0,0,0"],
            "--q-goal: q_goal: joint 'elbow_joint' at 4 rad is outside its limits [-3.142, 3.142]",
        ),
        (["--robot", "panda", "--fb-wn", "20"], "a mode of joint 'panda_joint"),
        (["--q-start", "nan,0"], "--q-start: expected finite angles [rad], got (nan, 0.0)"),
        (["--fb-wn", "0"], "--fb-wn: expected a finite number > 0, got 0"),
        (["--reference-file", "MISSING"], "--reference-file: reference_file: "),
    ],
)
def test_bad_input_is_one_line_exit_1_and_nothing_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: list[str], message: str
) -> None:
    files = {
        "FLOATING": _urdf(tmp_path / "floating.urdf", "joint1", "floating"),
        "MISSING": str(tmp_path / "missing.csv"),
    }
    option = [files.get(o, o) for o in option]
    out = tmp_path / "out"
    assert main(["run", "--law", "model-based", "--trials", "2", "--out", str(out), *SHORT,
                 *option]) == 1  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("twolink-ilc run: error: ")
    assert message in err[0]
    assert not out.exists()


def test_the_unstable_pd_message_says_which_joint_and_the_largest_stable_kd(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", "--robot", "panda", "--fb-wn", "20", "--law", "pd", "--out", str(tmp_path / "o")]
    assert main([*argv, *SHORT]) == 1
    err = capsys.readouterr().err
    assert "unstable at dt = 0.001 s" in err and "its largest stable kd is" in err
    assert "(--fb-kd, --dt)" in err


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--vary", "payload=2:0@tool0"], "--vary: payload@tool0: expected MIN <= MAX, got '2:0'"),
        (["--vary", "mass=1:2"], "--vary: unknown arm parameter 'mass'"),
        (
            ["--vary", "forearm_lnk.mass*=0.8:1.2"],
            "--vary: forearm_lnk.mass*: no link 'forearm_lnk'; valid links: base_link",
        ),
        (["--vary", "payload=0:1@tool9"], "--vary: payload@tool9: no frame 'tool9'"),
        (["--m1", "1:2"], "--vary: 'm1' is a parameter of the paper arm's template"),
        ([], "--vary: expected at least one range for robot ur5_robot"),
    ],
)
def test_bad_sweep_ranges_exit_1_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: list[str], message: str
) -> None:
    out = tmp_path / "out"
    argv = ["sweep", "--robot", "ur5_robot", "--no-progress", "--out", str(out), *option]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("robot", "payload"),
    [("ur5_robot", "payload=1.0@tool0"), ("panda", "payload=0.8@panda_hand_tcp")],
)
def test_done_when_model_based_cuts_the_rms_error_1000x_within_10_trials(
    tmp_path: Path, robot: str, payload: str
) -> None:
    rc = main(["run", "--robot", robot, "--true", payload, "--law", "model-based", "--trials",
               "10", "--out", str(tmp_path), "--quiet"])  # fmt: skip
    assert rc == 0
    rms = json.loads((tmp_path / "results.json").read_text())["rms_error"]
    assert len(rms) <= 10 and rms[0] / min(rms) >= 1000
