"""``twolink-ilc sweep``: table, JSON, plot and journal; bad ranges exit 1 with a reason."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from twolink_pin.cli import main


def test_sweep_writes_table_json_plot_and_journal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["sweep", "--laws", "model-based,pd", "--m1", "1.0:1.5", "--payload", "0.1",
               "--samples", "2", "--seed", "4", "--trials", "3", "--horizon", "1", "--dt",
               "0.004", "--tol", "1e-4", "--workers", "1", "--no-progress",
               "--out", str(tmp_path)])  # fmt: skip
    assert rc == 0
    out = capsys.readouterr().out
    assert "model-based" in out and "pd" in out
    data = json.loads((tmp_path / "sweep.json").read_text())
    assert set(data["summary"]) == {"model-based", "pd"}
    assert data["ranges"] == {"m1": [1.0, 1.5], "payload": [0.1, 0.1]}
    assert {o["params"]["payload"] for o in data["outcomes"]} == {0.1}
    assert data["setup"]["trials"] == 3 and data["samples"] == 2
    assert (tmp_path / "table.txt").read_text().startswith("converged: RMS error < 0.0001")
    assert (tmp_path / "sweep.png").read_bytes()[:4] == b"\x89PNG"
    assert len((tmp_path / "runs.jsonl").read_text().splitlines()) == 1 + 4  # header + runs


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--m1", "1.5:1.0"], "--m1: expected MIN <= MAX, got '1.5:1.0'"),
        (["--laws", "pd,magic"], "--laws: expected names from"),
        (["--workers", "0"], "--workers: expected an integer >= 1, got 0"),
    ],
)
def test_bad_options_exit_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: list[str], message: str
) -> None:
    assert main(["sweep", "--out", str(tmp_path), "--no-progress", *option]) == 1
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--seed", "-1"], "--seed: expected an integer >= 0 or None, got -1"),
        (["--tol", "-1"], "--tol: expected a finite number > 0, got -1"),
        (["--samples", "0"], "--samples: expected an integer >= 1, got 0"),
        (["--laws", ","], "--laws: expected names from"),
        (["--laws", "pd", "--dt", "0.5", "--horizon", "2"], "--q-cutoff: 2 Hz is at or above"),
    ],
)
def test_bad_options_are_named_before_any_run(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    option: list[str],
    message: str,
) -> None:
    import twolink_pin.experiments.sweeps

    def no_sweep(*args: object, **kwargs: object) -> None:
        raise AssertionError("the sweep ran before the options were checked")

    monkeypatch.setattr(twolink_pin.experiments.sweeps, "sweep", no_sweep)
    assert main(["sweep", "--out", str(tmp_path), "--no-progress", *option]) == 1
    assert message in capsys.readouterr().err


def test_out_that_is_a_file_is_rejected_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import twolink_pin.experiments.sweeps

    monkeypatch.setattr(
        twolink_pin.experiments.sweeps, "sweep", None
    )  # calling it would raise TypeError
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    assert main(["sweep", "--out", str(a_file), "--no-progress"]) == 1
    assert "--out: expected a directory, got the file" in capsys.readouterr().err
    assert a_file.read_text() == "x"
