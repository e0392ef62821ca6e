"""twolink_pin.session.store: trials commit atomically, roll back, and one writer at a time."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from twolink_pin.exceptions import (
    InputError,
    SessionLockedError,
    SessionStoreError,
    UncommittedTrialWarning,
)
from twolink_pin.session.store import SessionStore
from twolink_pin.session.trial_io import MeasuredTrial, read_trial, write_trial

REPO = Path(__file__).resolve().parents[2]
CONFIG = {"robot": "ur5", "dt": 0.002, "N": 10, "joints": ["a", "b"]}


def _names(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def test_create_commit_reopen_and_read(tmp_path: Path) -> None:
    d = tmp_path / "session"
    with SessionStore.create(d, CONFIG, {"u.csv": b"t\n0\n"}, {"note": "initial"}) as store:
        assert store.writable and store.last == 0 and store.config == CONFIG
        record = store.commit_trial({"a.bin": b"\x00\x01", "b.txt": b"hello"}, {"rms": 0.5})
        assert record.index == 1 and record.path == d / "trial_0001"
        with store.begin_trial({"rms": 0.25}) as writer:
            t = np.arange(4) * 0.1
            write_trial(writer.file("measured.csv"), MeasuredTrial(t, np.zeros((4, 2)), ("a", "b")))
            writer.meta["max"] = 1.0
        assert writer.record is not None and writer.record.meta == {"rms": 0.25, "max": 1.0}
    assert not store.writable
    assert _names(d) == [
        ".lock",
        "config.json",
        "manifest.json",
        "trial_0000",
        "trial_0001",
        "trial_0002",
    ]
    with SessionStore.open(d, writable=False) as again:
        assert again.last == 2 and again.trials[0].meta == {"note": "initial"}
        assert again.read_bytes(1, "b.txt") == b"hello"
        assert read_trial(again.trial(2).file("measured.csv"), ["a", "b"]).n_samples == 4
        again.verify()
        with pytest.raises(SessionStoreError, match=r"opened read-only \(or closed\)"):
            again.commit_trial({"x": b""})
        with pytest.raises(InputError, match=r"index: expected a trial number from 0 to 2, got 3"):
            again.trial(3)
        with pytest.raises(InputError, match=r"name: trial 1 has no file 'c'"):
            again.read_bytes(1, "c")


def test_rollback_and_recommit(tmp_path: Path) -> None:
    with SessionStore.create(tmp_path / "s", CONFIG) as store:
        for k in range(1, 5):
            store.commit_trial({"k.txt": str(k).encode()})
        store.rollback(2)
        assert store.last == 2 and _names(store.directory)[-1] == "trial_0002"
        assert store.commit_trial({"k.txt": b"new"}).index == 3
        assert store.read_bytes(3, "k.txt") == b"new"
        with pytest.raises(InputError, match=r"index: expected a trial number from 0 to 3, got -1"):
            store.rollback(-1)
        store.rollback(0)
        assert store.last == 0
    assert SessionStore.open(tmp_path / "s", writable=False).last == 0


def test_failed_trial_commits_nothing_and_leaves_nothing(tmp_path: Path) -> None:
    with SessionStore.create(tmp_path / "s", CONFIG) as store:
        before = _names(store.directory)
        with pytest.raises(RuntimeError, match="controller fault"), store.begin_trial() as writer:
            writer.write_bytes("half.bin", b"x" * 100)
            raise RuntimeError("controller fault")
        with pytest.raises(InputError, match=r"meta: expected JSON-serializable data"):
            store.commit_trial({"a": b""}, {"bad": object()})
        with pytest.raises(InputError, match=r"name: expected a plain file name not starting"):
            store.commit_trial({"../escape": b""})
        nested = pytest.raises(SessionStoreError, match=r"begin_trial blocks do not nest")
        with nested, store.begin_trial(), store.begin_trial():
            pass
        busy = pytest.raises(SessionStoreError, match=r"a trial is being written; cannot roll back")
        with busy, store.begin_trial():
            store.rollback(0)
        assert store.last == 0 and _names(store.directory) == before


def test_leftovers_are_ignored_by_readers_and_cleaned_by_writers(tmp_path: Path) -> None:
    d = tmp_path / "s"
    SessionStore.create(d, CONFIG).close()
    (d / ".staging-0001-abc").mkdir()
    (d / ".staging-0001-abc" / "x.bin").write_bytes(b"x")
    (d / "trial_0001").mkdir()  # renamed into place, killed before the manifest
    (d / ".manifest.json.k2j3.tmp").write_bytes(b"{")
    (d / "notes.txt").write_text("mine", encoding="utf-8")  # the user's own: kept
    with SessionStore.open(d, writable=False) as reader:
        assert reader.last == 0
    assert (d / "trial_0001").exists()
    with pytest.warns(UncommittedTrialWarning, match=r"trial_0001 is not in manifest.json \(an "
                      r"interrupted commit, or a manifest that lost its last trial\): moved it, "
                      r"unchanged, to .*/\.uncommitted/trial_0001-[0-9a-f]{8}; to restore it as "
                      r"a trial, move manifest.json away, move it back to .*trial_0001 and run "
                      r"'twolink-ilc session recover "):  # fmt: skip
        SessionStore.open(d).close()
    assert _names(d) == [
        ".lock", ".uncommitted", "config.json", "manifest.json", "notes.txt", "trial_0000"
    ]  # fmt: skip
    (moved,) = (d / ".uncommitted").iterdir()
    assert moved.name.startswith("trial_0001-") and list(moved.iterdir()) == []


def test_create_refuses_a_used_directory_and_open_a_foreign_one(tmp_path: Path) -> None:
    SessionStore.create(tmp_path / "s", CONFIG).close()
    with pytest.raises(
        SessionStoreError,
        match=r"already holds a session \(manifest\.json\): continue it with 'twolink-ilc "
        r"session next .*', or choose a new or empty directory",
    ):
        SessionStore.create(tmp_path / "s", CONFIG)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "data.csv").write_text("x", encoding="utf-8")
    with pytest.raises(SessionStoreError, match=r"is not empty \(holds data\.csv\)"):
        SessionStore.create(tmp_path / "other", CONFIG)
    with pytest.raises(
        SessionStoreError, match=r"is not a session directory \(no manifest\.json\)"
    ):
        SessionStore.open(tmp_path / "other")
    with pytest.raises(InputError, match=r"config: expected JSON-serializable data"):
        SessionStore.create(tmp_path / "new", {"x": float("nan")})
    half = tmp_path / "half"  # a create killed before its manifest
    half.mkdir()
    (half / "config.json").write_text("{}", encoding="utf-8")
    with pytest.raises(
        SessionStoreError,
        match=r"holds an incomplete session .* start it again with 'twolink-ilc session new",
    ):
        SessionStore.open(half)
    SessionStore.create(half, CONFIG).close()
    assert SessionStore.open(half, writable=False).config == CONFIG


def test_damaged_files_are_detected(tmp_path: Path) -> None:
    d = tmp_path / "s"
    with SessionStore.create(d, CONFIG) as store:
        store.commit_trial({"a.bin": b"abc"})
    (d / "trial_0001" / "a.bin").write_bytes(b"abd")
    store = SessionStore.open(d, writable=False)
    with pytest.raises(SessionStoreError, match=r"trial_0001/a\.bin does not match its checksum"):
        store.verify()
    manifest = json.loads((d / "manifest.json").read_text(encoding="utf-8"))
    (d / "manifest.json").write_text(json.dumps({**manifest, "trials": manifest["trials"][1:]}))
    with pytest.raises(SessionStoreError, match=r"manifest\.json is damaged \(its trial list\)"):
        SessionStore.open(d, writable=False)
    (d / "manifest.json").write_text(json.dumps(manifest))
    (d / "config.json").write_text(json.dumps({**CONFIG, "dt": 0.001}), encoding="utf-8")
    with pytest.raises(SessionStoreError, match=r"config\.json does not match its checksum"):
        SessionStore.open(d, writable=False)


def test_second_writer_is_refused_naming_directory_and_pid(tmp_path: Path) -> None:
    d = tmp_path / "s"
    with SessionStore.create(d, CONFIG):
        with pytest.raises(
            SessionLockedError, match=rf"is locked by process {os.getpid()}"
        ) as info:
            SessionStore.open(d)
        assert (info.value.directory, info.value.pid) == (str(d), os.getpid())
        assert SessionStore.open(d, writable=False).last == 0  # readers need no lock
        code = (
            "import sys\n"
            "from twolink_pin.session.store import SessionStore\n"
            "from twolink_pin.exceptions import SessionLockedError\n"
            "try:\n    SessionStore.open(sys.argv[1])\n"
            "except SessionLockedError as exc:\n    print(exc)\n"
        )
        out = subprocess.run(
            [sys.executable, "-c", code, str(d)],
            capture_output=True,
            text=True,
            check=True,
            timeout=60,
            env={**os.environ, "PYTHONPATH": str(REPO)},
        ).stdout
        assert out.strip() == (
            f"session directory {str(d)!r} is locked by process {os.getpid()}, which has it open "
            "for writing (recording a trial); wait until it is done, or stop it, then try again"
        )
    SessionStore.open(d).close()  # released
