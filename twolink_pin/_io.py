"""Atomic file writes shared by the CLI, the sweep and the viewer, and sets of files committed
as one.

A reader (or a crash) never sees a half-written file: the data goes to a uniquely named
temporary file in the destination's directory (``.<name>.<random>.tmp``), is flushed to disk,
and then replaces the destination with :func:`os.replace` (atomic on POSIX and Windows when both
paths are on the same file system, which the shared directory guarantees). If anything fails
the temporary file is removed and the destination is left as it was; only a kill (SIGKILL, power
loss) can leave one behind, which :func:`is_temporary_of` recognises.

:class:`OutputSet` writes a command's several outputs (a table, a JSON file, figures) as one
set: staged in a hidden directory, then moved in together, so that the directory never mixes two
runs' files; a run killed at any point leaves the previous set intact, and the next run of the
command cleans (or finishes) what it left.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

__all__ = ["OutputSet", "atomic_write_bytes", "atomic_write_text", "fsync_directory",
           "is_temporary_of"]  # fmt: skip


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically.

    Args:
        path: destination file; its directory must exist.
        data: the whole new content.

    Returns:
        The destination as a :class:`~pathlib.Path`.

    Raises:
        OSError: the directory is missing or not writable, or ``path`` is a directory (the
            destination is then unchanged and no temporary file is left behind).
    """
    dest = Path(path)
    if dest.is_dir():
        raise IsADirectoryError(f"path: expected a file, got the directory {str(dest)!r}")
    prefix = f".{dest.name}.{os.getpid()}-"  # the writer's id: a stale one can be told apart
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".tmp", dir=dest.parent or ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp creates 0600; give the file the permissions a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return dest


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`).

    Args:
        path: destination file; its directory must exist.
        text: the whole new content.
        encoding: text encoding of the file.

    Returns:
        The destination as a :class:`~pathlib.Path`.

    Raises:
        OSError: as :func:`atomic_write_bytes`.
    """
    return atomic_write_bytes(path, text.encode(encoding))


def fsync_directory(path: str | os.PathLike[str]) -> None:
    """Flush a directory's entries (renames, new files) to disk, where the platform can."""
    with contextlib.suppress(OSError):  # not possible on every platform / file system
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def is_temporary_of(name: str, entry: str) -> bool:
    """Whether the directory entry ``entry`` is a temporary file that
    :func:`atomic_write_bytes` made for ``name``: ``.<name>.<pid>-<random>.tmp`` (or, from
    older versions, ``.<name>.<random>.tmp``)."""
    return entry.startswith(f".{name}.") and entry.endswith(".tmp") and len(entry) > len(name) + 6


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. another user's process: alive
        return True
    return True


def _owner_alive(entry: str, prefix: str) -> bool:
    """Whether the process whose id follows ``prefix`` in ``entry`` (``<prefix><pid>-...``)
    is alive; an entry without one has no live owner."""
    head = entry[len(prefix) :].split("-", 1)[0]
    return head.isdigit() and _pid_alive(int(head))


class OutputSet:
    """Files written into a directory as one consistent set: staged, then committed.

    The files are written into a hidden staging directory inside ``directory``
    (``.<command>-staging-<pid>-<random>``, the same file system); :meth:`commit` writes the
    set's list into it, renames it to ``.<command>-commit-<pid>-<random>`` (atomically: from then
    on the set is complete) and moves each file into ``directory`` with :func:`os.replace` (the
    ``last`` names last), removing this command's known outputs that the new set lacks. So no
    file in ``directory`` is ever half-written, and a set is replaced as a whole.

    A process killed before the commit's rename leaves a staging directory, which the next
    :class:`OutputSet` of the same command removes (the old set stays as it was); one killed
    during the moves leaves a commit directory, which the next one finishes. It also removes
    the temporaries ``.<name>.<pid>-<random>.tmp`` of :func:`atomic_write_bytes` for the known
    names. What a live process (by the id in the name) is writing is left alone.

    Args:
        directory: the output directory; it must exist.
        command: the command's name, e.g. ``"paper"`` (names the hidden directories).
        known: every file name the command may write (stale copies are removed at commit).
        last: names moved in last (e.g. ``results.json``: once it is new, the set is).

    Raises:
        OSError: the staging directory cannot be created in ``directory``.
    """

    def __init__(
        self,
        directory: str | os.PathLike[str],
        command: str,
        known: tuple[str, ...],
        last: tuple[str, ...] = (),
    ) -> None:
        self.directory = Path(directory)
        self.command = command
        self.known = known
        self.last = last
        self.recover()
        prefix = f".{command}-staging-{os.getpid()}-"
        self.staging = Path(tempfile.mkdtemp(prefix=prefix, dir=self.directory))
        self._done = False

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def path(self, name: str) -> Path:
        """Where the file ``name`` is staged (write it there, e.g. with
        :func:`atomic_write_bytes`, or through this set's :meth:`write_bytes`)."""
        if not name or Path(name).name != name or name.startswith("."):
            raise ValueError(f"name: expected a plain file name, got {name!r}")
        return self.staging / name

    def write_bytes(self, name: str, data: bytes) -> Path:
        """Stage the file ``name``; returns the path it will have once committed."""
        atomic_write_bytes(self.path(name), data)
        return self.directory / name

    def commit(self) -> list[Path]:
        """Move every staged file into the directory, as one set; returns their final paths.

        Raises:
            OSError: a file could not be moved (the set is finished by the next commit).
        """
        import json

        names = sorted(p.name for p in self.staging.iterdir() if not p.name.startswith("."))
        plan = {"files": names, "remove": [n for n in self.known if n not in names]}
        atomic_write_bytes(self.staging / ".set.json", json.dumps(plan).encode())
        committing = self.staging.with_name(self.staging.name.replace("-staging-", "-commit-", 1))
        os.rename(self.staging, committing)
        fsync_directory(self.directory)
        self._done = True
        self._finish(committing)
        self.recover()
        return [self.directory / n for n in names]

    def close(self) -> None:
        """Remove the staging directory if the set was not committed."""
        if not self._done:
            self._done = True
            shutil.rmtree(self.staging, ignore_errors=True)

    def recover(self) -> None:
        """Finish the commits and remove the staging directories and temporaries that killed
        runs of this command left in the directory."""
        commit, staging = f".{self.command}-commit-", f".{self.command}-staging-"
        for entry in sorted(os.listdir(self.directory)):
            path = self.directory / entry
            if entry.startswith(commit) and not _owner_alive(entry, commit):
                self._finish(path)
            elif entry.startswith(staging) and not _owner_alive(entry, staging):
                shutil.rmtree(path, ignore_errors=True)
            else:
                for name in self.known:
                    if is_temporary_of(name, entry) and not _owner_alive(entry, f".{name}."):
                        with contextlib.suppress(OSError):
                            os.unlink(path)

    def _finish(self, committing: Path) -> None:
        """Move a complete set's remaining files in (``last`` ones last); remove the stale ones."""
        import json

        plan_path = committing / ".set.json"
        try:
            plan = json.loads(plan_path.read_bytes())
        except (OSError, ValueError):  # pragma: no cover - the rename follows the plan's fsync
            shutil.rmtree(committing, ignore_errors=True)
            return
        files = [n for n in plan["files"] if n not in self.last]
        for name in files:
            if (committing / name).exists():
                os.replace(committing / name, self.directory / name)
        for name in plan["remove"]:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.directory / name)
        for name in plan["files"]:
            if name in self.last and (committing / name).exists():
                os.replace(committing / name, self.directory / name)
        fsync_directory(self.directory)
        shutil.rmtree(committing, ignore_errors=True)
