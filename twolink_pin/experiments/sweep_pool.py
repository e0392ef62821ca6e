"""The sweep's process pool, whose workers exit when the process that made it dies.

:func:`process_pool` makes one; :func:`default_executor` is the pool a sweep uses when given
no executor (forked where that is safe, see there).

A :class:`~concurrent.futures.ProcessPoolExecutor` worker waits on its task queue, whose pipe
the other workers hold open too, so a parent killed with ``SIGKILL`` leaves them behind,
computing and waiting forever. Each worker of :func:`process_pool` runs :func:`die_with_parent`
first:

- on Linux it asks the kernel for ``SIGKILL`` when its parent dies (``prctl(PR_SET_PDEATHSIG)``
  through :mod:`ctypes`), which stops it even inside a long compiled call; the parent is the
  thread that started the worker, so make the pool in a thread that outlives it (the sweep
  does);
- everywhere it also starts a watchdog thread that waits on the parent's process (a pidfd on
  Linux, else polling every :data:`POLL_S` seconds) and ends the worker with ``os._exit`` when
  it is gone: that covers workers that are not the parent's children (``forkserver``).

The same check runs right after ``prctl``: a parent that died before the worker was set up is
caught too.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from multiprocessing.context import BaseContext
from typing import Any

__all__ = [
    "MAIN_GUARD_HINT",
    "POLL_S",
    "bootstrap_failure",
    "check_not_bootstrapping",
    "default_executor",
    "die_with_parent",
    "process_pool",
]

#: watchdog polling period where no pidfd is available [s]
POLL_S = 0.5
#: ``PR_SET_PDEATHSIG`` of ``<linux/prctl.h>``
_PR_SET_PDEATHSIG = 1


def _set_pdeathsig() -> bool:
    """Ask Linux to send this process ``SIGKILL`` when its parent dies; whether it worked."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return int(libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)) == 0
    except (OSError, AttributeError):  # pragma: no cover - no prctl in this libc
        return False


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - exists, another user's
        return True
    return True


def _watch(pid: int) -> None:
    """Block until process ``pid`` has ended, then end this process."""
    fd = None
    with contextlib.suppress(AttributeError, OSError):
        fd = os.pidfd_open(pid)
    if fd is not None:
        import select

        poller = select.poll()
        poller.register(fd, select.POLLIN)
        while not poller.poll():  # pragma: no branch - poll() without timeout blocks
            pass
    else:  # pragma: no cover - pidfd exists on Linux >= 5.3
        stop = threading.Event()
        while _alive(pid) and not stop.wait(POLL_S):
            pass
    os._exit(1)


def die_with_parent(parent: int) -> None:
    """Worker initializer: end this process when process ``parent`` dies (module docstring).

    Args:
        parent: pid of the process whose death ends this one (the sweep's).
    """
    if os.getppid() == parent:
        _set_pdeathsig()
    if os.getppid() != parent and not _alive(parent):
        os._exit(1)  # the parent died before the worker was set up
    threading.Thread(target=_watch, args=(parent,), name="die-with-parent", daemon=True).start()


def process_pool(workers: int, context: BaseContext | None = None) -> ProcessPoolExecutor:
    """A :class:`~concurrent.futures.ProcessPoolExecutor` of ``workers`` processes that end
    when this process does, however it ends (``SIGKILL`` included).

    Args:
        workers: processes, >= 1.
        context: the multiprocessing context (default the platform's).
    """
    return ProcessPoolExecutor(
        workers, mp_context=context, initializer=die_with_parent, initargs=(os.getpid(),)
    )


#: what a script must do when the default pool cannot fork (see :func:`default_executor`)
MAIN_GUARD_HINT = (
    "sweep: the default process pool starts its workers by re-importing the main script, so a "
    'script that calls sweep() must do it under `if __name__ == "__main__":` (or pass '
    "executor=..., e.g. a ThreadPoolExecutor or a Dask client.get_executor())"
)


def _fork_is_safe() -> bool:
    """Whether the default pool may ``fork``: on Linux, with no other thread running (forking a
    multi-threaded process can deadlock the children; macOS has no safe ``fork``)."""
    import multiprocessing

    return (
        sys.platform.startswith("linux")
        and "fork" in multiprocessing.get_all_start_methods()
        and threading.active_count() == 1
    )


def default_executor() -> Executor:
    """A process pool over the local cores whose workers exit if this process dies
    (:func:`~twolink_pin.experiments.sweep_pool.process_pool`).

    On Linux, when this process runs no other thread, the workers are forked (and started at
    once, before any progress-bar thread): they inherit the loaded modules and the compiled
    kernels, and a plain script without a ``__main__`` guard works. Otherwise the workers start
    by ``forkserver`` (or ``spawn``), which re-imports the main script in each: without a guard
    the script's body would run again there, and :func:`~twolink_pin.experiments.sweeps.sweep`
    raises a clear error instead.
    """
    import multiprocessing

    workers = os.cpu_count() or 1
    if _fork_is_safe():
        pool = process_pool(workers, multiprocessing.get_context("fork"))
        pool.submit(os.getpid).result()  # with fork, every worker starts on the first task
        return pool
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    return process_pool(workers, context)


def check_not_bootstrapping() -> None:
    """Raise if this process is a pool worker still importing the main script (no guard)."""
    import multiprocessing

    if getattr(multiprocessing.current_process(), "_inheriting", False):
        raise RuntimeError(MAIN_GUARD_HINT + " (called again while a worker imports the script)")


def bootstrap_failure(outcomes: Sequence[Any]) -> bool:
    """Whether every run failed because the pool's workers could not start."""
    markers = ("bootstrapping phase", "BrokenProcessPool", "terminated abruptly")
    return bool(outcomes) and all(
        o.status == "failed" and any(m in (o.error or "") for m in markers) for o in outcomes
    )
