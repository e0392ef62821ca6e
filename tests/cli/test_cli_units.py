"""The joints' unit in what ``sweep`` and ``session`` print: metres on an arm of linear axes, per
law when the laws of one sweep differ (a task-space law's error is the tool's, in metres)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from twolink_pin.cli import main
from twolink_pin.experiments.sweep_report import table

INERTIA = 'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"'
AXIS = ('<joint name="{0}" type="prismatic"><parent link="{1}"/><child link="{2}"/>'
        '<origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="{3}"/>'
        '<limit lower="-0.5" upper="0.5" effort="200" velocity="1"/></joint>')  # fmt: skip


def _xy_table(tmp_path: Path) -> str:
    """A two-axis linear table (x, y): positions in metres."""
    links = "".join(
        f'<link name="{name}"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{m}"/>'
        f"<inertia {INERTIA}/></inertial></link>"
        for name, m in (("carriage", 4.0), ("slide", 2.0))
    )
    text = (
        f'<robot name="xy"><link name="base"/>{links}<link name="tip"/>'
        + AXIS.format("x", "base", "carriage", "1 0 0")
        + AXIS.format("y", "carriage", "slide", "0 1 0")
        + '<joint name="tip_joint" type="fixed"><parent link="slide"/><child link="tip"/>'
        '<origin xyz="0 0 0.05" rpy="0 0 0"/></joint></robot>'
    )
    path = tmp_path / "xy.urdf"
    path.write_text(text, encoding="utf-8")
    return str(path)


def test_a_sweep_and_a_session_on_linear_axes_print_metres(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    common = ["--robot", _xy_table(tmp_path), "--horizon", "0.5", "--dt", "0.002"]
    rc = main(["sweep", "--laws", "model-based", "--vary", "payload=0:0.5@tip", "--samples",
               "2", "--trials", "2", "--workers", "1", "--no-progress", *common,
               "--out", str(tmp_path / "sweep")])  # fmt: skip
    assert rc == 0
    text = (tmp_path / "sweep" / "table.txt").read_text()
    assert text.startswith("converged: RMS error < 1e-06 m\n") and "final RMS med [m]" in text
    session = tmp_path / "s"
    assert main(["session", "new", str(session), *common]) == 0
    capsys.readouterr()
    assert main(["session", "simulate", str(session), "--true", "payload=0.5@tip"]) == 0
    line = capsys.readouterr().out.strip()
    assert re.fullmatch(r"trial 1: rms \S+ m, max \S+ m", line), line
    assert main(["session", "status", str(session)]) == 0
    status = capsys.readouterr().out
    assert re.search(r"tolerance: rms \S+ m;", status) and re.search(
        r"trial 1: rms \S+ m, ", status
    )
    assert main(["session", "status", str(session), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["error_unit"] == "m"


def test_laws_of_different_units_end_their_rows_with_their_unit() -> None:
    row = {"runs": 1, "failed": 0, "diverged": 0, "fraction_converged": 1.0,
           "trials_to_tol": {"median": 2.0, "max": 2.0},
           "final_rms": {"median": 1e-7, "max": 1e-7}}  # fmt: skip
    text = table({"model-based": row, "model-based-task": row}, 1e-6,
                 {"model-based": "rad", "model-based-task": "m"})  # fmt: skip
    lines = text.splitlines()
    assert lines[0] == "converged: RMS error < 1e-06 in each law's unit"
    assert lines[1].endswith("final RMS max  unit") and "final RMS med " in lines[1]
    assert lines[3].endswith("  rad") and lines[4].endswith("  m")
    # one unit for all: in the header, as before
    assert "final RMS med [rad]" in table({"pd": row}, 1e-6)
