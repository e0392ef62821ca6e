"""``twolink-ilc session record`` killed (SIGKILL) at random instants, and dying at the commit
point, always leaves the session at its last complete trial with every earlier file intact;
a second recorder in another process is refused."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from twolink_pin import ILCSetup, LearningSession
from twolink_pin.exceptions import UncommittedTrialWarning
from twolink_pin.session.stand_in import StandInRobot, simulate_next

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}
SETUP = ILCSetup(horizon=0.4, dt=2e-3, true_params={"m1": 1.3, "payload": 0.2})
TRIALS = 5
CLI = [sys.executable, "-m", "twolink_pin.cli", "session"]


def _files(directory: Path) -> dict[int, dict[str, bytes]]:
    """Every complete trial's files, read through the store (checksums checked)."""
    with LearningSession.open(directory) as session:  # writable: cleans what a kill left
        session.store.verify()
        out = {}
        for record in session.store.trials:
            out[record.index] = {n: session.store.read_bytes(record.index, n) for n in record.files}
            held = sorted(p.name for p in record.path.iterdir())
            assert held == sorted([".trial.json", *record.files])  # and the trial's own record
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[Path], dict]:
    """A session recorded in process: the logs of its trials and every trial's files."""
    tmp = tmp_path_factory.mktemp("reference")
    with LearningSession.create(tmp / "s", SETUP) as session:
        robot = StandInRobot.for_session(session)
        logs = [tmp / f"log_{k}.csv" for k in range(1, TRIALS + 1)]
        for log in logs:
            simulate_next(session, robot, log)
    return logs, _files(tmp / "s")


def _listing(directory: Path, last: int) -> list[str]:
    """The entries after a writable open at trial ``last``; ``.uncommitted`` when a kill
    between a trial directory's rename and the manifest replace left one to move aside (its
    content is checked by :func:`_aside_is_complete`)."""
    own = [".lock", ".verified", "config.json", "manifest.json"]  # .verified: checked hashes
    aside = [".uncommitted"] if (directory / ".uncommitted").exists() else []
    return sorted(own + aside + [f"trial_{k:04d}" for k in range(last + 1)])


def _aside_is_complete(directory: Path, trials: dict[int, dict]) -> bool:
    """Whether every directory moved into ``.uncommitted`` is a complete trial whose bytes
    are those of the uninterrupted session's trial of that number."""
    aside = directory / ".uncommitted"
    for moved in aside.iterdir() if aside.exists() else ():
        k = int(moved.name.split("-")[0][6:])
        files = {p.name: p.read_bytes() for p in moved.iterdir() if p.name != ".trial.json"}
        if files != trials[k] or not (moved / ".trial.json").is_file():
            return False
    return True


