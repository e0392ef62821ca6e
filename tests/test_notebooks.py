"""The notebooks: stored without outputs, generated from their sources, and each one runs to
completion unattended (nbclient, kernel ``python3``: ipykernel on this interpreter).

The runs set ``TWOLINK_FAST=1`` (shorter horizons, fewer trials), ``MPLBACKEND=Agg``,
single-threaded BLAS, and ``TWOLINK_NOTEBOOK_OUT`` (a temporary directory for figures and
HTML replays).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("[0-9][0-9]_*.ipynb"))
EXPECTED = [
    "01_paper_reproduction.ipynb",
    "02_pinocchio_vs_closed_form.ipynb",
    "03_nonlinear_ilc_meshcat.ipynb",
    "04_swap_urdf_parameters.ipynb",
    "05_your_robot.ipynb",
    "06_learning_session.ipynb",
    "07_identify_and_adapt.ipynb",
    "08_franka_session.ipynb",
    "09_tool_path.ipynb",
    "10_transfer.ipynb",
]
#: seconds per cell before the run fails
CELL_TIMEOUT = 600

#: files each notebook must write into TWOLINK_NOTEBOOK_OUT
WRITES = {
    "01_paper_reproduction.ipynb": ["fig3_norm_optimal.png"],
    "03_nonlinear_ilc_meshcat.ipynb": ["nonlinear_ilc.html", "nonlinear_ilc.png"],
    "04_swap_urdf_parameters.ipynb": ["swap_parameters.png"],
    "05_your_robot.ipynb": ["your_robot.png", "your_robot.html"],
    "06_learning_session.ipynb": ["learning_session.png", "learning_session.html"],
    "07_identify_and_adapt.ipynb": ["identify_and_adapt.png"],
    "08_franka_session.ipynb": ["franka_session.png"],
    "09_tool_path.ipynb": ["tool_path.png", "tool_path.html"],
    "10_transfer.ipynb": ["transfer.png"],
}


def test_the_notebooks_are_there() -> None:
    assert [p.name for p in NOTEBOOKS] == EXPECTED


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_stored_without_outputs(path: Path) -> None:
    nb = json.loads(path.read_text(encoding="utf-8"))
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code, "a notebook without code"
    for cell in code:
        assert cell["outputs"] == [], f"cell {cell.get('id')} has outputs"
        assert cell["execution_count"] is None, f"cell {cell.get('id')} has an execution count"
    assert set(nb["metadata"]) <= {"kernelspec", "language_info"}
    assert nb["metadata"]["kernelspec"]["name"] == "python3"


def test_notebooks_are_built_from_their_sources() -> None:
    spec = importlib.util.spec_from_file_location("notebooks_build", NOTEBOOK_DIR / "_build.py")
    assert spec is not None and spec.loader is not None
    build = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build)
    assert build.main(["--check"]) == 0, "run: python notebooks/_build.py"


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_to_completion(
    path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import nbclient
    import nbformat

    out = tmp_path / "out"
    monkeypatch.setenv("TWOLINK_FAST", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    for blas in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # as the suite (conftest.py)
        monkeypatch.setenv(blas, "1")
    monkeypatch.setenv("TWOLINK_NOTEBOOK_OUT", str(out))
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(tmp_path)}},
    )
    client.execute()  # raises CellExecutionError, naming the cell, on any error
    for cell in nb.cells:
        for output in cell.get("outputs", []):
            assert output["output_type"] != "error", output
    for name in WRITES.get(path.name, []):
        written = out / name
        assert written.exists() and written.stat().st_size > 0, f"{name} not written"
