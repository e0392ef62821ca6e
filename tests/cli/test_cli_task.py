"""``twolink-ilc run --tool FRAME --path ...``: the task-space law learns the tool's path,
results.json has the tool errors per trial, --save-trials writes trials.npz; bad options exit 1
naming the flag (and the sample of an unreachable point)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from twolink_pin.cli import main

UR5 = ["--robot", "ur5_robot", "--q-start=0,-1.2,1.5,-1.9,-1.57,0", "--tool", "tool0",
       "--horizon", "1.1", "--quiet"]  # fmt: skip
CIRCLE = ["--path", "circle:radius=0.02,speed=0.25"]


def test_the_task_law_learns_the_tool_path_and_records_it(tmp_path: Path) -> None:
    out = tmp_path / "run"
    rc = main(["run", "--law", "model-based-task", *UR5, *CIRCLE, "--true", "payload=1.0@tool0",
               "--effects", "elasticity=2e4,gear_damping=10", "--u0", "model", "--trials", "3",
               "--out", str(out), "--save-trials", "--html", str(out / "replay.html")])  # fmt: skip
    assert rc == 0
    page = (out / "replay.html").read_text()
    assert "/meshcat/twolink/paths/reference path" in page and "paths/trial 3" in page
    data = json.loads((out / "results.json").read_text())
    rms, worst = data["tool_rms_mm"], data["tool_max_mm"]
    assert len(rms) == len(worst) == data["trials"] == 3
    assert all(r <= m for r, m in zip(rms, worst, strict=True))
    assert rms[-1] < 0.05 * rms[0]
    assert data["parameters"]["tool"] == "tool0" and data["parameters"]["path"].startswith("circ")
    # the ILC error is the tool's, per axis [m] (without the fixed first sample): its RMS is
    # about the tool RMS / sqrt(3)
    np.testing.assert_allclose(np.array(data["rms_error"]) * 1e3 * np.sqrt(3), rms, rtol=2e-3)
    with np.load(out / "trials.npz") as z:
        assert z["q"].shape == (3, 1101, 6) and z["q_motor"].shape == (3, 1101, 6)
        assert z["tool_reference"].shape == (1101, 3) and z["t"].shape == (1101,)
        dist = np.linalg.norm(z["tool"][-1] - z["tool_reference"], axis=1)[:-1]
        assert np.sqrt(np.mean(dist**2)) * 1e3 == pytest.approx(rms[-1], rel=1e-9)
        assert np.max(np.abs(z["q"] - z["q_motor"])) > 1e-5  # the gears twist


def test_a_joint_space_law_on_a_tool_path_reports_the_tool_error(tmp_path: Path) -> None:
    out = tmp_path / "joint"
    rc = main(["run", "--law", "model-based", *UR5, *CIRCLE, "--u0", "model", "--trials", "2",
               "--out", str(out)])  # fmt: skip
    assert rc == 0
    data = json.loads((out / "results.json").read_text())
    assert len(data["tool_rms_mm"]) == 2 and data["tool_rms_mm"][-1] < data["tool_rms_mm"][0]


def test_the_task_model_is_chosen_and_recorded(tmp_path: Path) -> None:
    """``--task-model rigid`` learns with the rigid arm on elastic joints (and still learns);
    ``auto`` takes the effects' joints; results.json records a choice only when made."""
    from twolink_pin import ILCSetup, LawSpec

    elastic = "elasticity=2e4,gear_damping=10"
    laws = {}
    for choice in ("auto", "rigid"):
        setup = ILCSetup(law=LawSpec("model-based-task", task_model=choice), robot="ur5_robot",
                         q_start=(0, -1.2, 1.5, -1.9, -1.57, 0), tool="tool0",
                         path=CIRCLE[1], horizon=1.1, effects=elastic)  # fmt: skip
        laws[choice] = setup.resolve().law
    assert laws["auto"].elasticity is not None and laws["rigid"].elasticity is None
    out = tmp_path / "rigid"
    rc = main(["run", "--law", "model-based-task", *UR5, *CIRCLE, "--effects", elastic,
               "--task-model", "rigid", "--u0", "model", "--trials", "3", "--out",
               str(out)])  # fmt: skip
    assert rc == 0
    data = json.loads((out / "results.json").read_text())
    assert data["parameters"]["law"]["task_model"] == "rigid"
    assert data["tool_rms_mm"][-1] < 0.2 * data["tool_rms_mm"][0]
    rc = main(["run", "--law", "model-based-task", *UR5, *CIRCLE, "--trials", "1", "--out",
               str(tmp_path / "auto")])  # fmt: skip
    assert rc == 0
    data = json.loads((tmp_path / "auto" / "results.json").read_text())
    assert "task_model" not in data["parameters"]["law"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--law", "model-based-task", "--robot", "ur5_robot"], r"error: law: 'model-based-task' "
         r"learns the tool's path; give tool and path"),
        (["--law", "pd", *UR5[:3], "--path", "circle:radius=0.02,speed=0.25"],
         r"--tool: tool: a tool path needs both tool"),
        (["--law", "pd", *UR5, "--path", "circle:radius=0.02"], r"--path: circle: speed= is "
         r"required"),
        (["--law", "pd", *UR5[:3], "--tool", "hand", *CIRCLE], r"--tool: tool: no frame 'hand'"),
        (["--law", "pd", *UR5, "--path", "line:end=1.0,0.109,0.29,speed=1.0"],
         r"--path: path: sample \d+ \(t = .* s\) at \(.*\) m is out of reach of 'tool0'"),
        (["--law", "pd", *UR5, *CIRCLE, "--q-goal=0,0,0,0,0,0"], r"--path: path: the tool path "
         r"is the reference; give it without"),
        (["--law", "pd", *UR5, *CIRCLE, "--task-model", "rigid"], r"--task-model: task_model: "
         r"only the law 'model-based-task' takes a model choice, got law 'pd'"),
        (["--law", "model-based-task", *UR5, *CIRCLE, "--task-model", "elastic"],
         r"--task-model: task_model: 'elastic' learns with the elastic joints of the effects, "
         r"but the effects '' hold none"),
    ],
)  # fmt: skip
def test_bad_task_options_exit_1_naming_the_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    out = tmp_path / "out"
    rc = main(["run", *args, "--out", str(out), "--horizon", "1.1"])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1, err
    assert re.search(message, err), err
    assert not (out / "results.json").exists()
