"""Reading a session's files as a database would: never through a link, never a special file.

A committed file is opened relative to its trial directory's descriptor, both with
``O_NOFOLLOW`` (a symbolic link in place of the directory or of the file is refused, not
followed out of the session) and ``O_NONBLOCK`` (a FIFO in its place cannot block the open);
it must then be a regular file no larger than a bound, checked with ``fstat`` before a byte is
read (a link to ``/dev/zero`` or a 2 GB sparse file is refused, not read into memory).

Every refusal is an :class:`UnsafeFile` carrying a short reason ("is a symbolic link", "is a
FIFO, not a regular file", ...) that the store puts into its own message.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
from collections.abc import Iterator
from pathlib import Path

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_JSON_BYTES",
    "UnsafeFile",
    "is_plain_name",
    "open_directory",
    "read_regular",
    "regular_stat",
]

#: the largest committed trial file the store reads [bytes] (a UR5 trial at 2 ms is ~2 MB)
MAX_FILE_BYTES = 1 << 30
#: the largest manifest, configuration or trial record the store reads [bytes]
MAX_JSON_BYTES = 64 << 20

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)
_DIRECTORY = getattr(os, "O_DIRECTORY", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


class UnsafeFile(Exception):
    """A file the store refuses to read; ``reason`` completes "<file> ...".

    Attributes:
        reason: e.g. ``"is missing"``, ``"is a symbolic link"``.
    """

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def is_plain_name(name: object) -> bool:
    """Whether ``name`` is a plain file name of a trial: no directory part, not ``.``/``..``,
    not hidden, no NUL, not absolute."""
    return (
        isinstance(name, str)
        and 0 < len(name) <= 255
        and not name.startswith(".")
        and "/" not in name
        and "\\" not in name
        and "\0" not in name
    )


def _kind(mode: int) -> str:
    for test, what in (
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
    ):
        if test(mode):
            return what
    return "not a regular file"


def _reason(exc: OSError, *, directory: bool = False) -> str:
    if exc.errno == errno.ENOENT:
        return "is missing"
    if exc.errno == errno.ELOOP:
        return "is a symbolic link"
    if exc.errno == errno.ENOTDIR:
        return "is not a directory" if directory else "is missing (a parent is not a directory)"
    return f"cannot be read ({exc.strerror or exc})"


@contextlib.contextmanager
def open_directory(path: Path) -> Iterator[int]:
    """A descriptor of directory ``path`` itself (not of a link's target).

    Raises:
        UnsafeFile: missing, a link, or not a directory.
    """
    try:
        fd = os.open(path, os.O_RDONLY | _DIRECTORY | _NOFOLLOW | _CLOEXEC)
    except OSError as exc:
        raise UnsafeFile(_reason(exc, directory=True)) from None
    try:
        yield fd
    finally:
        os.close(fd)


def regular_stat(name: str, dir_fd: int, limit: int = MAX_FILE_BYTES) -> os.stat_result:
    """The ``lstat`` of ``name`` in directory ``dir_fd``, which must be a regular file of at
    most ``limit`` bytes.

    Raises:
        UnsafeFile: missing, a link or a special file, or too large.
    """
    try:
        st = os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
    except OSError as exc:
        raise UnsafeFile(_reason(exc)) from None
    return _checked(st, limit)


def _checked(st: os.stat_result, limit: int) -> os.stat_result:
    if not stat.S_ISREG(st.st_mode):
        raise UnsafeFile(f"is {_kind(st.st_mode)}, not a regular file")
    if st.st_size > limit:
        raise UnsafeFile(f"is {st.st_size} bytes, more than the {limit} a session file may hold")
    return st


def read_regular(
    name: str | Path, *, dir_fd: int | None = None, limit: int, follow: bool = False
) -> tuple[bytes, os.stat_result]:
    """The content of a regular file of at most ``limit`` bytes, and its ``fstat``.

    Args:
        name: the file (relative to ``dir_fd`` if given).
        dir_fd: a directory descriptor from :func:`open_directory`.
        limit: the largest size accepted [bytes].
        follow: follow a symbolic link (a log the user names may be one); the target must
            still be a regular file.

    Raises:
        UnsafeFile: missing, a link (unless ``follow``), a FIFO, device, directory or socket,
            or larger than ``limit`` (checked before reading).
    """
    flags = os.O_RDONLY | _NONBLOCK | _CLOEXEC | (0 if follow else _NOFOLLOW)
    try:
        fd = os.open(name, flags, dir_fd=dir_fd)
    except OSError as exc:
        raise UnsafeFile(_reason(exc)) from None
    try:
        st = _checked(os.fstat(fd), limit)
        chunks, left = [], st.st_size + 1  # one byte more: a file that grew is seen
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 24))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
    except OSError as exc:
        raise UnsafeFile(_reason(exc)) from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > limit:
        raise UnsafeFile(f"grew past the {limit} bytes a session file may hold while read")
    return data, st
