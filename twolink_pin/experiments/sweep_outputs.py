"""The files of a sweep in its directory, written as one consistent set.

A sweep directory holds ``runs.jsonl`` (:mod:`~twolink_pin.experiments.sweep_journal`) and the
outputs ``table.txt``, ``sweep.png`` and ``sweep.json``. Whatever kills the sweep, and when, the
directory describes one sweep:

1. :func:`sweep_lock` holds an exclusive lock (``.sweep.lock``, released by the kernel when
   the process dies), so two sweeps never write into one directory;
2. :func:`clean_temporaries` removes what a killed earlier sweep left: the temporary files of
   its atomic writes (``.NAME.*.tmp``);
3. :func:`clear_outputs` removes the previous outputs *before* the journal is (re)started,
   ``sweep.json`` first, so the new journal never stands beside another sweep's outputs;
4. :func:`write_outputs` writes the new ones when every run is in, each atomically, and
   ``sweep.json`` last: where ``sweep.json`` exists, the table and plot beside it are its own.

No file is ever left half-written: every write goes to a temporary file renamed into place.
"""

from __future__ import annotations

import contextlib
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from twolink_pin._io import atomic_write_text
from twolink_pin.exceptions import InputError

__all__ = [
    "JOURNAL",
    "OUTPUTS",
    "clean_temporaries",
    "clear_outputs",
    "sweep_lock",
    "write_outputs",
]

#: the journal's file name
JOURNAL = "runs.jsonl"
#: the outputs, in the order they are written (``sweep.json`` last, removed first)
OUTPUTS = ("table.txt", "sweep.png", "sweep.json")
_LOCK = ".sweep.lock"


@contextlib.contextmanager
def sweep_lock(
    out: Path, option: str = "out", *, who: str = "another sweep", name: str = _LOCK
) -> Iterator[None]:
    """Hold an exclusive lock on the output directory ``out`` (POSIX ``flock`` on
    ``out/name``, opened without following a link; a no-op where there is no ``flock``).

    Args:
        out: the directory.
        option: the flag to name in the message.
        who: the holder, as the message names it (``"another sweep"``).
        name: the lock file's name in ``out``.

    Raises:
        InputError: another process holds it, or the lock file is a link or a special file
            (``argument`` is ``option``).
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        yield
        return
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | os.O_NONBLOCK
    try:
        fd = os.open(out / name, flags, 0o666)
    except OSError as exc:
        raise InputError(
            f"{option}: the lock file {str(out / name)!r} cannot be opened without following a "
            f"link ({exc.strerror or exc}); remove it and try again",
            option,
        ) from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise InputError(
                f"{option}: the lock file {str(out / name)!r} is not a regular file; remove it "
                "and try again",
                option,
            )
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(
                f"{option}: {who} is writing into {str(out)!r}; wait for it or use "
                "another directory",
                option,
            ) from None
        yield
    finally:
        os.close(fd)


def clean_temporaries(out: Path) -> list[Path]:
    """Remove the temporary files a killed sweep's atomic writes left in ``out``.

    Returns:
        The files removed.
    """
    removed = []
    for name in (JOURNAL, *OUTPUTS):
        for tmp in out.glob(f".{name}.*.tmp"):
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
                removed.append(tmp)
    return removed


def clear_outputs(out: Path) -> None:
    """Remove the outputs of an earlier sweep from ``out``, ``sweep.json`` first."""
    for name in reversed(OUTPUTS):
        with contextlib.suppress(FileNotFoundError):
            (out / name).unlink()


def write_outputs(result: Any, out: Path) -> str:
    """Write ``table.txt``, ``sweep.png`` and then ``sweep.json`` of the
    :class:`~twolink_pin.experiments.sweeps.SweepResult` ``result`` into ``out``.

    Returns:
        The table's text.
    """
    text: str = result.table()
    atomic_write_text(out / "table.txt", text + "\n")
    result.plot(out / "sweep.png")
    result.to_json(out / "sweep.json")
    return text
