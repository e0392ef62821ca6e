"""Headless Chromium for the browser tests: found once, run on a file (no server, no network)
with a generous wall-clock limit; a browser that does not exit in it has its whole process
group killed and is run once more with a fresh profile.

One screenshot of the UR5 replay (1.2 MB of page, meshes drawn by SwiftShader, software WebGL)
takes 40-60 s on a quiet 2-core machine; with both cores kept busy by other work it once took
more than 180 s, this module's earlier limit, and failed CI. Hence :data:`TIMEOUT`.

Skipped when no Chromium is installed (CI installs Debian's ``chromium``); set
``TWOLINK_CHROMIUM`` to the browser's path to use another binary.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")
#: the window [px]
SIZE = (800, 600)
#: runs of one page before a hang fails the test
ATTEMPTS = 2
#: the wall-clock limit of one run [s]: 10x a quiet machine's slowest page
TIMEOUT = 600.0


def find_chromium() -> str | None:
    """``$TWOLINK_CHROMIUM``, else the first of :data:`NAMES` on ``PATH``."""
    explicit = os.environ.get("TWOLINK_CHROMIUM")
    if explicit:
        return explicit
    return next((found for found in map(shutil.which, NAMES) if found), None)


CHROMIUM = find_chromium()
if CHROMIUM is None and os.environ.get("CI"):
    # CI installs Chromium (.ci/run): a missing one there is a failure, never a silent skip
    raise RuntimeError("CI is set but no Chromium was found: .ci/run should have installed it")
requires_chromium = pytest.mark.skipif(
    CHROMIUM is None,
    reason=f"no Chromium found (looked for {', '.join(NAMES)} on PATH and $TWOLINK_CHROMIUM); "
    "install Debian's chromium (apt-get install chromium) to run the browser test",
)


def run_chromium(
    url: str, profile: Path, *extra: str, budget_ms: int = 3000
) -> subprocess.CompletedProcess[str]:
    """Chromium headless on ``url`` with ``extra`` flags (``--screenshot=...``, ``--dump-dom``)
    and ``budget_ms`` of virtual time; its profile under ``profile``.

    Raises:
        AssertionError: it did not exit within :data:`TIMEOUT` in :data:`ATTEMPTS` runs.
    """
    assert CHROMIUM is not None
    base = [
        CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
        "--enable-unsafe-swiftshader",  # software WebGL, needed without a GPU
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--disable-extensions", "--no-first-run", "--hide-scrollbars",
        f"--window-size={SIZE[0]},{SIZE[1]}", f"--virtual-time-budget={budget_ms}", *extra,
    ]  # fmt: skip
    for attempt in range(ATTEMPTS):
        args = [*base, f"--user-data-dir={profile}-{attempt}", url]
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)  # fmt: skip
        try:
            out, err = proc.communicate(timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)  # the browser and its renderer, GPU, ... children
            proc.communicate()
            continue
        return subprocess.CompletedProcess(args, proc.returncode, out, err)
    raise AssertionError(f"Chromium did not exit within {TIMEOUT:g} s, {ATTEMPTS} times: {url}")
