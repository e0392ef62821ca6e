"""A corpus of corrupted session directories, made by this test from one small session.

Each case damages one copy of a two-trial session (a file truncated, edited, deleted, replaced
by a link, a FIFO, a directory or a 2 GB sparse file; a trial directory deleted, linked or
renamed; the manifest edited to name ``../config.json``, an absolute path, a wrong checksum;
the lock or the cache a link or a FIFO; stray entries). Then every command runs on it in turn:
``verify``, ``status``, ``next``, ``record``, ``simulate``, ``rollback``. Each either works (a
session that verifies) or refuses with one line on stderr and exit status 1, never blocks
(every call runs under an alarm) and never changes a committed byte: the tree is hashed before
and after each command (a working ``record``/``simulate`` only adds a trial, a working
``rollback`` only drops the trials after its K; a trial directory the manifest does not
list, after the last listed one, may only move, byte for byte, into ``.uncommitted``).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import stat
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from blocking import alarm

from twolink_pin import ILCSetup, LearningSession
from twolink_pin.cli import main
from twolink_pin.session.feedforward_io import write_feedforward
from twolink_pin.session.stand_in import StandInRobot, simulate_next

SETUP = ILCSetup(horizon=0.1, dt=2e-3, trials=5, true_params={"m1": 1.3})
TRIAL_FILES = ("measured.csv", "aligned.npz", "next_input.csv", ".trial.json")
#: entries that are not committed data: the lock (holds a pid), the cache, leftovers
_NOT_DATA = (".lock", ".verified")


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A session with two trials, and a log to record as trial 3."""
    root = tmp_path_factory.mktemp("corpus")
    directory = root / "base"
    with LearningSession.create(directory, SETUP) as session:
        robot = StandInRobot.for_session(session)
        for _ in range(2):
            simulate_next(session, robot)
        u = write_feedforward(root / "u.csv", session.next_input())
        log = robot.run_file(u, root / "log.csv", trial=3)
    (root / "outside.txt").write_text("not the session's\n", encoding="utf-8")
    return directory, log


def _tree(directory: Path) -> dict[str, str]:
    """Every entry under ``directory`` (links and special files not followed) -> its digest."""
    out: dict[str, str] = {}
    for path in sorted(directory.rglob("*")):
        rel = str(path.relative_to(directory))
        if rel in _NOT_DATA or path.name.startswith((".staging-", ".trash-")):
            continue
        mode = path.lstat().st_mode
        if stat.S_ISLNK(mode):
            out[rel] = "link:" + os.readlink(path)
        elif stat.S_ISREG(mode):
            st = path.stat()
            if st.st_size > 1 << 26:  # the sparse file
                out[rel] = f"big:{st.st_size}"
            else:
                out[rel] = hashlib.sha256(path.read_bytes()).hexdigest()
        elif stat.S_ISDIR(mode):
            out[rel] = "dir"
        else:
            out[rel] = f"special:{stat.S_IFMT(mode)}"
    return out


# -- the damage -------------------------------------------------------------------------------


