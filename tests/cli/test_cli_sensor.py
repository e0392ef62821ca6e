"""``--sensor rate=HZ,latency=S,noise=M``: the tool sensor of ``run``, ``sweep`` and ``session
new``. A task-space law learns from its readings and still puts the tool (not its late
readings) on the path; a session's stand-in logs the readings at the sensor's rate; every bad
value is one line naming ``--sensor`` and the key."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from twolink_pin.cli import main
from twolink_pin.exceptions import InputError
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.task.sensor import ToolSensor, parse_sensor

TOOL = ["--tool", "tip", "--path", "circle:radius=0.02,speed=0.2,normal=0,1,0",
        "--q-start=-1.2,1.0", "--horizon", "1.2", "--dt", "0.002"]  # fmt: skip


def test_the_sensor_text_gives_the_sensor() -> None:
    assert parse_sensor("", "tip") == ToolSensor("tip")
    assert parse_sensor(" noise=1e-5, rate=250 ,latency=0.004", "tip") == ToolSensor(
        "tip", rate=250.0, latency=0.004, noise=1e-5
    )
    # what the sensor reads of a path: held between readings, late by the latency
    sensor = parse_sensor("rate=250,latency=0.004", "tip")
    path = np.arange(12.0)[:, None] * np.ones(3)
    np.testing.assert_array_equal(sensor.seen(path, 0.002)[:, 0], [0, 0, 0, 0, 2, 2, 4, 4, 6, 6,
                                                                  8, 8])  # fmt: skip


def test_a_task_law_puts_the_tool_on_the_path_through_a_late_noisy_sensor(tmp_path: Path) -> None:
    out = tmp_path / "run"
    rc = main(["run", "--law", "model-based-task", *TOOL, "--sensor",
               "rate=250,latency=0.004,noise=1e-6", "--true", "m1=1.2", "--u0", "model",
               "--trials", "4", "--quiet", "--out", str(out)])  # fmt: skip
    assert rc == 0
    data = json.loads((out / "results.json").read_text())
    assert data["parameters"]["sensor"] == "rate=250,latency=0.004,noise=1e-6"
    tool = data["tool_rms_mm"]
    # the tool moves 0.8 mm in the 4 ms of latency: learning the late readings onto the path
    # would leave about 0.5 mm RMS; the tool itself gets far below that
    assert tool[-1] < 0.01 and tool[-1] < 0.02 * tool[0], tool


def test_a_sessions_stand_in_logs_the_sensor_at_its_rate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    session = tmp_path / "s"
    assert main(["session", "new", str(session), *TOOL, "--sensor", "rate=100"]) == 0
    log = tmp_path / "log.csv"
    assert main(["session", "simulate", str(session), "--log", str(log)]) == 0
    assert "tool rms" in capsys.readouterr().out
    rows = [line.split(",") for line in log.read_text().splitlines()]
    column = rows[0].index("x:tip")
    read = [k for k, row in enumerate(rows[1:]) if row[column] != ""]
    n = len(rows) - 1  # 600 samples at 500 Hz: a reading every 5 of them, and the last
    assert read == [*range(0, n, 5), n - 1]
    assert main(["session", "status", str(session), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["setup"]["sensor"] == "rate=100" and info["trials"][0]["tool_rms_mm"] > 0


@pytest.mark.parametrize(
    ("sensor", "message"),
    [
        ("rate=300", r"--sensor: sensor: rate: 300 Hz does not divide the ILC rate 500 Hz"),
        ("latency=0.003", r"--sensor: sensor: latency: 0.003 s is not a whole number of "
         r"samples of 0.002 s"),
        ("rate=0", r"--sensor: sensor: rate: expected a finite number > 0 \[Hz\], got '0'"),
        ("rate=inf", r"--sensor: sensor: rate: expected a finite number > 0 \[Hz\], got 'inf'"),
        ("latency=-1", r"--sensor: sensor: latency: expected a finite number >= 0 \[s\]"),
        ("noise=nan", r"--sensor: sensor: noise: expected a finite number >= 0 \[m\], got 'nan'"),
        ("noise=abc", r"--sensor: sensor: noise: expected a finite number >= 0 \[m\]"),
        ("speed=3", r"--sensor: sensor: expected items key=number with keys rate \[Hz\], "
         r"latency \[s\], noise \[m\].*got 'speed=3'"),
        ("rate", r"--sensor: sensor: expected items key=number .*got 'rate'"),
        ("rate=1,rate=2", r"--sensor: sensor: rate given twice in 'rate=1,rate=2'"),
    ],
)  # fmt: skip
@pytest.mark.parametrize("command", ["run", "sweep", "session"])
def test_bad_sensor_values_exit_1_naming_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str, sensor: str, message: str
) -> None:
    out = tmp_path / "out"
    head = {"run": ["run", "--law", "model-based-task", "--out", str(out)],
            "sweep": ["sweep", "--laws", "pd", "--no-progress", "--out", str(out)],
            "session": ["session", "new", str(out)]}[command]  # fmt: skip
    assert main([*head, *TOOL, "--sensor", sensor]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err), err
    assert not out.exists() or not any(out.iterdir())


def test_a_sensor_without_a_tool_is_refused() -> None:
    with pytest.raises(
        InputError,
        match=r"^sensor: a tool sensor measures the tool frame; "
        r"give tool and path with it, got sensor 'rate=100' without a tool",
    ):
        ILCSetup(sensor="rate=100")  # fmt: skip
    with pytest.raises(InputError, match=r"^sensor: expected text rate=HZ,latency=S,noise=M"):
        ILCSetup(sensor=100)  # type: ignore[arg-type]