@pytest.mark.slow
def test_sigkill_at_random_instants_resumes_at_the_last_complete_trial(
    tmp_path: Path, reference: tuple[list[Path], dict]
) -> None:
    logs, expected = reference
    # a throwaway record first: on a new machine it compiles and caches the kernels (tens of
    # seconds), which would make the timed record below far longer than the ones it kills
    warm = tmp_path / "warm"
    LearningSession.create(warm, SETUP).close()
    subprocess.run([*CLI, "record", str(warm), str(logs[0])], env=ENV, capture_output=True,
                   timeout=300, check=True)  # fmt: skip
    directory = tmp_path / "s"
    LearningSession.create(directory, SETUP).close()
    start = time.monotonic()
    done = subprocess.run([*CLI, "record", str(directory), str(logs[0])], env=ENV,
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    full = time.monotonic() - start  # one whole record: imports, learning, commit
    assert done.returncode == 0 and done.stdout.startswith("trial 1: rms"), done.stderr
    rng = np.random.default_rng(5)
    last, states, kills = 1, [1], 0
    while last < TRIALS:
        proc = subprocess.Popen([*CLI, "record", str(directory), str(logs[last])], env=ENV,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
        if kills < 6:  # then the remaining trials are recorded whole
            # mostly within the record (a machine busy elsewhere can stretch one past `full`)
            time.sleep(float(rng.uniform(0.3, 1.0)) * full)
            proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=120)
        kills += proc.returncode == -signal.SIGKILL
        files = _files(directory)
        now = max(files)
        assert now in (last, last + 1), (last, now)  # the trial was committed or not at all
        for k, trial in files.items():
            assert trial == expected[k], k  # every earlier file intact, byte for byte
        assert sorted(p.name for p in directory.iterdir()) == _listing(directory, now)
        assert _aside_is_complete(directory, expected)  # set aside, never deleted
        last = now
        states.append(now)
    print(f"{kills} SIGKILLs (record takes {full:.2f} s); trials after each: {states}")
    assert kills >= 3 and last == TRIALS, (kills, states)
    # the killed-and-resumed session learned exactly what the uninterrupted one did
    assert _files(directory) == expected


#: records one trial and dies (os._exit, as abrupt as SIGKILL) just before the manifest replace
DIE = r"""
import os, sys
import twolink_pin._io as io
from twolink_pin.session.learning_session import LearningSession
real = os.replace
def replace(src, dst):
    if str(dst).endswith("manifest.json"):
        os._exit(9)
    real(src, dst)
session = LearningSession.open(sys.argv[1])
io.os.replace = replace
session.record(sys.argv[2])
"""


def test_death_at_the_commit_point_leaves_the_trial_out(
    tmp_path: Path, reference: tuple[list[Path], dict]
) -> None:
    logs, expected = reference
    directory = tmp_path / "s"
    with LearningSession.create(directory, SETUP) as session:
        session.record(logs[0])
    script = tmp_path / "die.py"
    script.write_text(DIE, encoding="utf-8")
    proc = subprocess.run([sys.executable, str(script), str(directory), str(logs[1])],
                          env=ENV, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 9, proc.stderr
    assert (directory / "trial_0002").exists()  # renamed into place, never listed
    with pytest.warns(UncommittedTrialWarning, match=r"trial_0002 is not in manifest.json"):
        assert _files(directory) == {k: expected[k] for k in (0, 1)}
    listing = sorted(p.name for p in directory.iterdir())
    assert listing == _listing(directory, 1) and ".uncommitted" in listing
    assert _aside_is_complete(directory, expected)  # the measured trial is kept, unchanged
    with LearningSession.open(directory) as session:
        assert session.record(logs[1]).index == 2
    assert _files(directory) == {k: expected[k] for k in (0, 1, 2)}


HOLD = r"""
import sys, time
from twolink_pin.session.learning_session import LearningSession
session = LearningSession.open(sys.argv[1])
print("holding", flush=True)
time.sleep(120)
"""


@pytest.mark.slow
def test_a_concurrent_second_recorder_is_refused(
    tmp_path: Path, reference: tuple[list[Path], dict]
) -> None:
    logs, _ = reference
    directory = tmp_path / "s"
    LearningSession.create(directory, SETUP).close()
    script = tmp_path / "hold.py"
    script.write_text(HOLD, encoding="utf-8")
    holder = subprocess.Popen([sys.executable, str(script), str(directory)], env=ENV,
                              stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "holding"
        with LearningSession.open(directory, writable=False) as reader:  # readers still read
            assert reader.n_trials == 0
        second = subprocess.run([*CLI, "record", str(directory), str(logs[0])], env=ENV,
                                capture_output=True, text=True, timeout=120)  # fmt: skip
    finally:
        holder.kill()
        holder.wait(timeout=30)
    assert second.returncode == 1
    assert f"is locked by process {holder.pid}" in second.stderr
    assert second.stderr.count("\n") == 1 and not second.stdout
    assert sorted(p.name for p in directory.iterdir()) == _listing(directory, 0)
    with LearningSession.open(directory) as session:  # the holder died: the lock is free
        assert session.record(logs[0]).index == 1
