"""Rebuilding a session's lost manifest from its trials' own records (``.trial.json``).

Used by :meth:`SessionStore.recover <twolink_pin.session.store.SessionStore.recover>`
(``twolink-ilc session recover DIR``): trial 0, 1, 2, ... are taken in order while their
directory exists; each must hold a record naming its own index, the checksum of the
``config.json`` beside it and every file with its SHA-256, and every such file must be a
regular file that matches. The first trial that does not is named, with why.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
from pathlib import Path
from typing import Any

from twolink_pin.exceptions import SessionStoreError
from twolink_pin.session._safe_files import (
    MAX_FILE_BYTES,
    MAX_JSON_BYTES,
    UnsafeFile,
    is_plain_name,
    open_directory,
    read_regular,
)
from twolink_pin.session._store_files import (
    CONFIG,
    MANIFEST,
    is_leftover,
    is_trial_dir,
    load_manifest,
    trial_dirname,
)
from twolink_pin.session._verify import TRIAL_RECORD

__all__ = ["leftovers", "missing_manifest", "recover_trials", "recoverable", "refuse_to_create"]


def _trial_entry(directory: Path, index: int, config_sha: str) -> dict[str, Any]:
    """Trial ``index``'s manifest entry, from its record, every file checked.

    Raises:
        UnsafeFile: why the trial cannot be recovered.
    """
    name = f"trial_{index:04d}"
    with open_directory(directory / name) as dir_fd:
        try:
            data, _ = read_regular(TRIAL_RECORD, dir_fd=dir_fd, limit=MAX_JSON_BYTES)
        except UnsafeFile as exc:
            raise UnsafeFile(
                f"has no readable record of its own ({TRIAL_RECORD} {exc.reason})"
            ) from None
        try:
            record = json.loads(data)
        except ValueError:
            raise UnsafeFile(f"has a damaged record ({TRIAL_RECORD} is not JSON)") from None
        files = record.get("files") if isinstance(record, dict) else None
        if (
            not isinstance(files, dict)
            or record.get("index") != index
            or record.get("dir") != name
            or not isinstance(record.get("meta"), dict)
            or not all(is_plain_name(n) and isinstance(s, str) for n, s in files.items())
        ):
            raise UnsafeFile(f"has a damaged record ({TRIAL_RECORD} does not describe it)")
        if record.get("config_sha256") != config_sha:
            raise UnsafeFile("was recorded with another config.json (its checksum differs)")
        for file, sha in sorted(files.items()):
            try:
                content, _ = read_regular(file, dir_fd=dir_fd, limit=MAX_FILE_BYTES)
            except UnsafeFile as exc:
                raise UnsafeFile(f"cannot be recovered: its file {file!r} {exc.reason}") from None
            if hashlib.sha256(content).hexdigest() != sha:
                raise UnsafeFile(
                    f"cannot be recovered: its file {file!r} does not match its checksum"
                )
    return {"index": index, "dir": name, "files": files, "meta": record["meta"]}


def recover_trials(directory: Path, config_bytes: bytes) -> list[dict[str, Any]]:
    """The manifest's trial entries rebuilt from the trial directories.

    Args:
        directory: the session directory.
        config_bytes: the content of its ``config.json``.

    Raises:
        SessionStoreError: a trial that cannot be recovered, named with the reason (and what
            to do with the trials after it).
    """
    where = str(directory)
    config_sha = hashlib.sha256(config_bytes).hexdigest()
    present = sorted(int(p.name[6:]) for p in directory.iterdir() if is_trial_dir(p.name))
    trials: list[dict[str, Any]] = []
    for index in range(present[-1] + 1 if present else 0):
        try:
            trials.append(_trial_entry(directory, index, config_sha))
        except UnsafeFile as exc:
            reason = exc.reason
            if index == 0:
                raise SessionStoreError(
                    f"{where}: trial 0 (the initial input) {reason}; the session cannot be "
                    "recovered: start a new one (twolink-ilc session new) in another directory",
                    where,
                ) from None
            raise SessionStoreError(
                f"{where}: trial {index} {reason}; trials 0 to {index - 1} can be recovered: "
                f"move trial_{index:04d} and the later trial directories out of {where!r}, then "
                "run recover again",
                where,
            ) from None
    if not trials:
        raise SessionStoreError(
            f"{where}: holds no trial directory (trial_0000, ...); nothing to recover", where
        )
    return trials


def _trials_held(directory: Path) -> list[str]:
    """The trial directories (names) that hold measured trials: every one but trial 0."""
    return sorted(p.name for p in directory.iterdir() if is_trial_dir(p.name) and int(p.name[6:]))


def _listing(names: list[str]) -> str:
    shown = ", ".join(names[:3]) + (f", ... {names[-1]}" if len(names) > 3 else "")
    return f"{len(names)} trial{'s' if len(names) > 1 else ''}: {shown}"


def refuse_to_create(directory: Path) -> None:
    """Refuse to create a session where one is, or where trials are (nothing is deleted).

    Raises:
        SessionStoreError: a manifest, or measured trials without a manifest.
    """
    where = str(directory)
    if os.path.lexists(directory / MANIFEST):
        raise SessionStoreError(
            f"directory: {where!r} already holds a session ({MANIFEST}): continue it with "
            f"'twolink-ilc session next {where} --out FILE', or choose a new or empty directory",
            where,
        )
    held = _trials_held(directory)
    if held:
        raise SessionStoreError(
            f"directory: {where!r} holds measured trials ({_listing(held)}) but no {MANIFEST}; "
            f"nothing was deleted: rebuild the manifest from them with 'twolink-ilc session "
            f"recover {where}', or choose a new or empty directory",
            where,
        )


def missing_manifest(directory: Path) -> str:
    """The message of a session directory without a manifest."""
    where = str(directory)
    held = _trials_held(directory)
    if held:
        return (
            f"directory: {where!r} holds measured trials ({_listing(held)}) but no {MANIFEST} "
            f"(lost, or deleted): rebuild it from the trials with 'twolink-ilc session recover "
            f"{where}'"
        )
    return (
        f"directory: {where!r} holds an incomplete session (its creation was interrupted "
        f"before the manifest was written): start it again with 'twolink-ilc session new {where}'"
    )


def leftovers(directory: Path, manifest: dict[str, Any]) -> tuple[list[Path], list[Path]]:
    """What an interrupted write left: ``(to remove, to set aside)``.

    Removed: temporaries, staging and trash directories (never listed by any manifest: no
    trial is committed before its directory is renamed into place) and the directories a
    rollback dropped (listed as such). Set aside (:func:`set_aside`), never deleted: the trial
    directory ``last + 1``, which an interrupted commit renamed into place, or which a manifest
    shortened by one trial no longer lists; it holds a complete trial either way.

    Raises:
        SessionStoreError: a trial directory that the manifest does not list and that no
            interrupted write can have left (the manifest lost trials?); nothing is changed.
    """
    last = len(manifest["trials"]) - 1
    kept = {t["dir"] for t in manifest["trials"]}
    dropped = manifest.get("dropped")
    removable = set(dropped if isinstance(dropped, list) else []) - kept
    uncommitted = {trial_dirname(last + 1)} - removable - kept
    found, aside, strays = [], [], []
    for entry in directory.iterdir():
        name = entry.name
        if is_leftover(name) or name in removable:
            found.append(entry)
        elif name in uncommitted:
            aside.append(entry)
        elif is_trial_dir(name) and name not in kept:
            strays.append(name)
    if strays:
        where = str(directory)
        raise SessionStoreError(
            f"directory: {where!r} holds {', '.join(sorted(strays)[:3])}, which its {MANIFEST} "
            f"(trials 0 to {last}) does not list; nothing was changed: if the manifest lost "
            f"trials, move it away and rebuild it with 'twolink-ilc session recover {where}'",
            where,
        )
    return found, aside


def recoverable(directory: Path) -> bytes:
    """The ``config.json`` of a session whose manifest is lost or damaged (a damaged one is
    moved aside to ``manifest.damaged-<random>.json``, never deleted).

    Raises:
        SessionStoreError: not a session directory, an intact manifest, or no readable
            configuration.
    """
    where = str(directory)
    if not directory.is_dir():
        raise SessionStoreError(f"directory: {where!r} is not a directory", where)
    try:
        config_bytes, _ = read_regular(directory / CONFIG, limit=MAX_JSON_BYTES)
    except UnsafeFile as exc:
        raise SessionStoreError(
            f"{directory / CONFIG} {exc.reason}: without the configuration the session cannot "
            "be recovered; restore it from a backup",
            where,
        ) from None
    manifest = directory / MANIFEST
    if os.path.lexists(manifest):
        try:
            load_manifest(directory)
        except SessionStoreError:
            if manifest.is_dir() and not manifest.is_symlink():
                raise SessionStoreError(
                    f"{manifest} is a directory: move it away, then run recover again", where
                ) from None
            os.rename(manifest, directory / f"manifest.damaged-{secrets.token_hex(4)}.json")
        else:
            raise SessionStoreError(
                f"directory: {where!r}: its {MANIFEST} is intact, nothing to recover (check the "
                f"trials with 'twolink-ilc session verify {where}')",
                where,
            )
    return config_bytes
