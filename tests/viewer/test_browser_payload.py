"""A UR5 replay in a real browser: headless Chromium renders the exported HTML (no server, no
network), and the screenshot shows the payload of ``arm.with_payload`` in its own colour, which
a replay of the same arm without the payload does not have.

Skipped when no Chromium is installed (set ``TWOLINK_CHROMIUM`` to use another binary), as
``test_browser.py``.
"""

from __future__ import annotations

import colorsys
from pathlib import Path

import numpy as np
import pytest
from headless_chromium import SIZE, requires_chromium, run_chromium

from twolink_pin import Arm
from twolink_pin.model.example_robots import example_robot_urdf
from twolink_pin.model.urdf_edits import PAYLOAD_RGBA
from twolink_pin.viewer import Replay

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # two browser runs: ~20-40 s

#: the UR5 reaching forward, its flange turned towards the camera
Q_UR5 = np.array([0.3, -1.2, 1.4, -0.6, -1.5, 0.0])


def _screenshot(html: Path, png: Path, budget_ms: int) -> np.ndarray:
    from PIL import Image

    png.unlink(missing_ok=True)
    proc = run_chromium(html.as_uri(), png.parent / "profile", f"--screenshot={png}",
                        budget_ms=budget_ms)  # fmt: skip
    assert png.exists() and png.stat().st_size > 0, proc.stderr[-2000:]
    return np.asarray(Image.open(png).convert("RGB"))


def _payload_pixels(rgb: np.ndarray, tol_deg: float = 12.0) -> np.ndarray:
    """Pixels of the payload's hue (magenta, under any lighting): saturated, bright enough."""
    target = colorsys.rgb_to_hsv(*PAYLOAD_RGBA[:3])[0] * 360.0
    x = rgb.astype(float) / 255.0
    mx, mn = x.max(axis=2), x.min(axis=2)
    delta = np.where(mx - mn > 0, mx - mn, 1.0)
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    hue = 60.0 * np.select(
        [mx == r, mx == g], [((g - b) / delta) % 6.0, (b - r) / delta + 2.0], (r - g) / delta + 4.0
    )
    saturation = np.where(mx > 0, (mx - mn) / np.where(mx > 0, mx, 1.0), 0.0)
    distance = np.abs((hue - target + 180.0) % 360.0 - 180.0)
    return np.asarray((saturation > 0.45) & (mx > 0.25) & (distance < tol_deg))


def _drawn(rgb: np.ndarray) -> int:
    """Pixels that differ from the background (each row's median: the arm covers less)."""
    background = np.median(rgb.astype(float), axis=1, keepdims=True)
    return int((np.abs(rgb - background).sum(axis=2) > 30).sum())


def _replay(arm: Arm, path: Path) -> Path:
    t = np.linspace(0.0, 1.0, 51)[:, None]
    trials = [Q_UR5 + 0.05 * (k + 1) * np.sin(np.pi * t) for k in range(2)]
    return Replay(arm, trials, 0.02, reference=trials[0]).to_html(path)


@requires_chromium
def test_ur5_replay_shows_the_payload(tmp_path: Path) -> None:
    ur5 = Arm.from_urdf(example_robot_urdf("ur5_robot"))
    loaded = _replay(ur5.with_payload(1.0, "tool0"), tmp_path / "payload.html")
    bare = _replay(ur5, tmp_path / "bare.html")
    for budget in (3000, 10000):  # a second, longer try on a loaded machine
        with_payload = _screenshot(loaded, tmp_path / "payload.png", budget)
        if _payload_pixels(with_payload).sum() >= 150:
            break
    mask = _payload_pixels(with_payload)
    assert mask.sum() >= 150, f"the payload covers {mask.sum()} pixels"
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    # one compact blob inside the view (a sphere), not a colour cast over the image
    assert rows.min() > 5 and rows.max() < SIZE[1] - 5
    assert cols.min() > 5 and cols.max() < SIZE[0] - 5
    assert np.ptp(rows) < 0.3 * SIZE[1] and np.ptp(cols) < 0.3 * SIZE[0]
    # the arm without the payload: drawn, in the same place, and nowhere magenta
    without = _screenshot(bare, tmp_path / "bare.png", budget)
    assert _payload_pixels(without).sum() == 0
    assert _drawn(without) > 5000 and _drawn(with_payload) > 5000
