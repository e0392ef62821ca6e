"""The exported HTML replay in a real browser: headless Chromium opens the file (no server, no
network), renders it with WebGL, and the screenshot shows both link colours.

Skipped when no Chromium is installed (``headless_chromium``: CI installs Debian's
``chromium``; ``TWOLINK_CHROMIUM`` names another binary).
"""

from __future__ import annotations

import colorsys
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from headless_chromium import SIZE, requires_chromium, run_chromium

from twolink_pin import Arm
from twolink_pin.model.urdf_template import LINK1_RGBA, LINK2_RGBA
from twolink_pin.viewer import Replay

pytestmark = pytest.mark.browser


def _run(
    html: Path, tmp: Path, *extra: str, budget_ms: int = 3000, fragment: str = ""
) -> subprocess.CompletedProcess[str]:
    return run_chromium(html.as_uri() + fragment, tmp / "profile", *extra, budget_ms=budget_ms)


@pytest.fixture(scope="module")
def replay_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    t = np.arange(0.0, 4.0 + 1e-9, 0.01)
    trials = [
        np.column_stack([-np.pi / 2 + (1.0 - 0.1 * k) * np.sin(t), 0.8 * np.sin(2 * t)])
        for k in range(3)
    ]
    path = tmp_path_factory.mktemp("replay") / "replay.html"
    Replay(Arm.paper(), trials, 0.01, reference=trials[-1]).to_html(path)
    return path


def _hue_mask(rgb: np.ndarray, rgba: str, tol_deg: float = 10.0) -> np.ndarray:
    """Pixels with the hue of ``rgba`` (under any lighting): saturated, not dark, hue close."""
    target = colorsys.rgb_to_hsv(*(float(c) for c in rgba.split()[:3]))[0] * 360.0
    x = rgb.astype(float) / 255.0
    mx, mn = x.max(axis=2), x.min(axis=2)
    delta = np.where(mx - mn > 0, mx - mn, 1.0)
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    hue = (
        np.select(
            [mx == r, mx == g],
            [((g - b) / delta) % 6.0, (b - r) / delta + 2.0],
            (r - g) / delta + 4.0,
        )
        * 60.0
    )
    saturation = np.where(mx > 0, (mx - mn) / np.where(mx > 0, mx, 1.0), 0.0)
    distance = np.abs((hue - target + 180.0) % 360.0 - 180.0)
    return (saturation > 0.45) & (mx > 0.25) & (distance < tol_deg)


@requires_chromium
def test_screenshot_shows_both_link_colours(replay_file: Path, tmp_path: Path) -> None:
    from PIL import Image

    png = tmp_path / "replay.png"
    for budget in (3000, 10000):  # a second, longer try on a loaded machine
        png.unlink(missing_ok=True)
        proc = _run(replay_file, tmp_path, f"--screenshot={png}", budget_ms=budget)
        assert png.exists() and png.stat().st_size > 0, proc.stderr[-2000:]
        rgb = np.asarray(Image.open(png).convert("RGB"))
        if all(_hue_mask(rgb, c).sum() >= 150 for c in (LINK1_RGBA, LINK2_RGBA)):
            break
    assert rgb.shape[:2] == (SIZE[1], SIZE[0])
    for name, rgba in (("link 1", LINK1_RGBA), ("link 2", LINK2_RGBA)):
        mask = _hue_mask(rgb, rgba)
        assert mask.sum() >= 150, f"{name} colour {rgba} covers only {mask.sum()} pixels"
        rows = np.flatnonzero(mask.any(axis=1))
        # the arm is framed: inside the view, not at the border, and not a speck
        assert rows.min() > 5 and rows.max() < SIZE[1] - 5
    both = _hue_mask(rgb, LINK1_RGBA) | _hue_mask(rgb, LINK2_RGBA)
    rows = np.flatnonzero(both.any(axis=1))
    assert rows.max() - rows.min() > 0.15 * SIZE[1]
    # the rest is the plain grey background (no blue sky gradient of meshcat's default)
    grey = (rgb.max(axis=2).astype(int) - rgb.min(axis=2)) < 12
    assert grey.mean() > 0.8


@requires_chromium
def test_page_script_runs_to_the_end(replay_file: Path, tmp_path: Path) -> None:
    proc = _run(replay_file, tmp_path, "--dump-dom")
    dom = proc.stdout
    assert 'id="replay-trial"' in dom, proc.stderr[-2000:]
    # the selector got "all trials" and the three trials, and the label ticks with the clock
    select = dom.split('id="replay-trial"', 1)[1].split("</select>", 1)[0]
    assert select.count("<option") == 4
    assert "all trials" in select
    # which trial and time the clock has reached depends on how fast the machine renders (in
    # "all trials" the replay goes on to trial 2 after trial 1): any trial, any time in it
    label = dom.split('id="replay-label">', 1)[1].split("<", 1)[0]
    shown = re.fullmatch(r"trial ([123]), t = (\d+\.\d\d) s", label)
    assert shown is not None, label
    assert 0.0 <= float(shown.group(2)) <= 4.0 + 0.01, label


@requires_chromium
def test_address_selects_the_trial(replay_file: Path, tmp_path: Path) -> None:
    # trials are numbered from 1 in the address, as in the labels; -1 is the last
    cases = (("#trial=1", "trial 1, "), ("#trial=2", "trial 2, "), ("#trial=3", "trial 3, "),
             ("#trial=-1", "trial 3, "), ("#trial=-3", "trial 1, "))  # fmt: skip
    for fragment, shown in cases:
        dom = _run(replay_file, tmp_path, "--dump-dom", fragment=fragment).stdout
        label = dom.split('id="replay-label">', 1)[1].split("<", 1)[0]
        assert label.startswith(shown), (fragment, label)
