"""A bound on how long a test may block: a FIFO or a device read by mistake would hang it."""

from __future__ import annotations

import contextlib
import signal
import time
from collections.abc import Iterator


@contextlib.contextmanager
def alarm(seconds: int) -> Iterator[None]:
    """Raise ``TimeoutError`` in the block if it runs for more than ``seconds`` [s] (SIGALRM).

    The real-time timer it borrows is given back afterwards with what was left of it
    (pytest-timeout's bound on the whole test uses the same timer)."""

    def fail(*_: object) -> None:
        raise TimeoutError(f"blocked for {seconds} s")

    old = signal.signal(signal.SIGALRM, fail)
    start = time.monotonic()
    left, interval = signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        if left > 0:
            signal.setitimer(
                signal.ITIMER_REAL, max(left - (time.monotonic() - start), 1e-3), interval
            )
