"""twolink_pin._io.OutputSet: a command's files replaced as one set; what a killed run leaves
(a staging directory, a half-done commit, temporaries) is removed or finished by the next."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from twolink_pin._io import OutputSet, atomic_write_bytes, is_temporary_of

REPO = Path(__file__).resolve().parents[1]
KNOWN = ("a.png", "b.png", "table.txt", "results.json")


def _set(directory: Path) -> OutputSet:
    return OutputSet(directory, "demo", known=KNOWN, last=("results.json",))


def _commit(directory: Path, files: dict[str, bytes]) -> None:
    with _set(directory) as out:
        for name, data in files.items():
            out.write_bytes(name, data)
        out.commit()


def _visible(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in directory.iterdir() if not p.name.startswith(".")}


def test_a_set_replaces_the_previous_one_whole(tmp_path: Path) -> None:
    (tmp_path / "mine.txt").write_text("the user's own file")
    _commit(tmp_path, {"a.png": b"A1", "b.png": b"B1", "results.json": b"1"})
    _commit(tmp_path, {"a.png": b"A2", "results.json": b"2"})  # b.png no longer written
    assert _visible(tmp_path) == {
        "a.png": b"A2",
        "results.json": b"2",
        "mine.txt": b"the user's own file",
    }
    assert sorted(os.listdir(tmp_path)) == ["a.png", "mine.txt", "results.json"]  # nothing hidden


def test_an_uncommitted_set_changes_nothing(tmp_path: Path) -> None:
    _commit(tmp_path, {"a.png": b"A1", "results.json": b"1"})
    with pytest.raises(RuntimeError), _set(tmp_path) as out:
        out.write_bytes("a.png", b"A2")
        raise RuntimeError("the computation failed")
    assert _visible(tmp_path) == {"a.png": b"A1", "results.json": b"1"}
    assert sorted(os.listdir(tmp_path)) == ["a.png", "results.json"]


def test_names_must_be_plain(tmp_path: Path) -> None:
    with _set(tmp_path) as out:
        for bad in ("", "../x", "sub/x", ".hidden"):
            with pytest.raises(ValueError, match=r"^name: expected a plain file name"):
                out.path(bad)


def test_leftovers_of_dead_runs_are_removed_and_a_live_ones_kept(tmp_path: Path) -> None:
    _commit(tmp_path, {"a.png": b"A1", "results.json": b"1"})
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    pid = int(dead.stdout)  # that process has exited
    stale = [f".demo-staging-{pid}-abc", f".a.png.{pid}-xyz.tmp", ".results.json.k2j3h4.tmp"]
    (tmp_path / stale[0]).mkdir()
    (tmp_path / stale[0] / "a.png").write_bytes(b"half")
    for name in stale[1:]:
        (tmp_path / name).write_bytes(b"")
    live = [f".demo-staging-{os.getpid()}-live", f".a.png.{os.getpid()}-live.tmp"]
    (tmp_path / live[0]).mkdir()
    (tmp_path / live[1]).write_bytes(b"")
    other = [".other.txt.k2j3h4.tmp", ".sweep-staging-1-x"]  # not this command's: kept
    for name in other:
        (tmp_path / name).write_bytes(b"")
    _commit(tmp_path, {"a.png": b"A2", "results.json": b"2"})
    assert sorted(os.listdir(tmp_path)) == sorted(["a.png", "results.json", *live, *other])
    assert all(is_temporary_of("a.png", n) for n in (stale[1], live[1]))
    assert not is_temporary_of("a.png", ".b.png.1-x.tmp")


DIE_IN_COMMIT = r"""
import os, sys
import twolink_pin._io as io
directory, after = sys.argv[1], int(sys.argv[2])
real, moved = os.replace, []
def replace(src, dst):
    if os.path.dirname(str(dst)) == directory:  # a move into the directory, not a staged write
        if len(moved) == after:
            os._exit(9)
        moved.append(dst)
    real(src, dst)
io.os.replace = replace
out = io.OutputSet(directory, "demo", known=("a.png", "b.png", "table.txt", "results.json"),
                   last=("results.json",))
for name in ("a.png", "b.png", "table.txt", "results.json"):
    out.write_bytes(name, name.encode() + b"-new")
out.commit()
"""


@pytest.mark.parametrize("after", [0, 1, 3])
def test_a_commit_killed_midway_is_finished_by_the_next_set(tmp_path: Path, after: int) -> None:
    old = {"a.png": b"a-old", "b.png": b"b-old", "table.txt": b"t-old", "results.json": b"r-old"}
    _commit(tmp_path, old)
    proc = subprocess.run(
        [sys.executable, "-c", DIE_IN_COMMIT, str(tmp_path), str(after)],
        capture_output=True, text=True, timeout=60, env={**os.environ, "PYTHONPATH": str(REPO)},
    )  # fmt: skip
    assert proc.returncode == 9, proc.stderr
    assert [n for n in os.listdir(tmp_path) if n.startswith(".demo-commit-")]  # half done
    seen = _visible(tmp_path)
    assert seen["results.json"] == b"r-old"  # moved last: still the old set's
    assert sum(v.endswith(b"-new") for v in seen.values()) == after
    with _set(tmp_path):  # any next set of the command finishes the commit first
        pass
    assert _visible(tmp_path) == {name: name.encode() + b"-new" for name in old}
    assert sorted(os.listdir(tmp_path)) == sorted(old)


def test_atomic_temporaries_carry_the_writers_id(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[str] = []
    real = os.replace

    def spy(src: str, dst: str) -> None:
        seen.append(os.path.basename(src))
        real(src, dst)

    monkeypatch.setattr(os, "replace", spy)
    atomic_write_bytes(tmp_path / "x.bin", b"1")
    assert seen[0].startswith(f".x.bin.{os.getpid()}-") and seen[0].endswith(".tmp")