def _file_damage(root: Path) -> dict[str, Callable[[Path], None]]:
    outside = root / "outside.txt"

    def truncate0(p: Path) -> None:
        p.write_bytes(b"")

    def truncate_half(p: Path) -> None:
        data = p.read_bytes()
        p.write_bytes(data[: len(data) // 2])

    def flip(p: Path) -> None:
        data = bytearray(p.read_bytes())
        data[len(data) // 3] ^= 0x01
        p.write_bytes(bytes(data))

    def append(p: Path) -> None:
        with open(p, "ab") as fh:
            fh.write(b"\n")

    def delete(p: Path) -> None:
        p.unlink()

    def link_to_copy(p: Path) -> None:  # same content: the checksum matches, a link does not
        copy = root / f"copy-{hashlib.sha256(str(p).encode()).hexdigest()[:12]}"
        shutil.copyfile(p, copy)
        p.unlink()
        p.symlink_to(copy)

    def link_dev_zero(p: Path) -> None:
        p.unlink()
        p.symlink_to("/dev/zero")

    def link_outside(p: Path) -> None:
        p.unlink()
        p.symlink_to(outside)

    def dangling(p: Path) -> None:
        p.unlink()
        p.symlink_to(root / "nowhere")

    def fifo(p: Path) -> None:
        p.unlink()
        os.mkfifo(p)

    def directory(p: Path) -> None:
        p.unlink()
        p.mkdir()

    def sparse(p: Path) -> None:
        with open(p, "r+b") as fh:
            fh.truncate(2 << 30)

    return {f.__name__: f for f in (truncate0, truncate_half, flip, append, delete, link_to_copy,
                                    link_dev_zero, link_outside, dangling, fifo, directory,
                                    sparse)}  # fmt: skip


def _manifest_edit(edit: Callable[[dict], object]) -> Callable[[Path], None]:
    def apply(d: Path) -> None:
        manifest = json.loads((d / "manifest.json").read_text(encoding="utf-8"))
        replaced = edit(manifest)
        text = replaced if isinstance(replaced, str) else json.dumps(manifest)
        (d / "manifest.json").write_text(text, encoding="utf-8")

    return apply


def _rename_file(k: int, new: str) -> Callable[[dict], None]:
    def edit(m: dict) -> None:
        files = m["trials"][k]["files"]
        files[new] = files.pop("measured.csv")

    return edit


def _set(path: tuple[object, ...], value: object) -> Callable[[dict], None]:
    def edit(m: dict) -> None:
        node = m
        for key in path[:-1]:
            node = node[key]  # type: ignore[index]
        node[path[-1]] = value  # type: ignore[index]

    return edit


#: what a case leaves: a history that does not verify (every command but rollback refuses), a
#: session that verifies (every command works), or one that readers use and writers refuse
#: (a lock file that is a link or a special file; a trial directory the manifest does not list)
DAMAGED, VERIFIES, WRITERS_REFUSED = "damaged", "verifies", "writers refused"


def _cases(root: Path) -> Iterator[tuple[str, Callable[[Path], None], str]]:
    """``(name, damage, what it leaves)``."""
    files = ["config.json", "manifest.json", "trial_0000/next_input.csv", "trial_0000/.trial.json"]
    files += [f"trial_{k:04d}/{n}" for k in (1, 2) for n in TRIAL_FILES]
    for rel in files:
        for how, damage in _file_damage(root).items():
            # a newline after a JSON document changes no value (the manifest and the trial
            # records have no checksum of their own bytes; the configuration has)
            same = how == "append" and rel != "config.json" and rel.endswith(".json")
            yield (
                f"{rel}:{how}",
                (lambda d, r=rel, f=damage: f(d / r)),
                (VERIFIES if same else DAMAGED),
            )

    outside = root / "outside.txt"
    for k in (0, 1, 2):
        t = f"trial_{k:04d}"

        def copy_link(d: Path, t: str = t) -> None:
            copy = root / f"dircopy-{d.name}-{t}"
            shutil.copytree(d / t, copy)
            shutil.rmtree(d / t)
            (d / t).symlink_to(copy)

        dir_damage: dict[str, Callable[[Path], None]] = {
            "rmtree": lambda d, t=t: shutil.rmtree(d / t),
            "emptied": lambda d, t=t: [p.unlink() for p in (d / t).iterdir()],
            "link_to_copy": copy_link,
            "a_file": lambda d, t=t: (shutil.rmtree(d / t), (d / t).write_text("x")),
            "a_fifo": lambda d, t=t: (shutil.rmtree(d / t), os.mkfifo(d / t)),
            "link_dev_null": lambda d, t=t: (shutil.rmtree(d / t), (d / t).symlink_to("/dev/null")),
            "renamed": lambda d, t=t: (d / t).rename(d / "trial_0009"),
        }
        for how, damage in dir_damage.items():
            yield f"{t}:{how}", damage, DAMAGED

    edits: dict[str, Callable[[dict], object]] = {
        "not_json": lambda m: "{not json",
        "a_list": lambda m: "[]",
        "version_2": _set(("version",), 2),
        "format": _set(("format",), "other"),
        "config_sha": _set(("config_sha256",), "0" * 64),
        "trials_empty": _set(("trials",), []),
        "trials_not_list": _set(("trials",), {"0": 1}),
        "dropped_two": lambda m: m["trials"].pop(1) and None,
        "extra_trial": lambda m: m["trials"].append(
            dict(m["trials"][-1], index=3, dir="trial_0003")
        ),
        "dir_dotdot": _set(("trials", 1, "dir"), "../trial_0001"),
        "index_off": _set(("trials", 2, "index"), 5),
        "files_list": _set(("trials", 1, "files"), ["measured.csv"]),
        "meta_edited": _set(("trials", 1, "meta", "rms_error"), 0.0),
        "meta_dropped": _set(("trials", 2, "meta"), {}),
    }
    for k in (1, 2):
        for name in ("../config.json", "../../outside.txt", str(outside), "sub/x.csv", ".hidden",
                     "", "a\\b"):  # fmt: skip
            edits[f"name{k}:{name}"] = _rename_file(k, name)
        edits[f"sha{k}:wrong"] = _set(("trials", k, "files", "aligned.npz"), "f" * 64)
        edits[f"sha{k}:not_hex"] = _set(("trials", k, "files", "aligned.npz"), "xyz")
        edits[f"sha{k}:number"] = _set(("trials", k, "files", "aligned.npz"), 7)
    for how, edit in edits.items():
        yield f"manifest:{how}", _manifest_edit(edit), DAMAGED

    # the lock and the cache: never written through, never trusted; the session still verifies
    specials: dict[str, Callable[[Path], None]] = {
        "link_outside": lambda p: p.symlink_to(outside),
        "link_dev_zero": lambda p: p.symlink_to("/dev/zero"),
        "dangling": lambda p: p.symlink_to(root / "nowhere"),
        "fifo": lambda p: os.mkfifo(p),
        "directory": lambda p: p.mkdir(),
    }
    for how, make in specials.items():

        def lock(d: Path, make: Callable[[Path], None] = make) -> None:
            (d / ".lock").unlink(missing_ok=True)
            make(d / ".lock")

        yield f".lock:{how}", lock, WRITERS_REFUSED

        def cache(d: Path, make: Callable[[Path], None] = make) -> None:
            (d / ".verified").unlink(missing_ok=True)
            make(d / ".verified")

        yield f".verified:{how}", cache, VERIFIES
    yield ".verified:junk", lambda d: (d / ".verified").write_text("{junk"), VERIFIES
    yield ".lock:junk", lambda d: (d / ".lock").write_text("not a pid\n"), VERIFIES
    yield "stray:notes", lambda d: (d / "notes.txt").write_text("mine"), VERIFIES
    yield "stray:in_trial", lambda d: (d / "trial_0001" / "notes.txt").write_text("mine"), VERIFIES
    yield "stray:staging", lambda d: (d / ".staging-0003-abc").mkdir(), VERIFIES
    yield "stray:trial_0007", lambda d: (d / "trial_0007").mkdir(), WRITERS_REFUSED
    yield "stray:fifo_in_trial", lambda d: os.mkfifo(d / "trial_0002" / "pipe"), VERIFIES

    # issue 19: a manifest shortened by exactly one trial looks like an interrupted commit;
    # its last trial directory is moved into .uncommitted, byte for byte, never deleted
    def shorten(d: Path, then: Callable[[Path], object] = lambda d: None) -> None:
        _manifest_edit(lambda m: m["trials"].pop() and None)(d)
        then(d)

    yield "manifest:shortened_by_one", shorten, VERIFIES
    yield "manifest:shortened_by_one:its_trial_edited", lambda d: shorten(
        d, lambda d: (d / "trial_0002" / "measured.csv").write_text("edited\n")
    ), VERIFIES  # fmt: skip
    yield "manifest:shortened_by_one:its_record_deleted", lambda d: shorten(
        d, lambda d: (d / "trial_0002" / ".trial.json").unlink()
    ), VERIFIES  # fmt: skip
    yield "manifest:shortened_by_one:an_aside_exists", lambda d: shorten(
        d, lambda d: (d / ".uncommitted" / "trial_0002-00000000").mkdir(parents=True)
    ), VERIFIES  # fmt: skip
    yield "manifest:shortened_by_one:aside_a_file", lambda d: shorten(
        d, lambda d: (d / ".uncommitted").write_text("mine")
    ), VERIFIES  # fmt: skip


def _run(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with alarm(60), contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        rc = main(["session", *argv])
    return rc, err.getvalue()


def _moved_aside(rel: str, digest: str, after: dict[str, str]) -> bool:
    """Whether ``rel`` (``trial_0002/x``) is, unchanged, under ``.uncommitted*/trial_0002-*/``."""
    top, _, rest = rel.partition("/")
    for moved, value in after.items():
        parts = moved.split("/", 2)  # .uncommitted[-*] / trial_0002-<random> / rest
        aside = len(parts) == 2 + bool(rest) and parts[0].startswith(".uncommitted")
        if aside and parts[1].startswith(f"{top}-") and parts[2:] == ([rest] if rest else []):
            return value == digest
    return False


def _unchanged_but(before: dict[str, str], after: dict[str, str], allowed: set[str]) -> list[str]:
    """Entries of ``before`` that changed or vanished, other than under ``allowed`` tops, and
    not moved, unchanged, into ``.uncommitted`` (a trial directory the manifest does not list)."""
    return [
        rel
        for rel, digest in before.items()
        if rel.split("/", 1)[0] not in allowed
        and after.get(rel) != digest
        and not _moved_aside(rel, digest, after)
    ]


def test_every_command_works_or_refuses_in_one_line_and_changes_no_byte(
    base: tuple[Path, Path], tmp_path: Path
) -> None:
    directory, log = base
    root = directory.parent
    cases = list(_cases(root))
    assert len(cases) >= 200, len(cases)
    assert len({name for name, _, _ in cases}) == len(cases)
    failures: list[str] = []
    for n, (name, damage, leaves) in enumerate(cases):
        d = tmp_path / f"case{n:03d}"
        shutil.copytree(directory, d, symlinks=True)
        damage(d)
        outside_before = (root / "outside.txt").read_bytes()
        for argv in (["verify", str(d)], ["status", str(d)],
                     ["next", str(d), "--out", str(tmp_path / "u.csv")],
                     ["record", str(d), str(log)], ["simulate", str(d)],
                     ["rollback", str(d), "1"]):  # fmt: skip
            before = _tree(d)
            rc, err = _run(argv)
            after = _tree(d)
            what = f"{name} / {argv[0]}"
            if rc != 0 and (rc != 1 or err.count("\n") != 1 or "error: " not in err):
                failures.append(f"{what}: rc {rc}, stderr {err!r}")
            writes = argv[0] in ("simulate", "record", "rollback")
            refused = leaves == WRITERS_REFUSED and writes
            if rc == 0 and (refused or (leaves == DAMAGED and argv[0] != "rollback")):
                failures.append(f"{what}: accepted a session that does not verify")
            if rc != 0 and leaves != DAMAGED and not refused:
                failures.append(f"{what}: refused a session that verifies: {err!r}")
            allowed = set()
            if rc == 0 and argv[0] in ("simulate", "record"):
                allowed = {"manifest.json"}
            elif rc == 0 and argv[0] == "rollback":
                allowed = {"manifest.json", *(f"trial_{k:04d}" for k in range(2, 10))}
            changed = _unchanged_but(before, after, allowed)
            if changed:
                failures.append(f"{what}: changed {changed[:3]}")
        if (root / "outside.txt").read_bytes() != outside_before:
            failures.append(f"{name}: wrote outside the session")
        shutil.rmtree(d, ignore_errors=True)
    assert not failures, f"{len(failures)} failures:\n" + "\n".join(failures[:40])
