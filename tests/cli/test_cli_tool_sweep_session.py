"""``--tool FRAME --path SPEC|FILE`` on ``twolink-ilc sweep`` and ``session new``: a sweep over a
tool path reports each run's tool errors as ``run`` does (and resumes them from its journal);
a session created on a tool path keeps it, so ``simulate``/``record``/``status`` report the
tool's error, and ``next`` runs the path's joint reference. The paper arm's tip draws a circle
in its own plane (x-z); bad options exit 1 naming the flag."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from twolink_pin.cli import main

# the paper arm, its tip on a 2 cm circle in the arm's plane; short and coarse (fast)
TOOL = ["--tool", "tip", "--path", "circle:radius=0.02,speed=0.2,normal=0,1,0",
        "--q-start=-1.2,1.0", "--horizon", "1.2", "--dt", "0.002"]  # fmt: skip


def _sweep(out: Path, *extra: str) -> int:
    return main(["sweep", "--laws", "model-based,pd", "--m1", "1.0:1.4", "--samples", "2",
                 "--trials", "3", "--workers", "1", "--no-progress", *TOOL, "--out", str(out),
                 *extra])  # fmt: skip


@pytest.mark.slow  # a sweep, its resume and a run: ~45 s on a loaded machine (17 s CPU)
def test_a_sweep_over_a_tool_path_reports_each_runs_tool_errors_as_run_does(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sweep"
    assert _sweep(out) == 0
    printed = capsys.readouterr().out
    data = json.loads((out / "sweep.json").read_text())
    assert data["setup"]["tool"] == "tip" and data["setup"]["path"].startswith("circle:")
    for o in data["outcomes"]:
        assert len(o["tool_rms_mm"]) == len(o["tool_max_mm"]) == len(o["rms_error"]) == 3
        assert all(0 < r <= m for r, m in zip(o["tool_rms_mm"], o["tool_max_mm"], strict=True))
        assert o["tool_rms_mm"][-1] < 0.1 * o["tool_rms_mm"][0]  # both laws learn the path
    for law, summary in data["summary"].items():
        last = [o["tool_rms_mm"][-1] for o in data["outcomes"] if o["law"] == law]
        assert summary["final_tool_rms_mm"]["median"] == pytest.approx(np.median(last))
        assert summary["final_tool_rms_mm"]["max"] == max(last)
    assert "tool RMS med [mm]" in printed and "final RMS med [rad]" in printed
    # the same arm through `run`: the same tool errors (a sweep's run is run's run)
    first = data["outcomes"][0]
    m1 = first["params"]["m1"]
    run_out = tmp_path / "run"
    assert main(["run", "--law", first["law"], "--trials", "3", *TOOL, "--true", f"m1={m1!r}",
                 "--quiet", "--out", str(run_out)]) == 0  # fmt: skip
    ran = json.loads((run_out / "results.json").read_text())
    np.testing.assert_allclose(ran["tool_rms_mm"], first["tool_rms_mm"], rtol=1e-9)
    np.testing.assert_allclose(ran["tool_max_mm"], first["tool_max_mm"], rtol=1e-9)
    # a sweep stopped after its first runs resumes with their tool errors from the journal
    journal = out / "runs.jsonl"
    lines = journal.read_text().splitlines()
    journal.write_text("\n".join(lines[:3]) + "\n")  # the header and two runs
    assert _sweep(out, "--resume") == 0
    assert "resumed: 2 of 4 runs" in capsys.readouterr().err
    again = json.loads((out / "sweep.json").read_text())
    for o in (*data["outcomes"], *again["outcomes"]):
        o.pop("wall_time_s")
    assert again["outcomes"] == data["outcomes"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--laws", "model-based,model-based-task", "--robot", "paper"], r"^twolink-ilc sweep: "
         r"error: law: 'model-based-task' learns the tool's path; give tool and path"),
        (["--laws", "pd", "--path", "circle:radius=0.02,speed=0.2"], r"--tool: tool: a tool "
         r"path needs both tool"),
        (["--laws", "pd", *TOOL[:2], "--path", "square:side=1"], r"--path: expected circle:"),
    ],
)  # fmt: skip
def test_bad_tool_options_of_a_sweep_exit_1_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    out = tmp_path / "out"
    rc = main(["sweep", *args, "--samples", "2", "--no-progress", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1, err
    assert re.search(message, err), err
    assert not (out / "runs.jsonl").exists()


def test_a_session_on_a_tool_path_reports_the_tools_error_every_trial(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    session = tmp_path / "s"
    assert main(["session", "new", str(session), *TOOL]) == 0
    assert "tool tip on the path circle:" in capsys.readouterr().out
    config = json.loads((session / "config.json").read_text())
    assert config["setup"]["tool"] == "tip"
    lines = []
    for _ in range(2):
        assert main(["session", "simulate", str(session), "--true", "m1=1.2"]) == 0
        lines.append(capsys.readouterr().out.strip())
    tool = [float(re.search(r"tool rms ([0-9.]+) mm", line)[1]) for line in lines]  # type: ignore[index]
    assert tool[1] < 0.1 * tool[0], lines
    assert main(["session", "status", str(session), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["error_unit"] == "rad"
    assert [t["tool_rms_mm"] for t in info["trials"]] == pytest.approx(tool, rel=1e-3)
    assert all(t["tool_frame"] == "tip" for t in info["trials"])
    # `next` runs the IK's joint reference of the path, which starts at --q-start
    assert main(["session", "next", str(session), "--out", str(tmp_path / "u.csv")]) == 0
    head = (tmp_path / "u.csv").read_text().splitlines()[:2]
    row = dict(zip(head[0].split(","), map(float, head[1].split(",")), strict=True))
    assert row["q_ref:joint1"] == pytest.approx(-1.2) and row["q_ref:joint2"] == pytest.approx(1.0)


def test_a_session_keeps_its_tool_path_file_and_refuses_it_changed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from twolink_pin.experiments.setup import ILCSetup
    from twolink_pin.task.ik import tool_positions

    arm = ILCSetup().model_arm()
    p0 = [float(x) for x in tool_positions(arm.model, "tip", np.array([[-1.2, 1.0]]))[0]]
    t = np.linspace(0.0, 1.2, 61).tolist()
    s = (0.01 * (1 - np.cos(np.pi * np.array(t) / 1.2))).tolist()
    csv = tmp_path / "path.csv"
    csv.write_text("t,x,y,z\n" + "".join(f"{a!r},{p0[0] + b!r},{p0[1]!r},{p0[2] + b!r}\n"
                                         for a, b in zip(t, s, strict=True)))  # fmt: skip
    monkeypatch.chdir(tmp_path)  # a relative path is kept as an absolute one
    options = [*TOOL[:2], "--path", "path.csv", *TOOL[4:]]
    assert main(["session", "new", "s", *options]) == 0
    config = json.loads((tmp_path / "s" / "config.json").read_text())
    assert config["setup"]["path"] == str(csv.resolve()) and config["path_file_sha256"]
    assert main(["session", "simulate", "s"]) == 0
    assert "tool rms" in capsys.readouterr().out
    csv.write_text(csv.read_text() + "\n")
    assert main(["session", "status", "s"]) == 1
    assert "the session's tool path file" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--law", "model-based-task", *TOOL], r"--law: law: a session learns in joint space"),
        (["--path", "circle:radius=0.02,speed=0.2"], r"--tool: tool: a tool path needs both"),
        ([*TOOL[:2], "--path", "circle:radius=0.02", *TOOL[4:]], r"--path: circle: speed= is "
         r"required"),
        ([*TOOL[:2], "--path", "line:end=1.2,0,0,speed=2", *TOOL[4:]], r"--path: path: sample "
         r"\d+ \(t = .* s\) at \(.*\) m is out of reach of 'tip'"),
    ],
)  # fmt: skip
def test_bad_tool_options_of_session_new_exit_1_and_create_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    session = tmp_path / "s"
    rc = main(["session", "new", str(session), *args])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1, err
    assert re.search(message, err), err
    assert not (session / "config.json").exists()


def test_a_sweep_takes_the_task_model_for_its_task_law_only(tmp_path: Path) -> None:
    """``--task-model rigid`` reaches ``model-based-task`` and no other law of the sweep (which
    would refuse it); the journal's key records it for that law alone."""
    out = tmp_path / "sweep"
    rc = main(["sweep", "--laws", "model-based-task,inverse-jacobian", "--m1", "1.0:1.4",
               "--samples", "1", "--trials", "2", "--workers", "1", "--no-progress", *TOOL,
               "--effects", "elasticity=2e3", "--task-model", "rigid",
               "--out", str(out)])  # fmt: skip
    assert rc == 0
    data = json.loads((out / "sweep.json").read_text())
    assert set(data["summary"]) == {"model-based-task", "inverse-jacobian"}
    laws = json.loads((out / "runs.jsonl").read_text().splitlines()[0])["sweep"]["laws"]
    assert laws["model-based-task"]["task_model"] == "rigid"
    assert "task_model" not in laws["inverse-jacobian"]
