"""The trials a robot aborted, kept beside a session's trials: ``robot_aborts.json``.

An aborted trial (:class:`~twolink_pin.exceptions.TrialAborted`: a tracking error past its
bound, a reflex, a broken connection, Ctrl-C) is never recorded, so nothing is learned from it,
and the session's manifest and trials stay byte for byte as they were. What happened is still
worth knowing, so :func:`append_abort` adds one entry per abort to this file (written
atomically, under the session's writer lock), and ``twolink-ilc session status`` lists them.
An entry: ``before_trial`` (the trial it was to be), ``stage`` (``"homing"`` or ``"trial"``),
``cause``, ``sample``, ``message`` and, for an abort during a trial, ``robot`` (its robot log's
figures: cycles, missed cycles, clipped samples, the homing residual). A trial that ran to its
end but lost samples, and was run again, is noted the same way with the cause
``"lost-samples"`` (:mod:`~twolink_pin.robots.session_run`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from twolink_pin._io import atomic_write_text
from twolink_pin.exceptions import SessionStoreError

__all__ = ["ROBOT_ABORTS", "append_abort", "read_aborts"]

#: the file of a session directory that lists its aborted robot trials
ROBOT_ABORTS = "robot_aborts.json"


def read_aborts(directory: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The aborted robot trials of the session in ``directory`` (``[]`` if none).

    Raises:
        SessionStoreError: the file is there but is not a list of aborts.
    """
    path = Path(directory) / ROBOT_ABORTS
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return []
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise SessionStoreError(f"{path}: not JSON ({exc})", str(directory)) from None
    aborts = data.get("aborts") if isinstance(data, dict) else None
    if not isinstance(aborts, list) or not all(isinstance(a, dict) for a in aborts):
        raise SessionStoreError(
            f"{path}: expected {{'aborts': [...]}} (one object per aborted trial)", str(directory)
        )
    return aborts


def append_abort(directory: str | os.PathLike[str], entry: dict[str, Any]) -> list[dict[str, Any]]:
    """Add ``entry`` (JSON-ready) to the session's aborted trials, atomically; the caller holds
    the session open for writing.

    Returns:
        All the aborts, ``entry`` last.
    """
    aborts = [*read_aborts(directory), dict(entry)]
    text = json.dumps({"aborts": aborts}, indent=1, sort_keys=True) + "\n"
    atomic_write_text(Path(directory) / ROBOT_ABORTS, text)
    return aborts
