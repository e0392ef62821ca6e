"""``twolink-ilc paper`` end to end: exit status, table, results.json, figures, failures."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from twolink_pin import paper
from twolink_pin.cli import main
from twolink_pin.cli.paper import _ProgressLine
from twolink_pin.paper.figures import FIGURES

LINKS = ("link1", "link2")


@pytest.fixture(scope="module")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The default command (what the README shows), run once for the module."""
    out = tmp_path_factory.mktemp("paper")
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        rc = main(["paper", "--out", str(out)])
    results = json.loads((out / "results.json").read_text())
    return {
        "rc": rc,
        "out": out,
        "stdout": stdout.getvalue(),
        "stderr": stderr.getvalue(),
        "results": results,
    }


def test_default_run_succeeds_and_prints_the_table(default_run: dict[str, Any]) -> None:
    assert default_run["rc"] == 0
    text = default_run["stdout"]
    header = [cell.strip() for cell in text.splitlines()[0].split("|")]
    assert header == ["quantity", "paper", "reproduced", "note"]
    for label in (
        "open loop: settling time, link 1",
        "PID (ki only): settling time, link 2",
        "ILC eq. 8: D-type as written",
        "ILC Pinocchio: norm-optimal",
    ):
        assert label in text
    assert "114.6 s" in text and "65.5 s" in text
    # not a terminal: no progress line on stderr
    assert "\r" not in default_run["stderr"] and "trial" not in default_run["stderr"]
    table = (default_run["out"] / "table.txt").read_text()
    assert "| paper" in table and "reproduced" in table


def test_results_json_has_the_documented_keys(default_run: dict[str, Any]) -> None:
    r = default_run["results"]
    for link in LINKS:
        assert isinstance(r["open_loop"][link]["settling_time_s"], float)
        assert isinstance(r["open_loop"][link]["steady_state_error"], float)
        assert isinstance(r["pid"][link]["settling_time_s"], float)
        assert 0.0 < r["pid"][link]["output_at_horizon_rad"] < 1.0  # far from settled at 8 s
        assert r["open_loop"]["paper_band"][link]["band"] > 0.02
    poles = np.array(r["pinocchio_model"]["poles"])
    assert poles.shape == (4, 2) and np.all(np.abs(poles[:, 0]) < 1e-9)  # undamped
    for section in ("ilc", "ilc_pinocchio"):
        assert {"dtype_literal", "dtype", "norm_optimal", "inverse"} <= set(r[section])
        for law in r[section].values():
            assert isinstance(law["trials"], int) and law["trials"] >= 1
            assert isinstance(law["converged"], bool)
            assert len(law["max_error"]) == law["trials"]
            assert all(isinstance(x, float) for x in law["max_error"])
    assert not list(default_run["out"].glob(".*.tmp"))


def test_numbers_that_reproduce(default_run: dict[str, Any]) -> None:
    r = default_run["results"]
    for i, link in enumerate(LINKS):
        # steady-state error within one percentage point
        sse = r["open_loop"][link]["steady_state_error"]
        assert abs(sse - paper.OPEN_LOOP_STEADY_STATE_ERROR[i]) < 0.01
        # PID settling within 0.5 s, SISO and MIMO, zero steady-state error
        pid = r["pid"][link]
        assert abs(pid["settling_time_s"] - paper.PID_SETTLING_TIME_S[i]) < 0.5
        assert abs(pid["mimo_settling_time_s"] - paper.PID_SETTLING_TIME_S[i]) < 0.5
        assert pid["steady_state_error"] < 1e-9
    ilc = r["ilc"]
    fast = [k for k, law in ilc.items() if law["converged"] and law["trials"] <= 10]
    assert fast, "no law reached max |e| < 0.05 within 10 trials on eq. 8"
    for law in ilc.values():
        if law["converged"]:
            assert law["max_error"][-1] < paper.TOL <= min(law["max_error"][:-1], default=1.0)
    # the paper's D-type as written never meets the stop rule; the aligned one does, slowly,
    # exactly when the analysis says
    assert not ilc["dtype_literal"]["converged"]
    assert ilc["dtype"]["converged"] and ilc["dtype"]["trials"] > 1000
    assert ilc["dtype"]["trials"] == ilc["dtype"]["analysis"]["predicted_trials"]


def test_every_prediction_matches_its_run(default_run: dict[str, Any]) -> None:
    """ilc.analyze and ilc.run use the same stop and divergence rules, on both plants."""
    r = default_run["results"]
    for section in ("ilc", "ilc_pinocchio"):
        for key, law in r[section].items():
            an = law["analysis"]
            assert an["predicted_status"] == law["status"], (section, key)
            if law["converged"]:
                assert an["predicted_trials"] == law["trials"], (section, key)
            else:
                assert an["predicted_trials"] is None, (section, key)
    # the row the review caught: converged in 8192 trials while the table said "> 10000"
    pin = r["ilc_pinocchio"]["dtype"]
    assert pin["converged"] and pin["analysis"]["predicted_trials"] == pin["trials"]
    row = next(
        line for line in default_run["stdout"].splitlines() if "Pinocchio: D-type, Ar" in line
    )
    assert f"{pin['trials']} trials" in row and f"predicted {pin['trials']};" in row


