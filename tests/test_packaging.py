"""A built wheel (not only an editable install) finds the bundled URDF."""

from __future__ import annotations

import importlib.metadata
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from twolink_pin.model import urdf_template

REPO = Path(__file__).resolve().parent.parent
PROBE = (
    "import sys; {prelude}import twolink_pin; p = twolink_pin.bundled_urdf_path(); "
    "print(twolink_pin.__file__); print(p)"
)


def _editable() -> bool | None:
    """True/False for an editable/regular install of twolink-ilc; None if not installed."""
    try:
        dist = importlib.metadata.distribution("twolink-ilc")
    except importlib.metadata.PackageNotFoundError:
        return None
    text = dist.read_text("direct_url.json")
    return bool(text and json.loads(text).get("dir_info", {}).get("editable", False))


def _probe(cwd: Path, prelude: str = "") -> tuple[Path, Path]:
    out = subprocess.run(
        [sys.executable, "-I", "-c", PROBE.format(prelude=prelude)],
        cwd=cwd,
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    ).stdout.split("\n")
    return Path(out[0]), Path(out[1])


def test_installed_package_finds_bundled_urdf(tmp_path: Path) -> None:
    editable = _editable()
    if editable is None or editable:
        pytest.skip("twolink-ilc is not installed, or installed editable")
    module, urdf = _probe(tmp_path)
    assert urdf.is_file()
    assert urdf.parent == module.parent / "_urdf"
    assert urdf.read_text(encoding="utf-8") == urdf_template.render()


@pytest.mark.slow
def test_built_wheel_finds_bundled_urdf(tmp_path: Path) -> None:
    if importlib.util.find_spec("hatchling") is None:
        pytest.skip("hatchling is not installed: cannot build the wheel offline")
    wheels, target = tmp_path / "wheels", tmp_path / "site"
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run(
        [*pip, "wheel", "--no-deps", "--no-build-isolation", "--no-index", "-w", wheels, REPO],
        check=True,
        timeout=300,
        capture_output=True,
    )
    (wheel,) = wheels.glob("twolink_ilc-*.whl")
    subprocess.run(
        [*pip, "install", "--no-deps", "--no-index", "--target", target, wheel],
        check=True,
        timeout=300,
        capture_output=True,
    )
    module, urdf = _probe(tmp_path, prelude=f"sys.path.insert(0, {str(target)!r}); ")
    assert module.is_relative_to(target), module
    assert urdf == target / "twolink_pin" / "_urdf" / "two_link.urdf"
    assert urdf.read_text(encoding="utf-8") == urdf_template.render()
