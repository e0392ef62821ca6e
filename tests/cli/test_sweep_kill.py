"""``twolink-ilc sweep`` under ``SIGKILL`` (issue 14, "Files under SIGKILL").

A wrapper runs the real command in a subprocess and kills it with ``SIGKILL`` at a seeded
point: after the k-th run reaches the journal (workers still running), or just before the k-th
atomic rename or ``fsync`` in the output directory (a temporary file written, not yet in
place). Each time, into a directory that holds an *older* sweep's files:

- no file in the directory is truncated, and the outputs present are the new sweep's own
  (never the old sweep's beside the new journal);
- no worker process outlives the killed sweep (within a few seconds);
- ``sweep --resume`` then removes the stray temporaries and writes the same ``sweep.json``
  (wall times aside), table and plot as an uninterrupted sweep.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from twolink_pin.cli import main

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="reads /proc and forks (Linux)"
)
ROOT = Path(__file__).resolve().parents[2]
#: 6 runs of 0.4 s at 4 ms, 2 trials, on 2 worker processes
SWEEP = ["sweep", "--laws", "pd", "--m1", "1.0:1.5", "--payload", "0:0.2", "--samples", "6",
         "--trials", "2", "--horizon", "0.4", "--dt", "0.004", "--tol", "1e-4", "--workers", "2",
         "--no-progress"]  # fmt: skip
RUNS = 6

_WRAPPER = r"""
import json, os, signal, sys

mode, point, pids_file, *argv = sys.argv[1:]
point = int(point)
out = os.path.abspath(argv[argv.index("--out") + 1])
count = 0


def children():
    pids = []
    for task in os.listdir("/proc/self/task"):
        with open(f"/proc/self/task/{task}/children") as fh:
            pids += [int(p) for p in fh.read().split()]
    return pids


def hit():
    global count
    count += 1
    if count == point:
        with open(pids_file, "w") as fh:
            json.dump(children(), fh)
        os.kill(os.getpid(), signal.SIGKILL)


if mode == "append":  # after the k-th run is journalled
    from twolink_pin.experiments import sweep_journal

    real_append = sweep_journal.Journal.append

    def append(self, run):
        real_append(self, run)
        hit()

    sweep_journal.Journal.append = append
elif mode == "replace":  # just before the k-th rename into the output directory
    real_replace = os.replace

    def replace(src, dst, **kwargs):
        if os.path.dirname(os.path.abspath(dst)) == out:
            hit()
        return real_replace(src, dst, **kwargs)

    os.replace = replace
elif mode == "fsync":  # a temporary file of the output directory written, not yet renamed
    real_fsync = os.fsync

    def fsync(fd):
        real_fsync(fd)
        if os.path.dirname(os.readlink(f"/proc/self/fd/{fd}")) == out:
            hit()

    os.fsync = fsync
from twolink_pin.cli import main

