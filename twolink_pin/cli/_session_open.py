"""Opening a session for a ``session`` command: :func:`open_session`."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

from twolink_pin.cli._common import report
from twolink_pin.exceptions import UncommittedTrialWarning

__all__ = ["open_session"]


def open_session(directory: Path, *, writable: bool, check: bool = True) -> Any:
    """:meth:`LearningSession.open <twolink_pin.LearningSession.open>`, with each trial
    directory it moved aside (:attr:`SessionStore.moved_aside
    <twolink_pin.session.store.SessionStore.moved_aside>`) said in one line on stderr
    (``twolink-ilc session: note: ...``) instead of as a warning."""
    from twolink_pin.session.learning_session import LearningSession

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UncommittedTrialWarning)
        session = LearningSession.open(directory, writable=writable, check=check)
    for notice in session.store.moved_aside:
        report("session", f"note: {notice}")
    return session
