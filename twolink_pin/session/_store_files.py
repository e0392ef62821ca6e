"""The pieces of a session directory: names, one trial's record and writer, safe removal.

:mod:`twolink_pin.session.store` builds the store on these; see its docstring for the layout
and the crash guarantees.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import secrets
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from twolink_pin._io import atomic_write_bytes, fsync_directory
from twolink_pin.exceptions import InputError, SessionStoreError
from twolink_pin.session._safe_files import MAX_JSON_BYTES, UnsafeFile, is_plain_name, read_regular

__all__ = [
    "ASIDE",
    "CONFIG",
    "FORMAT",
    "MANIFEST",
    "VERSION",
    "TrialRecord",
    "TrialWriter",
    "how_to_recover",
    "is_leftover",
    "is_trial_dir",
    "load_manifest",
    "new_manifest",
    "remove_entry",
    "seal",
    "set_aside",
    "to_json",
    "trial_dirname",
]

#: ``manifest.json``'s "format" value and version
FORMAT, VERSION = "twolink-ilc-session", 1
#: the configuration and manifest file names
CONFIG, MANIFEST = "config.json", "manifest.json"
_TRIAL = re.compile(r"trial_(\d{4,})")
_LEFTOVER = re.compile(r"\.(staging|trash)-.*|\..*\.tmp")
_SHA = re.compile(r"[0-9a-f]{64}")


def how_to_recover(name: str, where: str) -> str:
    """The way out of a missing or damaged manifest / configuration, for the messages."""
    if name == MANIFEST:
        return (
            f"; if the manifest is lost or damaged, move it away and rebuild it from the trials "
            f"with 'twolink-ilc session recover {where}'"
        )
    return "; the configuration cannot be rebuilt: restore it from a backup"


def is_trial_dir(name: str) -> bool:
    """Whether ``name`` has the form of a trial directory (``trial_0007``)."""
    return _TRIAL.fullmatch(name) is not None


def is_leftover(name: str) -> bool:
    """Whether ``name`` is what an interrupted write leaves: a staging or trash directory,
    or a temporary file of an atomic write (``.<name>.<random>.tmp``)."""
    return _LEFTOVER.fullmatch(name) is not None


def trial_dirname(index: int) -> str:
    """The directory name of trial ``index`` (``trial_0007``)."""
    return f"trial_{index:04d}"


def to_json(name: str, value: Any) -> bytes:
    try:
        return (json.dumps(value, indent=2, sort_keys=True, allow_nan=False) + "\n").encode()
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: expected JSON-serializable data, got {exc}", name) from None


def remove_entry(path: Path, directory: Path) -> None:
    """Delete a leftover file or directory (renamed aside first, so that a kill mid-way
    leaves only a ``.trash-*`` entry)."""
    if path.is_dir() and not path.is_symlink():
        trash = directory / f".trash-{secrets.token_hex(6)}"
        os.rename(path, trash)
        shutil.rmtree(trash, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


#: where a trial directory the manifest does not list is moved, never deleted
ASIDE = ".uncommitted"


def set_aside(path: Path, directory: Path) -> str:
    """Move a trial directory the manifest does not list (an interrupted commit's, or one a
    shortened manifest lost) into ``DIR/.uncommitted/<name>-<random>/``, and say so: the
    one-line notice (what was moved, where, how to restore it). Its bytes stay as they were."""
    aside = directory / ASIDE
    if not aside.is_dir() or aside.is_symlink():
        if os.path.lexists(aside):  # something else under the name: keep it, use another
            aside = directory / f"{ASIDE}-{secrets.token_hex(4)}"
        aside.mkdir()
    target = aside / f"{path.name}-{secrets.token_hex(4)}"
    os.rename(path, target)
    fsync_directory(aside)
    fsync_directory(directory)
    where = str(directory)
    return (
        f"{path} is not in {MANIFEST} (an interrupted commit, or a manifest that lost its last "
        f"trial): moved it, unchanged, to {target}; to restore it as a trial, move "
        f"{MANIFEST} away, move it back to {path} and run 'twolink-ilc session recover {where}'"
    )


@dataclass(frozen=True)
class TrialRecord:
    """One committed trial.

    Attributes:
        index: the trial number (0 is the initial state written by ``create``).
        path: its directory.
        files: file name -> SHA-256 (hex) of its content.
        meta: the small JSON-able dict committed with it.
    """

    index: int
    path: Path
    files: Mapping[str, str]
    meta: Mapping[str, Any] = field(default_factory=dict)

    def file(self, name: str) -> Path:
        """The path of one of its files."""
        if name not in self.files:
            raise InputError(
                f"name: trial {self.index} has no file {name!r}; it has {sorted(self.files)}",
                "name",
            )
        return self.path / name


class TrialWriter:
    """Collects one trial's files; see :meth:`SessionStore.begin_trial`.

    Attributes:
        index: the number the trial gets.
        path: the staging directory: write the trial's files here (flat, no sub-directories,
            names not starting with ``.``), with :meth:`write_bytes` or any writer given
            :meth:`file`.
        meta: a JSON-able dict committed with the trial (fill it in before the block ends).
        record: the committed :class:`TrialRecord`, once the block has ended without error.
    """

    def __init__(self, index: int, path: Path, meta: Mapping[str, Any] | None) -> None:
        self.index, self.path = index, path
        self.meta: dict[str, Any] = dict(meta or {})
        self.record: TrialRecord | None = None

    def file(self, name: str) -> Path:
        """The path at which to write file ``name`` of this trial."""
        if not isinstance(name, str) or not name or name.startswith(".") or Path(name).name != name:
            raise InputError(
                f"name: expected a plain file name not starting with '.', got {name!r}", "name"
            )
        return self.path / name

    def write_bytes(self, name: str, data: bytes) -> Path:
        """Write file ``name`` of this trial."""
        return atomic_write_bytes(self.file(name), data)

    def write_text(self, name: str, text: str) -> Path:
        """Write file ``name`` of this trial as UTF-8 text."""
        return self.write_bytes(name, text.encode("utf-8"))


def seal(staging: Path) -> dict[str, str]:
    """Checksum and fsync every file of a staging directory; drop stray temporaries."""
    files: dict[str, str] = {}
    for entry in sorted(staging.iterdir()):
        if is_leftover(entry.name):
            remove_entry(entry, staging)
            continue
        if not entry.is_file() or entry.is_symlink() or entry.name.startswith("."):
            raise InputError(
                f"files: a trial holds plain files only, got {entry.name!r} in {staging}",
                "files",
            )
        with open(entry, "rb") as fh:
            files[entry.name] = hashlib.sha256(fh.read()).hexdigest()
            os.fsync(fh.fileno())
    fsync_directory(staging)
    return files


def new_manifest(config_bytes: bytes, trials: list[dict[str, Any]]) -> dict[str, Any]:
    """A manifest of ``trials`` for the configuration ``config_bytes`` (every trial holding its
    own record, ``.trial.json``)."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "config_sha256": hashlib.sha256(config_bytes).hexdigest(),
        "trial_records": 1,
        "trials": trials,
    }