sys.exit(main(argv))
"""

#: the kill points, a seeded draw: 2 during the runs, 3 while the outputs are written (renames
#: 1 and fsyncs 1 are the journal's header; 2, 3, 4 are table.txt, sweep.png, sweep.json)
_RNG = np.random.default_rng(14)
POINTS = [("append", int(k)) for k in sorted(_RNG.choice(np.arange(1, RUNS), 2, replace=False))]
POINTS += [
    (str(m), int(k))
    for m, k in zip(_RNG.choice(["replace", "fsync"], 3), _RNG.choice([2, 3, 4], 3, replace=False),
                    strict=True)
]  # fmt: skip


def _comparable(path: Path) -> dict[str, Any]:
    data = json.loads(path.read_text())
    for outcome in data["outcomes"]:
        outcome.pop("wall_time_s")
    return data  # type: ignore[no-any-return]


def _sweep(out: Path, *extra: str) -> None:
    assert main([*SWEEP, "--out", str(out), *extra]) == 0


@pytest.fixture(scope="module")
def dirs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """An uninterrupted sweep (the reference) and an older sweep (seed 1) to write over."""
    base = tmp_path_factory.mktemp("sweeps")
    _sweep(base / "reference")
    _sweep(base / "older", "--seed", "1")
    return {"reference": base / "reference", "older": base / "older"}


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return True
    return state in ("Z", "X")


def _wait_gone(pids: list[int], seconds: float = 5.0) -> list[int]:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        alive = [p for p in pids if not _gone(p)]
        if not alive:
            return []
        time.sleep(0.1)
    return [p for p in pids if not _gone(p)]


def _kill_left(pids: list[int]) -> None:
    """SIGKILL the given worker processes of a failed case, if any is still there."""
    for pid in pids:
        if not _gone(pid):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


def _env() -> dict[str, str]:
    path = os.environ.get("PYTHONPATH", "")
    return {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{path}" if path else str(ROOT)}


def _check_complete(out: Path, reference: Path) -> None:
    """Every file whole; the outputs present are exactly the reference's (the new sweep's)."""
    for line in (out / "runs.jsonl").read_text().splitlines():
        json.loads(line)  # whole lines only
    assert (out / "runs.jsonl").read_text().endswith("\n")
    head = json.loads((out / "runs.jsonl").read_text().splitlines()[0])
    assert head["sweep"]["seed"] == 0  # the new sweep's journal
    for name in ("table.txt", "sweep.png"):
        if (out / name).exists():
            assert (out / name).read_bytes() == (reference / name).read_bytes(), name
    if (out / "sweep.json").exists():
        assert (out / "table.txt").exists() and (out / "sweep.png").exists()  # the set, JSON last
        assert _comparable(out / "sweep.json") == _comparable(reference / "sweep.json")


def _check_kill_and_resume(tmp_path: Path, dirs: dict[str, Path], mode: str, point: int) -> None:
    out = tmp_path / "out"
    shutil.copytree(dirs["older"], out)
    wrapper, pids = tmp_path / "wrapper.py", tmp_path / "pids.json"
    wrapper.write_text(_WRAPPER)
    log = tmp_path / "stderr.txt"
    with log.open("w") as err:  # a file, not a pipe: an orphan holding it would block a read
        done = subprocess.run(
            [sys.executable, str(wrapper), mode, str(point), str(pids), *SWEEP, "--out", str(out)],
            stdout=subprocess.DEVNULL, stderr=err, timeout=240, env=_env(), cwd=tmp_path,
        )  # fmt: skip
    assert done.returncode == -signal.SIGKILL, log.read_text()
    workers = json.loads(pids.read_text())
    try:
        if mode == "append":
            assert workers  # killed with its pool running
            journal = (out / "runs.jsonl").read_text().splitlines()
            assert len(journal) == 1 + point
        assert _wait_gone(workers) == [], "workers outlived the killed sweep"
    finally:
        _kill_left(workers)
    _check_complete(out, dirs["reference"])
    if mode == "fsync":
        assert list(out.glob(".*.tmp"))  # the kill left a temporary behind
    _sweep(out, "--resume")
    assert sorted(out.glob(".*.tmp")) == []  # cleaned
    assert _comparable(out / "sweep.json") == _comparable(dirs["reference"] / "sweep.json")
    for name in ("table.txt", "sweep.png"):
        assert (out / name).read_bytes() == (dirs["reference"] / name).read_bytes()


def test_a_kill_during_the_runs_loses_only_runs_in_flight(
    tmp_path: Path, dirs: dict[str, Path]
) -> None:
    _check_kill_and_resume(tmp_path, dirs, *POINTS[0])


@pytest.mark.slow
@pytest.mark.parametrize(("mode", "point"), POINTS[1:])
def test_a_kill_at_a_seeded_point_leaves_a_consistent_resumable_directory(
    tmp_path: Path, dirs: dict[str, Path], mode: str, point: int
) -> None:
    _check_kill_and_resume(tmp_path, dirs, mode, point)


def test_workers_exit_when_the_sweep_is_killed_from_outside(tmp_path: Path) -> None:
    """``kill -9`` of a sweep whose two workers are busy: both are gone within 5 s."""
    script = tmp_path / "slow.py"
    script.write_text(
        "import sys, time\n"
        "from twolink_pin.experiments import sweeps\n"
        "real = sweeps.run_one\n"
        "def slow(setup, index):\n"
        "    time.sleep(60)\n"
        "    return real(setup, index)\n"
        "sweeps.run_one = slow\n"
        "from twolink_pin.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    with (tmp_path / "stderr.txt").open("w") as err:
        proc = subprocess.Popen(
            [sys.executable, str(script), *SWEEP, "--out", str(tmp_path / "out")],
            stdout=subprocess.DEVNULL, stderr=err, env=_env(), cwd=tmp_path,
        )  # fmt: skip
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(workers) < 2 and proc.poll() is None:
            time.sleep(0.2)
            workers = [
                int(p)
                for task in Path(f"/proc/{proc.pid}/task").iterdir()
                for p in (task / "children").read_text().split()
            ]
        assert len(workers) == 2, (tmp_path / "stderr.txt").read_text()
        time.sleep(0.5)  # the workers are inside a run
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        assert _wait_gone(workers) == [], "workers outlived the killed sweep"
    finally:
        if proc.poll() is None:
            proc.kill()
        _kill_left(workers)
