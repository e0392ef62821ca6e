"""A crash-safe directory of trials: :class:`SessionStore`.

Layout (docs/sessions.md has the details)::

    DIR/
      .lock            the write lock (fcntl.flock; holds the holder's process id)
      config.json      the configuration, written once by create()
      manifest.json    the journal: the config's checksum and, per complete trial, its
                       directory, its files' SHA-256 and a small JSON "meta"
      trial_0000/      the initial state (files given to create())
      trial_0001/ ...  one directory per committed trial

**Commit.** A trial's files are written into a hidden staging directory, each fsynced with the
directory, which is then renamed to ``trial_<k>``; the trial exists only once
``manifest.json`` is replaced (atomically, fsynced) by one that lists it. A process killed at
any instant therefore leaves the store at the last complete trial: what it left half-done
(staging directories, a ``trial_<k>`` that the manifest does not list, temporary files) is
ignored by readers and removed by the next :meth:`SessionStore.open` for writing. Committed
files are never rewritten; :meth:`SessionStore.rollback` commits a shorter manifest first and
only then deletes the dropped directories.

**Lock.** Opening for writing takes an exclusive non-blocking lock; a second writer gets a
:class:`~twolink_pin.exceptions.SessionLockedError` naming the directory and the holder's
process id. Opening read-only (``writable=False``) takes no lock and changes nothing.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import secrets
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from twolink_pin._io import atomic_write_bytes, fsync_directory
from twolink_pin.exceptions import InputError, SessionStoreError
from twolink_pin.session._lock import LOCK_NAME, DirectoryLock
from twolink_pin.session._store_files import (
    CONFIG,
    FORMAT,
    MANIFEST,
    VERSION,
    TrialRecord,
    TrialWriter,
    is_leftover,
    is_trial_dir,
    load_manifest,
    remove_entry,
    seal,
    to_json,
    trial_dirname,
)

__all__ = ["SessionStore", "TrialRecord", "TrialWriter"]


class SessionStore:
    """A session directory: configuration, trials, manifest and lock (see the module doc).

    Create one with :meth:`create` or :meth:`open`, not the constructor. Use it as a context
    manager (or call :meth:`close`) to release the lock.

    Attributes:
        directory: the session directory.
        writable: whether this object holds the write lock.
    """

    def __init__(self, directory: Path, lock: DirectoryLock | None) -> None:
        self.directory = directory
        self._lock = lock
        self._manifest: dict[str, Any] = {}
        self._config: dict[str, Any] = {}
        self._busy = False

    # -- opening ---------------------------------------------------------------------------

    @classmethod
    def create(
        cls,
        directory: str | os.PathLike[str],
        config: Mapping[str, Any],
        initial_files: Mapping[str, bytes] | None = None,
        initial_meta: Mapping[str, Any] | None = None,
    ) -> SessionStore:
        """Create a store in a new or empty directory, open for writing.

        A directory left by a ``create`` that was killed before it finished (no
        ``manifest.json``, only the store's own files) counts as empty.

        Args:
            directory: the session directory (created with its parents if missing).
            config: the configuration, JSON-serializable; written once to ``config.json``.
            initial_files: file name -> content of trial 0 (e.g. the first feedforward).
            initial_meta: JSON-able meta of trial 0.

        Returns:
            The store, holding the lock, at trial 0.

        Raises:
            SessionStoreError: the directory already holds a session, or other files.
            SessionLockedError: another process holds the directory.
            InputError: ``config`` or ``initial_meta`` is not JSON-serializable, or a file
                name is not a plain name.
        """
        path = Path(directory)
        config_bytes = to_json("config", dict(config))
        if path.exists() and not path.is_dir():
            raise SessionStoreError(f"directory: {str(path)!r} is a file", str(path))
        path.mkdir(parents=True, exist_ok=True)
        if (path / MANIFEST).exists():
            raise SessionStoreError(
                f"directory: {str(path)!r} already holds a session; open it instead", str(path)
            )
        foreign = sorted(e.name for e in path.iterdir() if not cls._own(e.name))
        if foreign:
            raise SessionStoreError(
                f"directory: {str(path)!r} is not empty (holds {', '.join(foreign[:5])}); "
                "choose a new or empty directory",
                str(path),
            )
        store = cls(path, DirectoryLock(path, "session directory"))
        try:
            for entry in path.iterdir():
                if entry.name != LOCK_NAME:
                    remove_entry(entry, path)
            atomic_write_bytes(path / CONFIG, config_bytes)
            store._config = json.loads(config_bytes)
            store._manifest = {
                "format": FORMAT,
                "version": VERSION,
                "config_sha256": hashlib.sha256(config_bytes).hexdigest(),
                "trials": [],
            }
            with store._stage(0, initial_meta) as writer:
                for name, data in (initial_files or {}).items():
                    writer.write_bytes(name, data)
        except BaseException:
            store.close()
            raise
        return store

    @classmethod
    def open(cls, directory: str | os.PathLike[str], *, writable: bool = True) -> SessionStore:
        """Open an existing store.

        Opening for writing takes the lock and removes what an interrupted write left
        (uncommitted trial directories, staging directories, temporary files); read-only
        opening does neither and sees the last complete trial all the same.

        Args:
            directory: the session directory.
            writable: take the write lock (needed by :meth:`begin_trial` and
                :meth:`rollback`).

        Returns:
            The store, at its last complete trial.

        Raises:
            SessionStoreError: not a session directory, an interrupted ``create``, a damaged
                manifest, or a configuration that does not match its checksum.
            SessionLockedError: ``writable`` and another process holds the directory.
        """
        path = Path(directory)
        where = str(path)
        if not path.is_dir() or not ((path / MANIFEST).exists() or (path / CONFIG).exists()):
            raise SessionStoreError(
                f"directory: {where!r} is not a session directory (no {MANIFEST})", where
            )
        store = cls(path, DirectoryLock(path, "session directory") if writable else None)
        try:
            if not (path / MANIFEST).is_file():
                raise SessionStoreError(
                    f"directory: {where!r} holds an incomplete session (its creation was "
                    "interrupted before the manifest was written); create it again",
                    where,
                )
            store._load()
            if writable:
                store._clean()
        except BaseException:
            store.close()
            raise
        return store

    @staticmethod
    def _own(name: str) -> bool:
        """Whether ``name`` is an entry the store itself writes."""
        return name in (LOCK_NAME, CONFIG, MANIFEST) or is_trial_dir(name) or is_leftover(name)

    def _load(self) -> None:
        self._manifest, self._config = load_manifest(self.directory)

    def _clean(self) -> None:
        kept = {t["dir"] for t in self._manifest["trials"]}
        for entry in self.directory.iterdir():
            name = entry.name
            if is_leftover(name) or (is_trial_dir(name) and name not in kept):
                remove_entry(entry, self.directory)
        fsync_directory(self.directory)

    def close(self) -> None:
        """Release the lock (if held). The object can still be read afterwards."""
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def __enter__(self) -> SessionStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- reading ---------------------------------------------------------------------------

    @property
    def writable(self) -> bool:
        """Whether this object holds the write lock."""
        return self._lock is not None and self._lock.held

    @property
    def config(self) -> dict[str, Any]:
        """The configuration (a fresh copy)."""
        return json.loads(json.dumps(self._config))

    @property
    def last(self) -> int:
        """The index of the last complete trial (0: only the initial state)."""
        return len(self._manifest["trials"]) - 1

    @property
    def trials(self) -> tuple[TrialRecord, ...]:
        """Every complete trial, 0 to :attr:`last`."""
        return tuple(self.trial(k) for k in range(self.last + 1))

    def trial(self, index: int) -> TrialRecord:
        """Complete trial ``index`` (0 to :attr:`last`)."""
        self._check_index(index)
        entry = self._manifest["trials"][index]
        return TrialRecord(
            index,
            self.directory / entry["dir"],
            dict(entry["files"]),
            json.loads(json.dumps(entry["meta"])),
        )

    def read_bytes(self, index: int, name: str) -> bytes:
        """The content of file ``name`` of trial ``index``, checked against its checksum.

        Raises:
            SessionStoreError: the file is missing or does not match its checksum.
        """
        record = self.trial(index)
        path = record.file(name)
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise SessionStoreError(f"{path}: cannot read: {exc}", str(self.directory)) from None
        if hashlib.sha256(data).hexdigest() != record.files[name]:
            raise SessionStoreError(f"{path}: does not match its checksum", str(self.directory))
        return data

    def verify(self) -> None:
        """Check every file of every complete trial against its checksum.

        Raises:
            SessionStoreError: naming the first file missing or changed.
        """
        for record in self.trials:
            for name in record.files:
                self.read_bytes(record.index, name)

    def _check_index(self, index: int) -> None:
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index <= self.last:
            raise InputError(
                f"index: expected a trial number from 0 to {self.last}, got {index!r}", "index"
            )

    # -- writing ---------------------------------------------------------------------------

    def _require_writable(self, busy: str = "") -> None:
        where = str(self.directory)
        if not self.writable:
            raise SessionStoreError(
                f"{where}: opened read-only (or closed); open it with writable=True", where
            )
        if busy and self._busy:
            raise SessionStoreError(f"{where}: a trial is being written; {busy}", where)

    @contextlib.contextmanager
    def begin_trial(self, meta: Mapping[str, Any] | None = None) -> Iterator[TrialWriter]:
        """Write the next trial: files go into the writer's :attr:`~TrialWriter.path`, and
        the trial is committed when the ``with`` block ends without an exception (if it raises,
        nothing is committed and the staged files are removed)::

            with store.begin_trial() as trial:
                write_trial(trial.file("measured.csv"), measured)
                trial.meta["rms"] = 0.01
            trial.record  # the committed TrialRecord

        Args:
            meta: initial JSON-able meta of the trial (the writer's ``meta`` can add to it).

        Yields:
            A :class:`TrialWriter` for trial :attr:`last` + 1.

        Raises:
            SessionStoreError: the store is not open for writing.
            InputError: a staged entry that is not a plain file, or meta that is not JSON.
        """
        self._require_writable("begin_trial blocks do not nest")
        self._busy = True
        try:
            with self._stage(self.last + 1, meta) as writer:
                yield writer
        finally:
            self._busy = False

    def commit_trial(
        self, files: Mapping[str, bytes], meta: Mapping[str, Any] | None = None
    ) -> TrialRecord:
        """Write and commit the next trial from file contents (see :meth:`begin_trial`).

        Args:
            files: file name -> content.
            meta: JSON-able meta of the trial.

        Returns:
            The committed trial.
        """
        with self.begin_trial(meta) as writer:
            for name, data in files.items():
                writer.write_bytes(name, data)
        assert writer.record is not None
        return writer.record

    @contextlib.contextmanager
    def _stage(self, index: int, meta: Mapping[str, Any] | None) -> Iterator[TrialWriter]:
        staging = self.directory / f".staging-{index:04d}-{secrets.token_hex(6)}"
        staging.mkdir()
        target = self.directory / trial_dirname(index)
        try:
            writer = TrialWriter(index, staging, meta)
            yield writer
            meta_json = json.loads(to_json("meta", writer.meta))
            files = seal(staging)
            if target.exists():  # left by an interrupted commit: never listed in the manifest
                remove_entry(target, self.directory)
            os.rename(staging, target)
            fsync_directory(self.directory)
            entry = {"index": index, "dir": target.name, "files": files, "meta": meta_json}
            manifest = dict(self._manifest, trials=[*self._manifest["trials"], entry])
            self._write_manifest(manifest)  # the commit point
        except BaseException:
            for leftover in (staging, target):
                if leftover.exists() and leftover.name not in self._committed_dirs():
                    with contextlib.suppress(OSError):
                        remove_entry(leftover, self.directory)
            raise
        writer.record = self.trial(index)

    def _committed_dirs(self) -> set[str]:
        return {t["dir"] for t in self._manifest["trials"]}

    def _write_manifest(self, manifest: dict[str, Any]) -> None:
        atomic_write_bytes(self.directory / MANIFEST, to_json("manifest", manifest))
        fsync_directory(self.directory)
        self._manifest = manifest

    def rollback(self, index: int) -> None:
        """Drop every trial after ``index``: the store is then at trial ``index``.

        The shorter manifest is committed first; the dropped directories are deleted after
        (a kill in between leaves them for the next writable :meth:`open` to remove).

        Args:
            index: the trial to go back to, 0 to :attr:`last`.

        Raises:
            SessionStoreError: the store is not open for writing.
            InputError: ``index`` out of range.
        """
        self._require_writable("cannot roll back now")
        self._check_index(index)
        if index == self.last:
            return
        dropped = [t["dir"] for t in self._manifest["trials"][index + 1 :]]
        self._write_manifest(dict(self._manifest, trials=self._manifest["trials"][: index + 1]))
        for name in dropped:
            remove_entry(self.directory / name, self.directory)
        fsync_directory(self.directory)
