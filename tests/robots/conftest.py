"""The robot tests' servers: franky-sim (a MuJoCo FR3 behind libfranka's network protocol) in
its own process, bound to 127.0.0.1 only, started and stopped here.

A client in the same process as the server deadlocks (the binding holds the GIL while it
connects), so the server is always a subprocess. One server per test module (its fixture is
module-scoped); a test that kills its server starts its own with :func:`start_server`.

A fault injected in mid-trial (:func:`in_motion`) waits for the motion to begin, not for a time
after the call: on a busy machine the call can take longer to reach its loop than any fixed
delay (a SIGTERM sent 50 ms after the call once arrived before the runner's handler and ended
the whole test run).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

HOST = "127.0.0.1"
REFLEX_SIM = Path(__file__).with_name("reflex_sim.py")
READY = "Connect to the server"
URDF_NAME = "fr3.urdf"
FINGERS = ("fr3_finger_joint1", "fr3_finger_joint2")


def fr3_urdf() -> str:
    """The FR3's URDF shipped with franky-sim (fingers: lock them with :data:`FINGERS`)."""
    import franky_sim.urdf

    path = franky_sim.urdf.URDF_PATH.parent / URDF_NAME
    assert path.is_file(), path
    return str(path)


def start_server(reflex: bool = False, timeout: float = 180.0) -> subprocess.Popen[str]:
    """franky-sim (``--simulator mujoco --hostname 127.0.0.1``) in a subprocess, once it says
    it is ready; with ``reflex``, the same with the collision reflex emulated
    (``reflex_sim.py``)."""
    args = ["--simulator", "mujoco", "--hostname", HOST]
    cmd = [sys.executable, str(REFLEX_SIM), *args] if reflex else [
        sys.executable, "-m", "franky_sim.run_server", *args
    ]  # fmt: skip
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
    )
    assert proc.stdout is not None
    lines: list[str] = []
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                break
            lines.append(line)
            if READY in line:
                return proc
        raise RuntimeError(f"franky-sim did not start: {''.join(lines)[-2000:]}")
    except BaseException:
        stop_server(proc)
        raise


def stop_server(proc: subprocess.Popen[str]) -> None:
    """Kill the server and reap it."""
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=30)
    if proc.stdout is not None:
        proc.stdout.close()


@pytest.fixture(scope="module")
def franky_server() -> Iterator[str]:
    """A franky-sim server for the module; yields its host."""
    proc = start_server()
    try:
        yield HOST
    finally:
        stop_server(proc)


def in_motion(
    action: Callable[[], object], delay: float, timeout: float = 120.0
) -> threading.Thread:
    """A started thread that calls ``action`` ``delay`` s after a runner's motion has begun, if
    it is still running then. A runner installs its own SIGTERM handler only while a motion
    runs (``robots.loop_runner.Interrupts``), so the handler tells; call this after any homing,
    just before the run, and join the thread after it."""
    before = signal.getsignal(signal.SIGTERM)

    def go() -> None:
        deadline = time.monotonic() + timeout
        while signal.getsignal(signal.SIGTERM) is before:
            if time.monotonic() > deadline:
                return
            time.sleep(0.001)
        time.sleep(delay)
        if signal.getsignal(signal.SIGTERM) is not before:
            action()

    thread = threading.Thread(target=go, daemon=True)
    thread.start()
    return thread
