"""The reading half of :class:`~twolink_pin.session.store.SessionStore`: committed files read
without following links and checked against their checksums, the history checked cheaply on
open (:meth:`VerifiedReads.check`) or fully (:meth:`VerifiedReads.verify`); see
:mod:`twolink_pin.session._verify` for how.
"""

from __future__ import annotations

import contextlib
import hashlib
from pathlib import Path
from typing import Any

from twolink_pin._io import atomic_write_bytes
from twolink_pin.exceptions import SessionStoreError
from twolink_pin.session._safe_files import MAX_FILE_BYTES, UnsafeFile, open_directory, read_regular
from twolink_pin.session._store_files import TrialRecord, to_json
from twolink_pin.session._verify import (
    VERIFIED,
    Damage,
    damage_message,
    find_damage,
    load_cache,
)

__all__ = ["VerifiedReads"]


class VerifiedReads:
    """Checked reads of a store's committed trials (mixed into ``SessionStore``)."""

    directory: Path
    _manifest: dict[str, Any]

    @property
    def last(self) -> int:
        """The index of the last complete trial (0: only the initial state)."""
        return len(self._manifest["trials"]) - 1

    @property
    def writable(self) -> bool:  # pragma: no cover - SessionStore defines it
        raise NotImplementedError

    def trial(self, index: int) -> TrialRecord:  # pragma: no cover - SessionStore defines it
        raise NotImplementedError

    def read_bytes(self, index: int, name: str) -> bytes:
        """The content of file ``name`` of trial ``index``, checked against its checksum (read
        without following links: it must be a regular file inside its trial directory).

        Raises:
            SessionStoreError: the file is missing, not a regular file, or does not match its
                checksum.
        """
        record = self.trial(index)
        record.file(name)  # a name the trial has
        try:
            with open_directory(record.path) as dir_fd:
                data, _ = read_regular(name, dir_fd=dir_fd, limit=MAX_FILE_BYTES)
        except UnsafeFile as exc:
            damage = Damage(index, name if "directory" not in exc.reason else None, exc.reason)
            raise SessionStoreError(damage_message(self.directory, damage, self.last)) from None
        if hashlib.sha256(data).hexdigest() != record.files[name]:
            reason = "does not match its checksum (it changed after it was committed)"
            message = damage_message(self.directory, Damage(index, name, reason), self.last)
            raise SessionStoreError(message, str(self.directory))
        return data

    def damage(self, *, full: bool = True, upto: int | None = None) -> list[Damage]:
        """Every damaged committed file of trials 0 to ``upto`` (default :attr:`last`).

        Args:
            full: read and hash every file; ``False`` trusts the hashes already checked of
                files whose ``stat`` has not changed (see :mod:`~twolink_pin.session._verify`).
            upto: the last trial to check.
        """
        trials = self._manifest["trials"][: (self.last if upto is None else upto) + 1]
        records = bool(self._manifest.get("trial_records"))
        return find_damage(self.directory, trials, {}, full=full, first_only=False, records=records)

    def verify(self) -> None:
        """Check every file of every complete trial against its checksum (reads everything).

        Raises:
            SessionStoreError: naming the first file missing, replaced or changed.
        """
        found = self.damage(full=True)
        if found:
            message = damage_message(self.directory, found[0], self.last)
            raise SessionStoreError(message, str(self.directory))

    def check(self, upto: int | None = None) -> None:
        """Check trials 0 to ``upto`` (default :attr:`last`) cheaply: a ``stat`` per file, and
        the hash of every file not checked before or changed since (what was hashed is kept in
        ``.verified`` when the store is writable).

        Raises:
            SessionStoreError: naming the first file missing, replaced or changed, and how to
                recover.
        """
        trials = self._manifest["trials"][: (self.last if upto is None else upto) + 1]
        cache = load_cache(self.directory)
        before = dict(cache)
        records = bool(self._manifest.get("trial_records"))
        found = find_damage(self.directory, trials, cache, records=records)
        if self.writable and cache != before:
            with contextlib.suppress(OSError):  # a cache: without it the next open hashes more
                atomic_write_bytes(self.directory / VERIFIED, to_json("cache", {"files": cache}))
        if found:
            message = damage_message(self.directory, found[0], self.last)
            raise SessionStoreError(message, str(self.directory))