def test_pick_gain_row_says_whether_the_gain_is_monotonic(default_run: dict[str, Any]) -> None:
    r = default_run["results"]
    seen = set()
    for section in ("ilc", "ilc_pinocchio"):
        law = r[section]["dtype_monotonic"]
        choice = law["pick_gain"]
        seen.add(choice["monotonic"])
        assert choice["monotonic"] == (choice["monotonic_norm"] < 1) == law["analysis"]["monotonic"]
        assert ("(not monotonic)" in law["title"]) != choice["monotonic"]
        assert ("monotonic gain" in law["title"]) == choice["monotonic"]
    assert seen == {True, False}  # eq. 8: 1 - 3.2e-6; Pinocchio: 1 + 5e-9
    assert "Pinocchio: D-type, best gain by ilc.pick_gain (not monotonic)" in default_run["stdout"]


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.split("|")]


def test_docs_table_is_the_current_output(default_run: dict[str, Any]) -> None:
    """docs/reproduction.md pastes the table: same rows, same words, and the same numbers to
    the digits the docs state (numbers past 1e6, blow-ups and trial bounds that rounding can
    move, are masked; numbers below 1e-6, such as a dead-beat law's rho of ~1e-13, are
    rounding noise that differs between CPUs and only have to stay below 1e-6)."""
    import re

    from doc_tables import cell_mismatch

    doc = (Path(__file__).parents[2] / "docs" / "reproduction.md").read_text(encoding="utf-8")
    block = doc.split("```\nquantity", 1)[1].split("```", 1)[0]
    doc_rows = [_cells(x) for x in block.splitlines()[2:] if x.strip()]
    run_rows = [_cells(x) for x in default_run["stdout"].splitlines()[2:] if "|" in x]
    assert [r[0] for r in doc_rows] == [r[0] for r in run_rows]
    big = re.compile(r"\d\.\d+e\+(0[6-9]|[1-9]\d)|\d{8,}")
    for d, r in zip(doc_rows, run_rows, strict=True):
        for cd, cr in zip(d[1:], r[1:], strict=True):
            why = cell_mismatch(big.sub("#", cd), big.sub("#", cr), rtol=1e-3, floor=1e-6)
            assert why is None, (d[0], why)


def test_figures_exist_and_are_pngs(default_run: dict[str, Any]) -> None:
    assert default_run["results"]["figures"] == list(FIGURES)
    for name in FIGURES:
        data = (default_run["out"] / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        assert len(data) > 10_000, name


def test_bad_gain_fails_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["paper", "--out", str(tmp_path), "--gain", "-1", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1
    assert len(err.strip().splitlines()) == 1 and "gain" in err
    assert not (tmp_path / "results.json").exists()


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--gain", "nan", "--gain: expected a finite number > 0, got nan"),
        ("--gain", "0", "--gain: expected a finite number > 0, got 0"),
        ("--max-trials", "0", "--max-trials: expected an integer >= 1, got 0"),
    ],
)
def test_bad_option_names_the_flag_and_creates_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str, value: str, message: str
) -> None:
    out = tmp_path / "never"
    rc = main(["paper", "--out", str(out), option, value, "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1
    assert err.strip() == f"twolink-ilc paper: error: {message}"
    assert not out.exists()


def test_out_that_is_a_file_fails_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "taken"
    target.write_text("x")
    rc = main(["paper", "--out", str(target), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1
    assert len(err.strip().splitlines()) == 1 and "--out" in err


def test_progress_line_overwrites_and_clears() -> None:
    stream = io.StringIO()
    line = _ProgressLine(stream)
    line("dtype", 1, 1.08)
    line.close()
    text = stream.getvalue()
    assert text.startswith("\r  dtype: trial 1, max |e| = 1.08")
    assert text.endswith("\r") and "\n" not in text


def _console_script() -> str | None:
    here = Path(sys.executable).parent
    return shutil.which("twolink-ilc", path=str(here)) or shutil.which("twolink-ilc")


def test_installed_console_script(tmp_path: Path) -> None:
    script = _console_script()
    if script is None:
        pytest.skip("twolink-ilc console script not installed")
    out = tmp_path / "res"
    proc = subprocess.run(
        [
            script,
            "paper",
            "--out",
            str(out),
            "--quiet",
            "--no-figures",
            "--no-pinocchio",
            "--max-trials",
            "50",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == ""  # --quiet
    assert "\r" not in proc.stderr and "trial" not in proc.stderr  # no progress off a terminal
    r = json.loads((out / "results.json").read_text())
    assert r["figures"] == [] and "ilc_pinocchio" not in r
    assert r["ilc"]["dtype"]["trials"] == 50 and not r["ilc"]["dtype"]["converged"]
    assert r["ilc"]["norm_optimal"]["converged"]
