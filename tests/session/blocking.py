"""A bound on how long a test may block: a FIFO or a device read by mistake would hang it."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator


@contextlib.contextmanager
def alarm(seconds: int) -> Iterator[None]:
    """Raise ``TimeoutError`` in the block if it runs for more than ``seconds`` [s] (SIGALRM)."""

    def fail(*_: object) -> None:
        raise TimeoutError(f"blocked for {seconds} s")

    old = signal.signal(signal.SIGALRM, fail)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
