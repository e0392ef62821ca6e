"""twolink_pin.session.store under SIGKILL: a writer killed at random instants, again and again,
always leaves the store at its last complete trial with every earlier file intact."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from twolink_pin.session.store import SessionStore

REPO = Path(__file__).resolve().parents[2]
FILES = ("measured.csv", "aligned.npz", "next.csv")

#: commits trials in a loop and now and then rolls back one or two (a seeded choice), printing
#: "do <op> <target>" before each step and "state <last>" after it, each line one write(2) (a
#: print under PYTHONUNBUFFERED=1 writes its words one by one, and a kill between them left a
#: bare "state"); file contents depend only on (trial, name), so the parent can check every byte
WRITER = r"""
import hashlib, os, random, sys
from twolink_pin.exceptions import SessionStoreError
from twolink_pin.session.store import SessionStore

def content(k, name):
    seed = hashlib.sha256(f"{k}/{name}".encode()).digest()
    size = 1 + int.from_bytes(seed[:3], "big") % 150_000
    return (seed * (size // 32 + 1))[:size]

def say(*words):
    os.write(1, (" ".join(map(str, words)) + "\n").encode())

directory, rng = sys.argv[1], random.Random(int(sys.argv[2]))
try:
    store = SessionStore.open(directory)
except SessionStoreError:  # not created yet
    store = SessionStore.create(directory, {"seed": 1}, {"u0.csv": content(0, "u0.csv")})
say("state", store.last)
while True:
    if store.last >= 3 and rng.random() < 0.15:
        target = store.last - rng.randint(1, 2)
        say("do rollback", target)
        store.rollback(target)
    else:
        k = store.last + 1
        say("do commit", k)
        store.commit_trial({n: content(k, n) for n in ("measured.csv", "aligned.npz", "next.csv")})
    say("state", store.last)
"""


def content(k: int, name: str) -> bytes:
    seed = hashlib.sha256(f"{k}/{name}".encode()).digest()
    size = 1 + int.from_bytes(seed[:3], "big") % 150_000
    return (seed * (size // 32 + 1))[:size]


def _allowed(lines: list[str]) -> set[int]:
    """The states the store may be in after the kill: the last one printed, and, if the writer
    had announced a step, that step's result."""
    state = max(i for i, line in enumerate(lines) if line.startswith("state"))
    allowed = {int(lines[state].split()[1])}
    if lines[-1].startswith("do"):
        allowed.add(int(lines[-1].split()[2]))
    return allowed


def test_sigkill_at_random_instants_leaves_the_last_complete_trial(tmp_path: Path) -> None:
    rng = np.random.default_rng(20240611)
    directory = tmp_path / "session"
    script = tmp_path / "writer.py"
    script.write_text(WRITER, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    seen_states: set[int] = set()
    ops = mid_step = 0
    for kill in range(10):
        errors = tmp_path / f"stderr_{kill}.txt"
        with open(errors, "wb") as err:
            proc = subprocess.Popen(
                [sys.executable, str(script), str(directory), str(kill)],
                stdout=subprocess.PIPE,
                stderr=err,
                text=True,
                env=env,
            )
        assert proc.stdout is not None
        try:
            ready = proc.stdout.readline()  # imports done, store open: the loop starts now
            assert ready.startswith("state"), errors.read_text(encoding="utf-8")
            time.sleep(float(rng.uniform(0.0, 0.3)))
        finally:
            proc.send_signal(signal.SIGKILL)
            rest = proc.stdout.read()  # through the same buffer as readline: no line is lost
            proc.stdout.close()
            assert proc.wait(timeout=30) == -signal.SIGKILL
        # whole lines only (a line is one write, but keep the parse honest all the same)
        lines = [ready.strip(), *rest.splitlines()[: rest.count("\n")]]
        ops += sum(line.startswith("do") for line in lines)

        with SessionStore.open(directory) as store:  # cleans what the kill left
            last = store.last
            assert last in _allowed(lines), (kill, lines[-3:], last)
            store.verify()
            for record in store.trials:
                names = ("u0.csv",) if record.index == 0 else FILES
                assert sorted(record.files) == sorted(names)
                for name in names:
                    assert (record.path / name).read_bytes() == content(record.index, name)
                held = sorted(p.name for p in record.path.iterdir())
                assert held == sorted([".trial.json", *names])
            expected = [".lock", ".verified", "config.json", "manifest.json"]
            expected += [f"trial_{k:04d}" for k in range(last + 1)]
            if (directory / ".uncommitted").exists():  # a kill between rename and manifest
                expected = sorted([*expected, ".uncommitted"])
                for moved in (directory / ".uncommitted").iterdir():  # complete, kept
                    k = int(moved.name.split("-")[0][6:])
                    assert all((moved / n).read_bytes() == content(k, n) for n in FILES)
            assert sorted(p.name for p in directory.iterdir()) == expected  # no stray temporaries
        seen_states.add(last)
        mid_step += lines[-1].startswith("do")
    # the kills landed inside steps, at different points of the session's life
    assert mid_step >= 5 and len(seen_states) >= 5 and ops >= 10, (mid_step, seen_states, ops)


#: dies (os._exit, as abrupt as SIGKILL) at one chosen point of a step
DIE = r"""
import os, shutil, sys
import twolink_pin._io as io
from twolink_pin.session.store import SessionStore
point, directory = sys.argv[1], sys.argv[2]
store = SessionStore.open(directory)
if point == "before-manifest":  # the trial directory is in place, the manifest not yet replaced
    real = os.replace
    def replace(src, dst):
        if str(dst).endswith("manifest.json"):
            os._exit(9)
        real(src, dst)
    io.os.replace = replace
    store.commit_trial({"a.bin": b"new"})
elif point == "mid-staging":  # one file of two written
    with store.begin_trial() as trial:
        trial.write_bytes("a.bin", b"half")
        os._exit(9)
elif point == "rollback-before-delete":  # the shorter manifest is committed, nothing deleted
    shutil.rmtree = lambda *a, **k: os._exit(9)
    store.rollback(1)
"""


@pytest.mark.parametrize(
    ("point", "last"), [("before-manifest", 2), ("mid-staging", 2), ("rollback-before-delete", 1)]
)
def test_death_at_each_critical_point(tmp_path: Path, point: str, last: int) -> None:
    directory = tmp_path / "s"
    with SessionStore.create(directory, {}) as store:
        store.commit_trial({"a.bin": b"one"})
        store.commit_trial({"a.bin": b"two"})
    script = tmp_path / "die.py"
    script.write_text(DIE, encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, str(script), point, str(directory)],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    assert proc.returncode == 9, proc.stderr
    expected = [".lock", ".verified", "config.json", "manifest.json"] + [
        f"trial_{k:04d}" for k in range(last + 1)
    ]
    assert sorted(p.name for p in directory.iterdir()) != expected  # the death left leftovers
    with SessionStore.open(directory) as store:
        assert store.last == last
        assert store.read_bytes(1, "a.bin") == b"one"
        store.verify()
    if point == "before-manifest":  # a complete trial, never listed: moved aside, not deleted
        expected = sorted([*expected, ".uncommitted"])
        (moved,) = (directory / ".uncommitted").iterdir()
        assert moved.name.startswith("trial_0003-") and (moved / "a.bin").read_bytes() == b"new"
        assert len(store.moved_aside) == 1 and str(moved) in store.moved_aside[0]
    assert sorted(p.name for p in directory.iterdir()) == expected
