"""``twolink-ilc run --adapt``: the estimates in results.json, and one-line errors."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from twolink_pin.cli import main

SHORT = ["--horizon", "4.0", "--dt", "0.004", "--quiet", "--tol", "1e-12"]


def test_adapt_records_the_estimates_per_trial(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    rc = main(["run", "--law", "model-based", "--true", "payload=0.5@tip", "--adapt",
               "payload@tip", "--trials", "3", "--out", str(out), *SHORT])  # fmt: skip
    assert rc == 0
    data = json.loads((out / "results.json").read_text())
    adapt = data["adapt"]
    assert adapt["parameters"] == ["payload@tip"]
    assert [e["trial"] for e in adapt["estimates"]] == [1, 2]
    for estimate in adapt["estimates"]:
        assert abs(estimate["values"]["payload@tip.m"] - 0.5) < 1e-3
        assert 0 < estimate["standard_errors"]["payload@tip.m"] < 1e-2
        assert estimate["trials_used"] == estimate["trial"]
    assert data["parameters"]["law"]["adapt"] == ["payload@tip"]
    assert "adapt after trial 2: payload@tip.m = 0.5" in capsys.readouterr().out


def test_no_adapt_no_key(tmp_path: Path) -> None:
    out = tmp_path / "out"
    rc = main(["run", "--law", "model-based", "--trials", "1", "--out", str(out), *SHORT])
    assert rc == 0
    data = json.loads((out / "results.json").read_text())
    assert "adapt" not in data and "adapt" not in data["parameters"]["law"]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--law", "model-based", "--adapt", "payload@nowhere"],
         r"--adapt: adapt: payload frame 'nowhere' not found; valid frames: .*link2, .*tip"),
        (["--law", "pd", "--adapt", "payload@tip"],
         r"--adapt: adapt: only the model-based law adapts its model, got law 'pd'"),
        (["--law", "model-based", "--adapt", "wheels"], r"--adapt: .*unknown 'wheels'"),
        (["--law", "model-based", "--adapt", "payload@tip", "--horizon", "1"],
         r"--adapt: adapt: a trial of 250 samples .* too short"),
    ],
)  # fmt: skip
def test_bad_adapt_is_one_line_exit_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    out = tmp_path / "out"
    rc = main(["run", *SHORT, *extra, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("twolink-ilc run: error: ")
    assert re.search(message, lines[0]), lines[0]
    assert not out.exists()  # checked before any output