def load_manifest(directory: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """The manifest and the configuration of a session directory, checked.

    Args:
        directory: the session directory.

    Returns:
        ``(manifest, config)``.

    Raises:
        SessionStoreError: a file is unreadable or not JSON, the manifest is of another format
            or version, or the configuration does not match the manifest's checksum.
    """
    where = str(directory)
    texts = []
    for name in (MANIFEST, CONFIG):
        try:
            texts.append(read_regular(directory / name, limit=MAX_JSON_BYTES)[0])
        except UnsafeFile as exc:
            raise SessionStoreError(
                f"{directory / name} {exc.reason}{how_to_recover(name, where)}", where
            ) from None
    config_bytes = texts[1]
    try:
        manifest, config = json.loads(texts[0]), json.loads(config_bytes)
    except ValueError as exc:
        raise SessionStoreError(f"{where}: cannot read the session: {exc}", where) from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise SessionStoreError(f"{where}: {MANIFEST} is not a {FORMAT} manifest", where)
    if manifest.get("version") != VERSION:
        raise SessionStoreError(
            f"{where}: manifest version {manifest.get('version')!r}, this library reads "
            f"version {VERSION}",
            where,
        )
    if hashlib.sha256(config_bytes).hexdigest() != manifest.get("config_sha256"):
        raise SessionStoreError(f"{where}: {CONFIG} does not match its checksum", where)
    trials = manifest.get("trials")
    ok = isinstance(trials, list) and all(
        isinstance(e, dict)
        and e.get("index") == k
        and e.get("dir") == trial_dirname(k)
        and isinstance(e.get("files"), dict)
        and isinstance(e.get("meta"), dict)
        for k, e in enumerate(trials)
    )
    if not ok or not trials or not isinstance(config, dict):
        raise SessionStoreError(
            f"{where}: {MANIFEST} is damaged (its trial list){how_to_recover(MANIFEST, where)}",
            where,
        )
    for entry in trials:
        for name, sha in entry["files"].items():
            if not is_plain_name(name) or not (isinstance(sha, str) and _SHA.fullmatch(sha)):
                raise SessionStoreError(
                    f"{where}: {MANIFEST} is damaged: trial {entry['index']} lists {name!r}, "
                    f"not a plain file name with its SHA-256{how_to_recover(MANIFEST, where)}",
                    where,
                )
    return manifest, config
