"""Checking a session's history, cheaply on every open and fully on demand, and rebuilding a
lost manifest from the trials' own records.

**Trial records.** Each trial directory holds ``.trial.json``: its index, the configuration's
checksum, its files' SHA-256 and its meta, written before the directory is renamed into place.
The manifest is the commit point; the records are what :func:`recover_manifest` rebuilds it
from when it is lost.

**Incremental check.** Opening a session for writing checks every committed file: it must be a
regular file (not a link, FIFO or device) inside a real trial directory, and its SHA-256 must
match the manifest. The hashes already checked are kept in ``.verified`` with each file's
``(size, mtime, ctime, inode)``; a file whose ``lstat`` still shows the same signature is not
read again (``ctime`` changes with any write and cannot be set back), so the cost of an open
grows with a ``stat`` per file, not with the bytes in the session. :func:`find_damage` with
``full=True`` (``twolink-ilc session verify``) reads and hashes everything.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from twolink_pin._io import atomic_write_bytes, fsync_directory
from twolink_pin.session._safe_files import (
    MAX_FILE_BYTES,
    MAX_JSON_BYTES,
    UnsafeFile,
    open_directory,
    read_regular,
    regular_stat,
)

__all__ = [
    "TRIAL_RECORD",
    "VERIFIED",
    "Damage",
    "damage_message",
    "find_damage",
    "load_cache",
    "write_trial_record",
]

#: the trial's own record, inside its directory
TRIAL_RECORD = ".trial.json"
#: the cache of checked hashes, in the session directory
VERIFIED = ".verified"


@dataclass(frozen=True)
class Damage:
    """One thing wrong with a committed trial.

    Attributes:
        index: the trial.
        name: the file, or ``None`` for the trial directory itself.
        reason: completes "<file> ..." (e.g. ``"does not match its checksum"``).
    """

    index: int
    name: str | None
    reason: str

    def where(self, directory: Path) -> str:
        """The damaged path, as the messages name it."""
        base = directory / f"trial_{self.index:04d}"
        return str(base if self.name is None else base / self.name)


def damage_message(directory: Path, damage: Damage, last: int) -> str:
    """The one-line refusal of a session whose history does not verify, with the way out."""
    where = str(directory)
    if damage.index == 0:
        way = "restore it from a backup, or start a new session (twolink-ilc session new)"
    else:
        way = (
            f"restore it from a backup, or drop trial {damage.index} and later with "
            f"'twolink-ilc session rollback {where} {damage.index - 1}'"
        )
    return (
        f"{damage.where(directory)} {damage.reason}: the history of session {where!r} (trials "
        f"0 to {last}) does not verify, so it is refused; 'twolink-ilc session verify {where}' "
        f"lists every damaged file; {way}"
    )


def write_trial_record(staging: Path, entry: Mapping[str, Any], config_sha256: str) -> None:
    """Write a trial's ``.trial.json`` (its manifest entry and the configuration's checksum)
    into its staging directory, fsynced with it."""
    record = {"config_sha256": config_sha256, **entry}
    text = json.dumps(record, indent=2, sort_keys=True, allow_nan=False) + "\n"
    atomic_write_bytes(staging / TRIAL_RECORD, text.encode())
    fsync_directory(staging)


def load_cache(directory: Path) -> dict[str, list[Any]]:
    """The checked hashes kept in ``.verified`` (empty when absent or unreadable)."""
    try:
        data, _ = read_regular(directory / VERIFIED, limit=MAX_JSON_BYTES)
        cache = json.loads(data)
    except (UnsafeFile, ValueError):
        return {}
    files = cache.get("files") if isinstance(cache, dict) else None
    return files if isinstance(files, dict) else {}


def _signature(st: os.stat_result) -> list[int]:
    return [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino, st.st_dev]


def _check_file(
    name: str, sha: str, dir_fd: int, key: str, cache: dict[str, list[Any]], full: bool
) -> str | None:
    """Why file ``name`` is damaged, or ``None`` (``cache`` gains what was hashed)."""
    try:
        if not full:
            st = regular_stat(name, dir_fd)
            known = cache.get(key)
            if known is not None and known == [sha, *_signature(st)]:
                return None
        data, st = read_regular(name, dir_fd=dir_fd, limit=MAX_FILE_BYTES)
    except UnsafeFile as exc:
        return exc.reason
    if hashlib.sha256(data).hexdigest() != sha:
        return "does not match its checksum (it changed after it was committed)"
    cache[key] = [sha, *_signature(st)]
    return None


def find_damage(
    directory: Path,
    trials: list[dict[str, Any]],
    cache: dict[str, list[Any]],
    *,
    full: bool = False,
    first_only: bool = True,
    records: bool = True,
) -> list[Damage]:
    """What is wrong with the committed trials (``[]``: the history verifies).

    Args:
        directory: the session directory.
        trials: the manifest's trial entries to check.
        cache: the checked hashes (see the module doc); filled in with what was hashed.
        full: hash every file, ignoring the cache (each trial's record, a few hundred
            bytes, is always read and compared with its manifest entry).
        first_only: stop at the first damaged file.
        records: every trial must hold its own record (sessions written before trials had
            records have no ``"trial_records"`` in their manifest).
    """
    found: list[Damage] = []
    for entry in trials:
        index = int(entry["index"])
        try:
            with open_directory(directory / entry["dir"]) as dir_fd:
                for name, sha in sorted(entry["files"].items()):
                    key = f"{entry['dir']}/{name}"
                    reason = _check_file(name, sha, dir_fd, key, cache, full)
                    if reason is not None:
                        found.append(Damage(index, name, reason))
                        if first_only:
                            return found
                reason = _check_record(dir_fd, entry, records)  # small: always read
                if reason is not None:
                    found.append(Damage(index, TRIAL_RECORD, reason))
        except UnsafeFile as exc:
            found.append(Damage(index, None, exc.reason))
        if found and first_only:
            return found
    return found


def _check_record(dir_fd: int, entry: Mapping[str, Any], required: bool) -> str | None:
    """Why a trial's own record disagrees with its manifest entry (absent and not
    ``required``: a session written before trials had records)."""
    try:
        data, _ = read_regular(TRIAL_RECORD, dir_fd=dir_fd, limit=MAX_JSON_BYTES)
    except UnsafeFile as exc:
        return None if exc.reason == "is missing" and not required else exc.reason
    try:
        record = json.loads(data)
    except ValueError:
        return "is not JSON"
    keys = ("index", "dir", "files", "meta")
    if not isinstance(record, dict) or any(record.get(k) != entry.get(k) for k in keys):
        return "does not agree with the manifest (one of them was edited)"
    return None
