"""A crash-safe directory of trials: :class:`SessionStore`.

Layout (docs/sessions.md has the details)::

    DIR/
      .lock            the write lock (fcntl.flock; holds the holder's process id)
      .verified        the hashes already checked (see _verify), a cache
      config.json      the configuration, written once by create()
      manifest.json    the journal: the config's checksum and, per complete trial, its
                       directory, its files' SHA-256 and a small JSON "meta"
      trial_0000/      the initial state (files given to create())
      trial_0001/ ...  one directory per committed trial, with its own record .trial.json

**Commit.** A trial's files are written into a hidden staging directory, each fsynced with the
directory, which is then renamed to ``trial_<k>``; the trial exists only once
``manifest.json`` is replaced (atomically, fsynced) by one that lists it. A process killed at
any instant therefore leaves the store at the last complete trial: what it left half-done is
ignored by readers and removed by the next :meth:`SessionStore.open` for writing, except a
renamed trial directory the manifest does not list yet, which holds a complete trial and is
moved into ``.uncommitted/`` instead (never deleted; :attr:`SessionStore.moved_aside`). Committed
files are never rewritten; :meth:`SessionStore.rollback` commits a shorter manifest first and
only then deletes the dropped directories. Committed files are read without following links
and checked against their checksums; opening for writing checks the whole history
(:meth:`SessionStore.check`), and a lost manifest is rebuilt by :meth:`SessionStore.recover`.

**Lock.** Opening for writing takes an exclusive non-blocking lock; a second writer gets a
:class:`~twolink_pin.exceptions.SessionLockedError` naming the directory and the holder's
process id. Opening read-only (``writable=False``) takes no lock and changes nothing.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import warnings
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from twolink_pin._io import atomic_write_bytes, fsync_directory
from twolink_pin.exceptions import InputError, SessionStoreError, UncommittedTrialWarning
from twolink_pin.session._lock import LOCK_NAME, DirectoryLock
from twolink_pin.session._recover import (
    leftovers,
    missing_manifest,
    recover_trials,
    recoverable,
    refuse_to_create,
)
from twolink_pin.session._store_files import (
    ASIDE,
    CONFIG,
    MANIFEST,
    TrialRecord,
    TrialWriter,
    is_leftover,
    is_trial_dir,
    load_manifest,
    new_manifest,
    remove_entry,
    seal,
    set_aside,
    to_json,
    trial_dirname,
)
from twolink_pin.session._verified_reads import VerifiedReads
from twolink_pin.session._verify import VERIFIED, write_trial_record

__all__ = ["SessionStore", "TrialRecord", "TrialWriter"]


class SessionStore(VerifiedReads):
    """A session directory: configuration, trials, manifest and lock (see the module doc).

    Create one with :meth:`create` or :meth:`open`, not the constructor. Use it as a context
    manager (or call :meth:`close`) to release the lock.

    Attributes:
        directory: the session directory.
        writable: whether this object holds the write lock.
        moved_aside: one line per unlisted trial directory that opening (or a commit) moved
            into ``.uncommitted/`` instead of deleting it (also issued as an
            :class:`~twolink_pin.exceptions.UncommittedTrialWarning`).
    """

    def __init__(self, directory: Path, lock: DirectoryLock | None) -> None:
        self.directory = directory
        self._lock = lock
        self._manifest: dict[str, Any] = {}
        self._config: dict[str, Any] = {}
        self._busy = False
        self.moved_aside: list[str] = []  # the notices of trial directories set aside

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

        A directory left by a killed ``create`` (no manifest, no measured trial) counts as empty.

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
        refuse_to_create(path)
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
            store._manifest = new_manifest(config_bytes, [])
            with store._stage(0, initial_meta) as writer:
                for name, data in (initial_files or {}).items():
                    writer.write_bytes(name, data)
        except BaseException:
            store.close()
            raise
        return store

    @classmethod
    def open(
        cls, directory: str | os.PathLike[str], *, writable: bool = True, check: bool = True
    ) -> SessionStore:
        """Open an existing store.

        Opening for writing takes the lock and removes what an interrupted write left (staging
        directories, temporary files); the trial directory after the last listed one (an
        interrupted commit's, or one a shortened manifest lost) is moved, unchanged, into
        ``.uncommitted/`` (:attr:`moved_aside`), never deleted. Read-only opening does neither
        and sees the last complete trial all the same.

        Args:
            directory: the session directory.
            writable: take the write lock (needed by :meth:`begin_trial` and
                :meth:`rollback`).
            check: when ``writable``, refuse a session whose history does not verify
                (:meth:`check`); ``False`` lets :meth:`rollback` drop the damaged trials.

        Returns:
            The store, at its last complete trial.

        Raises:
            SessionStoreError: not a session directory, an interrupted ``create``, a damaged
                manifest, a configuration that does not match its checksum, or (``writable``
                and ``check``) a committed file missing, replaced or changed.
            SessionLockedError: ``writable`` and another process holds the directory.
        """
        path = Path(directory)
        where = str(path)
        entries = (path / MANIFEST, path / CONFIG)
        if not path.is_dir() or not any(os.path.lexists(p) for p in entries):
            raise SessionStoreError(
                f"directory: {where!r} is not a session directory (no {MANIFEST})", where
            )
        store = cls(path, DirectoryLock(path, "session directory") if writable else None)
        try:
            if not os.path.lexists(path / MANIFEST):
                raise SessionStoreError(missing_manifest(path), where)
            store._load()
            if writable:
                store._clean()
                if check:
                    store.check()
        except BaseException:
            store.close()
            raise
        return store

    @classmethod
    def recover(cls, directory: str | os.PathLike[str]) -> SessionStore:
        """Rebuild a lost or damaged manifest from the trials' own records (``.trial.json``)
        and open the store for writing (``twolink-ilc session recover DIR``).

        Raises:
            SessionStoreError: the manifest is fine (nothing to recover), ``config.json`` is
                unreadable, or a trial cannot be recovered (named, with why and what to do).
            SessionLockedError: another process holds the directory.
        """
        path = Path(directory)
        config_bytes = recoverable(path)
        store = cls(path, DirectoryLock(path, "session directory"))
        try:
            trials = recover_trials(path, config_bytes)
            store._write_manifest(new_manifest(config_bytes, trials))
            store._load()
            store._clean()
            store.check()
        except BaseException:
            store.close()
            raise
        return store

    @staticmethod
    def _own(name: str) -> bool:
        """Whether ``name`` is an entry the store itself writes."""
        own = (LOCK_NAME, CONFIG, MANIFEST, VERIFIED, ASIDE)
        return name in own or is_trial_dir(name) or is_leftover(name)

    def _load(self) -> None:
        self._manifest, self._config = load_manifest(self.directory)

    def _clean(self) -> None:
        found, aside = leftovers(self.directory, self._manifest)
        for entry in found:
            remove_entry(entry, self.directory)
        for entry in aside:
            self._set_aside(entry)
        fsync_directory(self.directory)

    def _set_aside(self, path: Path) -> None:
        notice = set_aside(path, self.directory)
        self.moved_aside.append(notice)
        warnings.warn(notice, UncommittedTrialWarning, stacklevel=4)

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
            entry = {"index": index, "dir": target.name, "files": files, "meta": meta_json}
            write_trial_record(staging, entry, self._manifest["config_sha256"])
            if os.path.lexists(target):  # not listed in the manifest: kept, moved aside
                self._set_aside(target)
            os.rename(staging, target)
            fsync_directory(self.directory)
            manifest = dict(self._manifest, trials=[*self._manifest["trials"], entry])
            manifest.pop("dropped", None)  # what a rollback dropped is gone (see _clean)
            self._write_manifest(manifest)  # the commit point
        except BaseException:
            committed = {t["dir"] for t in self._manifest["trials"]}
            with contextlib.suppress(OSError):
                if staging.exists():  # never renamed into place: never a trial
                    remove_entry(staging, self.directory)
                if target.is_dir() and target.name not in committed:  # complete: kept aside
                    self._set_aside(target)
            raise
        writer.record = self.trial(index)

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
        kept = self._manifest["trials"][: index + 1]
        self._write_manifest(dict(self._manifest, trials=kept, dropped=dropped))
        for name in dropped:
            remove_entry(self.directory / name, self.directory)
        fsync_directory(self.directory)
