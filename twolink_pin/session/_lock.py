"""An exclusive, non-blocking lock on a directory, held through a lock file.

The lock is :func:`fcntl.flock` on ``<directory>/.lock`` (``msvcrt.locking`` on Windows). The
kernel drops it when the holder closes the file or dies, so a killed process never leaves a
stale lock; the process id written into the file only serves the message a second process
gets.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import sys
from pathlib import Path

from twolink_pin.exceptions import SessionLockedError, SessionStoreError

__all__ = ["LOCK_NAME", "DirectoryLock"]

#: the lock file's name inside the locked directory
LOCK_NAME = ".lock"


def _try_lock(fd: int) -> bool:
    """Take the lock on ``fd`` without waiting; false if another process holds it."""
    if sys.platform == "win32":  # pragma: no cover - not run on the Linux CI
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _holder(fd: int) -> int | None:
    """The process id the holder wrote into the lock file, if it can be read."""
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        text = os.read(fd, 64).decode("ascii", "replace").strip()
    except OSError:  # pragma: no cover - a lock file that cannot be read
        return None
    return int(text) if text.isdigit() else None


def _open_lock_file(path: Path, what: str, directory: Path) -> int:
    """The lock file, opened for writing without following a link (never written through
    one): it must be a regular file.

    Raises:
        SessionStoreError: the lock file is a link, a FIFO, a directory or another special
            file; the message says to remove it.
    """
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    reason = ""
    try:
        fd = os.open(path, flags | getattr(os, "O_CLOEXEC", 0), 0o666)
    except OSError as exc:
        if exc.errno not in (errno.ELOOP, errno.EISDIR, errno.ENXIO):
            raise
        reason = "a symbolic link" if exc.errno == errno.ELOOP else "not a regular file"
    else:
        if stat.S_ISREG(os.fstat(fd).st_mode):
            return fd
        os.close(fd)
        reason = "not a regular file"
    raise SessionStoreError(
        f"{what} {str(directory)!r}: its lock file {str(path)!r} is {reason}, which the lock "
        "is never written through; remove it (no process holds it) and try again",
        str(directory),
    )


class DirectoryLock:
    """An exclusive lock on a directory, taken at construction.

    Args:
        directory: the directory to lock; it must exist.
        what: how to name the directory in the message (e.g. ``"session directory"``).

    Raises:
        SessionLockedError: another process (or another open of it in this process) holds
            the lock; the message names the directory and the holder's process id.
        SessionStoreError: the lock file is a link or a special file.
        OSError: the lock file cannot be created.
    """

    def __init__(self, directory: Path, what: str = "directory") -> None:
        self._fd: int | None = None
        self.path = directory / LOCK_NAME
        fd = _open_lock_file(self.path, what, directory)
        if not _try_lock(fd):
            pid = _holder(fd)
            os.close(fd)
            who = f"process {pid}" if pid is not None else "another process"
            raise SessionLockedError(
                f"{what} {str(directory)!r} is locked by {who}, which has it open for writing "
                "(recording a trial); wait until it is done, or stop it, then try again",
                str(directory),
                pid,
            )
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, f"{os.getpid()}\n".encode("ascii"))
        self._fd = fd

    @property
    def held(self) -> bool:
        """Whether this object still holds the lock."""
        return self._fd is not None

    def __del__(self) -> None:  # a store dropped without close() still frees the lock
        self.release()

    def release(self) -> None:
        """Release the lock (closing the lock file); a second call does nothing."""
        if self._fd is not None:
            fd, self._fd = self._fd, None
            with contextlib.suppress(OSError):
                os.close(fd)
