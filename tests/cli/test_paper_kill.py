"""``twolink-ilc paper`` under SIGKILL (issue 14): killed while computing, while writing figures
or while moving its files in, it never leaves a truncated file nor a mixed set in ``--out``;
the next run cleans (or finishes) what it left, and no process outlives the kill."""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from twolink_pin.cli import main
from twolink_pin.paper.figures import FIGURES

REPO = Path(__file__).resolve().parents[2]
#: the same file writing as the default run, in a third of the time
FAST = ("--max-trials", "100", "--no-pinocchio", "--quiet")
PNG_HEAD, PNG_TAIL = b"\x89PNG\r\n\x1a\n", b"IEND\xaeB`\x82"
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def _start(out: Path, log: Path, *extra: str) -> subprocess.Popen[bytes]:
    with open(log, "wb") as err:
        return subprocess.Popen(
            [sys.executable, "-m", "twolink_pin.cli", "paper", "--out", str(out), *FAST, *extra],
            stdout=subprocess.DEVNULL, stderr=err, env=ENV, start_new_session=True,
        )  # fmt: skip


def _session_members(sid: int) -> list[int]:
    """Processes still alive in the session ``sid`` (the killed run's own session)."""
    members = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            with contextlib.suppress(OSError, IndexError, ValueError):
                stat = Path(f"/proc/{entry}/stat").read_text()
                fields = stat.rsplit(")", 1)[1].split()
                if int(fields[3]) == sid and fields[0] != "Z":
                    members.append(int(entry))
    return members


def _visible(out: Path) -> dict[str, str]:
    """sha256 of every output file in ``out`` (hidden staging entries left out), each checked
    to be complete: PNGs from signature to IEND, results.json strict JSON, table.txt whole."""
    digests = {}
    for path in out.iterdir():
        if path.name.startswith("."):
            continue
        data = path.read_bytes()
        if path.suffix == ".png":
            assert data.startswith(PNG_HEAD) and data.endswith(PNG_TAIL), (path.name, len(data))
        elif path.name == "results.json":
            json.loads(data)
        else:
            assert data.endswith(b"\n") and b"| paper" in data, path.name
        digests[path.name] = hashlib.sha256(data).hexdigest()
    return digests


def _wait_for(condition: object, proc: subprocess.Popen[bytes], timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():  # type: ignore[operator]
        assert proc.poll() is None, "the run ended before the kill point"
        assert time.monotonic() < deadline, "the kill point was never reached"
        time.sleep(0.002)


def _staged(out: Path) -> list[str]:
    """Entries in the running job's staging directory (figures, their temporaries); the job may
    move it in while this looks, which reads as empty."""
    names: list[str] = []
    for d in out.glob(".paper-staging-*"):
        try:
            names += [e.name for e in d.iterdir()]
        except (FileNotFoundError, NotADirectoryError):
            continue
    return names


#: runs the command in-process and dies (as abruptly as SIGKILL) after moving `after` files in
DIE_IN_COMMIT = r"""
import os, sys
import twolink_pin._io as io
from twolink_pin.cli import main
out, after = sys.argv[1], int(sys.argv[2])
real, moved = os.replace, []
def replace(src, dst):
    if os.path.dirname(str(dst)) == out:
        if len(moved) == after:
            os._exit(9)
        moved.append(dst)
    real(src, dst)
io.os.replace = replace
main(["paper", "--out", out, *sys.argv[3:]])
"""


@pytest.mark.slow
def test_sigkill_never_leaves_a_truncated_file_or_a_mixed_set(tmp_path: Path) -> None:
    rng = np.random.default_rng(14)
    out = tmp_path / "out"
    out.mkdir()
    (out / ".results.json.k2j3h4.tmp").write_bytes(b"")  # what an older version's kill left
    first = _start(out, tmp_path / "first.log")
    assert first.wait(timeout=120) == 0, (tmp_path / "first.log").read_text()
    old = _visible(out)
    assert sorted(old) == sorted([*FIGURES, "results.json", "table.txt"])
    # the stray temporary is gone; the lock file stays (an flock needs no cleaning)
    assert sorted(p.name for p in out.iterdir()) == sorted([*old, ".paper.lock"])

    for k, point in enumerate(["computing", "figure 0", "figure 3"]):
        proc = _start(out, tmp_path / f"kill{k}.log")
        try:
            if point == "computing":  # the staging directory exists from the start
                _wait_for(lambda: list(out.glob(".paper-staging-*")), proc)
                time.sleep(float(rng.uniform(0.0, 1.0)))
            else:  # while the n-th figure (or its temporary) is being written
                n = int(point.split()[1]) + 1
                _wait_for(lambda n=n: len(_staged(out)) >= n, proc)
                time.sleep(float(rng.uniform(0.0, 0.02)))
        finally:
            os.killpg(proc.pid, signal.SIGKILL)
            assert proc.wait(timeout=30) == -signal.SIGKILL
        assert _session_members(proc.pid) == [], f"orphans after the kill at {point}"
        assert _visible(out) == old, f"the previous set changed after a kill at {point}"
        assert list(out.glob(".paper-staging-*"))  # the kill left its staging directory

    # killed while moving its files in: two figures are new, results.json (moved last) is not
    proc2 = subprocess.run(
        [sys.executable, "-c", DIE_IN_COMMIT, str(out), "2", *FAST],
        capture_output=True, text=True, timeout=120, env=ENV,
    )  # fmt: skip
    assert proc2.returncode == 9, proc2.stderr
    assert list(out.glob(".paper-commit-*"))
    mixed = _visible(out)
    assert mixed["results.json"] == old["results.json"]
    assert sum(mixed[name] != old[name] for name in FIGURES) <= 2

    # the next run finishes that set, then replaces it whole: --no-figures removes the figures
    last = _start(out, tmp_path / "last.log", "--no-figures")
    assert last.wait(timeout=120) == 0, (tmp_path / "last.log").read_text()
    new = _visible(out)
    assert sorted(new) == ["results.json", "table.txt"]
    # no staging, no temporaries
    assert sorted(p.name for p in out.iterdir()) == sorted([*new, ".paper.lock"])
    assert json.loads((out / "results.json").read_text())["figures"] == []


@pytest.mark.parametrize("where", ["/proc/x", "/proc"])
def test_an_unusable_out_is_one_line_naming_the_flag(where: str) -> None:
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
        rc = main(["paper", "--out", where, "--quiet", "--no-figures", "--max-trials", "1"])
    message = stderr.getvalue()
    assert rc == 1
    assert message.count("\n") == 1 and "[Errno" not in message, message
    assert message.startswith("twolink-ilc paper: error: --out: cannot ")
    assert repr(where) in message
