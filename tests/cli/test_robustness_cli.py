"""``twolink-ilc robustness``: bad options, a small run's files, docs/robustness.md's table."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from doc_tables import cell_mismatch

from twolink_pin.cli import main

DOC = Path(__file__).resolve().parents[2] / "docs" / "robustness.md"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--effects", "wind"], "--effects: effects: expected names from friction, lag"),
        (["--laws", "magic"], "--laws: laws: expected names from p, d, pd"),
        (["--coulomb", "-1"], "--coulomb: expected a finite number >= 0"),
        (["--limit-fraction", "0"], "--limit-fraction: expected a finite number > 0"),
        (["--samples", "0"], "--samples: expected an integer >= 1"),
        (["--delay", "-1"], "--delay: expected an integer >= 0"),
    ],
)
def test_bad_options(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["robustness", *argv, "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(re.escape(message), err)
    assert not out.exists()


def test_small_run_writes_its_files(tmp_path: Path) -> None:
    rc = main(["robustness", "--laws", "model-based", "--effects", "friction", "--horizon",
               "0.3", "--trials", "2", "--workers", "1", "--out", str(tmp_path)])  # fmt: skip
    assert rc == 0
    data = json.loads((tmp_path / "robustness.json").read_text())
    assert data["cases"] == ["none", "friction", "all"]
    assert (tmp_path / "robustness.png").stat().st_size > 0
    assert "| model-based | friction |" in (tmp_path / "robustness.md").read_text()


@pytest.mark.slow
def test_doc_table_is_the_commands_output(tmp_path: Path) -> None:
    text = DOC.read_text()
    command = re.search(r"^    twolink-ilc (robustness .*)$", text, re.M)
    assert command is not None
    assert main([*command.group(1).split(), "--out", str(tmp_path)]) == 0
    pasted = text.split("<!-- table:start -->\n")[1].split("<!-- table:end -->")[0]
    printed = (tmp_path / "robustness.md").read_text()
    doc_rows, run_rows = pasted.strip().splitlines(), printed.strip().splitlines()
    assert len(doc_rows) == len(run_rows)
    # the same words and counts; numbers to the 3 digits stated (errors below 1e-6 are
    # at the solver's and the CPU's rounding level: they only have to stay below it)
    for d, r in zip(doc_rows, run_rows, strict=True):
        assert cell_mismatch(d, r, rtol=1e-2, floor=1e-6) is None, (d, r)
