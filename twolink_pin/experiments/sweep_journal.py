"""The journal of a sweep, ``runs.jsonl``: what makes a stopped sweep resumable.

A JSON-lines file. Line 1, the header, names the sweep; every further line is one finished run,
appended as it arrives:

.. code-block:: text

    {"journal": "twolink-ilc sweep", "format": 1, "version": "0.1.0", "sweep": {...}}
    {"law": "pd", "index": 3, "params": {"m1": 1.21}, "status": "converged", ..., "seed": 0}

``"sweep"`` (:func:`sweep_key`) is everything the runs depend on: the base set-up, the laws,
the ranges, the number of arms and the seed of their draw. A run line is an
:class:`~twolink_pin.experiments.sweeps.Outcome` with the draw's ``seed``; its ``index`` and
``params`` say which arm of the draw it ran. :meth:`Journal.resume` reads a journal back: it
refuses one whose header names another sweep (saying what differs), and it drops a last line cut
short (a kill while it was written) and runs that no longer match the draw.

Writes are kill-safe: the header (and, on resume, the runs kept) go in with an atomic replace,
and each run is one ``write`` on a file opened for appending, so a ``SIGKILL`` leaves whole lines
(a power cut may still cut the last one, which :meth:`Journal.resume` then drops).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from twolink_pin._io import atomic_write_text
from twolink_pin.exceptions import InputError

__all__ = ["FORMAT", "MAGIC", "Journal", "sweep_key"]

#: the header's ``"journal"`` value
MAGIC = "twolink-ilc sweep"
#: the journal's format
FORMAT = 1


def sweep_key(
    setup: Any,
    laws: Mapping[str, Any],
    ranges: Mapping[str, Sequence[float]],
    samples: int,
    seed: int | None,
) -> dict[str, Any]:
    """Everything a sweep's runs depend on, JSON-normalised (tuples as lists).

    Args:
        setup: the base :class:`~twolink_pin.experiments.setup.ILCSetup` (its law left out).
        laws: ``{name: LawSpec}``.
        ranges: ``{name: (low, high)}``, checked.
        samples: arms drawn.
        seed: seed of the draw.
    """
    base = setup.to_dict()
    base.pop("law", None)
    key = {
        "setup": base,
        "laws": {name: _law_key(spec) for name, spec in laws.items()},
        "ranges": {k: list(v) for k, v in ranges.items()},
        "samples": samples,
        "seed": seed,
    }
    normalised: dict[str, Any] = json.loads(json.dumps(key))
    return normalised


def _law_key(spec: Any) -> dict[str, Any]:
    """A law's options in the key; ``task_model`` only when chosen (as before it existed)."""
    out = asdict(spec)
    if out.get("task_model") == "auto":
        out.pop("task_model")
    return out


def _differences(old: Any, new: Any, path: str = "") -> list[str]:
    """Where two JSON values differ, e.g. ``["samples: 4 in the journal, 8 now"]``."""
    if isinstance(old, dict) and isinstance(new, dict):
        out: list[str] = []
        for k in sorted(set(old) | set(new)):
            where = f"{path}.{k}" if path else str(k)
            if k not in old or k not in new:
                out.append(f"{where}: {'new' if k not in old else 'gone'}")
            else:
                out.extend(_differences(old[k], new[k], where))
        return out
    return [] if old == new else [f"{path}: {old!r} in the journal, {new!r} now"]


def _version() -> str:
    from twolink_pin import __version__

    return str(__version__)


def _header(key: dict[str, Any]) -> str:
    head = {"journal": MAGIC, "format": FORMAT, "version": _version(), "sweep": key}
    return json.dumps(head) + "\n"


class Journal:
    """An open sweep journal: :meth:`start` a new one or :meth:`resume` one; then
    :meth:`append` each finished run and :meth:`close`.

    Attributes:
        path: the file.
    """

    def __init__(self, path: Path, fd: int) -> None:
        self.path = path
        self._fd = fd

    @classmethod
    def start(cls, path: str | os.PathLike[str], key: dict[str, Any]) -> Journal:
        """A new journal at ``path`` (replacing any file there) with the header of ``key``."""
        dest = atomic_write_text(path, _header(key))
        return cls(dest, os.open(dest, os.O_WRONLY | os.O_APPEND))

    @staticmethod
    def check(path: str | os.PathLike[str], key: dict[str, Any]) -> list[str]:
        """The lines of the journal at ``path`` if it is the journal of the sweep ``key``
        (``[]`` if there is no file); nothing is written.

        Raises:
            InputError: ``argument="resume"``: the file is not a sweep journal, or its header
                names another sweep (the message lists what differs, at most three).
        """
        dest = Path(path)
        if not dest.exists():
            return []
        lines = dest.read_text(encoding="utf-8", errors="replace").splitlines()
        if not lines:
            return []
        try:
            head = json.loads(lines[0])
        except json.JSONDecodeError:
            head = None
        if not isinstance(head, dict) or head.get("journal") != MAGIC:
            raise InputError(
                f"resume: {str(dest)!r} is not a sweep journal (no '{MAGIC}' header: written "
                "by an older twolink-ilc, or not by a sweep); start over without resuming",
                "resume",
            )
        old = {k: head.get(k) for k in ("format", "version")}
        new = {"format": FORMAT, "version": _version()}
        diff = _differences(old, new) + _differences(head.get("sweep"), key)
        if diff:
            shown = "; ".join(diff[:3]) + (f"; and {len(diff) - 3} more" if len(diff) > 3 else "")
            raise InputError(
                f"resume: {str(dest)!r} is the journal of another sweep ({shown}); resume with "
                "the same options, or start over without resuming (or in another directory)",
                "resume",
            )
        return lines

    @classmethod
    def resume(
        cls,
        path: str | os.PathLike[str],
        key: dict[str, Any],
        draw: Sequence[Mapping[str, float]],
        laws: Sequence[str],
    ) -> tuple[Journal, list[dict[str, Any]]]:
        """Reopen the journal at ``path`` of the sweep ``key``: ``(journal, runs kept)``.

        A run is kept if its law is one of ``laws`` and its ``params`` are arm ``index`` of
        ``draw`` exactly; a failed run is not kept (it runs again). A missing file starts a new
        journal. The file is rewritten (atomically) with the runs kept, the last kept per
        ``(law, index)``.

        Raises:
            InputError: as :meth:`check`.
        """
        lines = cls.check(path, key)
        if not lines:
            return cls.start(path, key), []
        kept: dict[tuple[str, int], dict[str, Any]] = {}
        for line in lines[1:]:
            try:
                run = json.loads(line)
                index = int(run["index"])
                matches = run["law"] in laws and 0 <= index < len(draw)
                matches = matches and run["params"] == dict(draw[index])
            except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                continue  # a line cut short by a kill
            if matches and run.get("status") != "failed":
                kept[(run["law"], index)] = run
        runs = list(kept.values())
        text = _header(key) + "".join(json.dumps(run) + "\n" for run in runs)
        dest = atomic_write_text(path, text)
        return cls(dest, os.open(dest, os.O_WRONLY | os.O_APPEND)), runs

    def append(self, run: Mapping[str, Any]) -> None:
        """Append one run as one line (one ``write`` call, retried only if it was short)."""
        data = (json.dumps(dict(run)) + "\n").encode("utf-8")
        view = memoryview(data)
        while view:
            view = view[os.write(self._fd, view) :]

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
