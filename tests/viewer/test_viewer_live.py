"""The live meshcat viewer: a server on 127.0.0.1 only, that takes commands and closes cleanly.

No browser: the test talks to the server over ZeroMQ and HTTP on the loopback interface.
"""

from __future__ import annotations

import sys
import urllib.request
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pytest

from twolink_pin import Arm
from twolink_pin.exceptions import InputError
from twolink_pin.viewer import LiveViewer, Replay, ViewerError


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as in /proc/net/tcp*) listening on ``port``."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        path = Path(table)
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            address, hex_port = fields[1].split(":")
            if fields[3] == "0A" and int(hex_port, 16) == port:
                found.append(address)
    return found


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/net/tcp")
def test_live_viewer_binds_loopback_takes_a_replay_and_closes() -> None:
    t = np.linspace(0.0, 1.0, 51)
    q = np.column_stack([-np.pi / 2 + np.sin(t), np.sin(2 * t)])
    with LiveViewer(timeout=60.0, start_timeout=300.0) as viewer:
        web, zmq = urlparse(viewer.url), urlparse(viewer.zmq_url)
        assert web.hostname == "127.0.0.1" and zmq.hostname == "127.0.0.1"
        for port in (web.port, zmq.port):
            assert port is not None
            addresses = _listening(port)
            assert addresses, f"nothing listens on port {port}"
            assert set(addresses) == {"0100007F"}, f"port {port} listens on {addresses}"
        Replay(Arm.paper(), q, 0.02, reference=q).show(viewer)
        vis = viewer.visualizer  # meshcat's own client on the same server
        assert vis.url() == viewer.url
        vis["probe"].delete()
        with urllib.request.urlopen(viewer.url, timeout=60) as response:
            assert b"main.min.js" in response.read()
        proc = viewer._proc
    assert viewer.closed
    assert proc.poll() is not None
    with pytest.raises(ViewerError, match=r"viewer: closed; create a new LiveViewer"):
        viewer.send({"type": "delete", "path": "/meshcat"})
    viewer.close()  # idempotent


# the real server, started 3 s late: a machine so loaded that start-up takes longer than the
# request time-out
_SLOW_SERVER = (
    "import runpy, time; time.sleep(3); "
    "runpy.run_module('twolink_pin.viewer.server', run_name='__main__')"
)


def test_live_viewer_reports_a_dead_server(monkeypatch: pytest.MonkeyPatch) -> None:
    import twolink_pin.viewer.live as live

    monkeypatch.setattr(live, "server_command", lambda: [sys.executable, "-c", _SLOW_SERVER])
    # a slow start-up is allowed; the short time-out is for requests only, and a killed
    # server never answers, so the request fails however loaded the machine is
    viewer = LiveViewer(timeout=2.0, start_timeout=300.0)
    try:
        viewer._proc.kill()
        viewer._proc.wait(timeout=60)
        with pytest.raises(ViewerError, match=r"did not answer within 2 s"):
            viewer.delete()
    finally:
        viewer.close()


def test_live_viewer_checks_its_time_outs() -> None:
    with pytest.raises(InputError, match=r"timeout: expected a value > 0, got 0"):
        LiveViewer(timeout=0.0)
    with pytest.raises(InputError, match=r"start_timeout: expected a finite number, got nan"):
        LiveViewer(start_timeout=float("nan"))


@pytest.mark.parametrize(
    ("code", "start_timeout", "message"),
    [
        # the exit is seen however long the interpreter takes to start (here 2 s)
        (
            "import sys, time; time.sleep(2); sys.exit(3)",
            300.0,
            r"meshcat server exited with status 3 on start-up",
        ),
        # a server that never prints its URLs is given up on after start_timeout
        ("import time; time.sleep(600)", 1.0, r"meshcat server did not start within 1 s"),
    ],
)
def test_live_viewer_start_up_failures(
    code: str, start_timeout: float, message: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    import twolink_pin.viewer.live as live

    started: list[object] = []
    real_popen = live.subprocess.Popen

    def popen(*args: object, **kwargs: object) -> object:
        proc = real_popen(*args, **kwargs)  # type: ignore[call-overload]
        started.append(proc)
        return proc

    monkeypatch.setattr(live, "server_command", lambda: [sys.executable, "-c", code])
    monkeypatch.setattr(live.subprocess, "Popen", popen)
    with pytest.raises(ViewerError, match=message):
        LiveViewer(timeout=1.0, start_timeout=start_timeout)
    assert started and all(p.poll() is not None for p in started)  # type: ignore[attr-defined]
