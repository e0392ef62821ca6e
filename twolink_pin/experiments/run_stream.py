"""Many runs through one executor, a window at a time, as they finish: :func:`stream_runs`, the
loop :func:`~twolink_pin.experiments.sweeps.sweep` and
:func:`~twolink_pin.experiments.robustness.robustness` share.

- At most :func:`window` tasks are in flight (the executor's ``window`` if it has one, else two
  per worker of a process pool), so a sweep of any size holds a bounded number of futures.
- An executor that batches (:class:`BatchingExecutor`, e.g. a Dask cluster's
  :class:`~twolink_pin.experiments.dask_executor.DaskExecutor`) is asked, before each task, how
  many of the runs left should travel in it (:meth:`BatchingExecutor.batch_size`), and gives one
  future per run (:meth:`BatchingExecutor.submit_batch`): every run still settles on its own,
  with its result or its own exception. Any other executor gets one ``submit`` per run.
- A run whose arguments cannot be built, or whose submission fails (a broken pool), comes out
  as a future holding that exception, like a run that raised; only
  :class:`~twolink_pin.exceptions.ExecutorLost` (nothing more can run) propagates.
- While it waits for runs to finish, the loop asks an executor that can tell
  (``raise_if_lost()``, e.g. a cluster's, which raises ``ExecutorLost`` once its scheduler is
  gone) every :data:`POLL_S`: a future its executor can no longer settle never stalls the loop.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from typing import Any, Protocol, TypeVar, runtime_checkable

from twolink_pin.exceptions import ExecutorLost

__all__ = ["POLL_S", "BatchingExecutor", "stream_runs", "window"]

T = TypeVar("T")
#: how often the loop of :func:`stream_runs` asks its executor whether it is lost [s]
POLL_S = 1.0


@runtime_checkable
class BatchingExecutor(Protocol):
    """An executor that runs several calls of one function per task."""

    def batch_size(self, remaining: int) -> int:
        """Runs the next task should carry, of the ``remaining`` not submitted yet (>= 1)."""

    def submit_batch(
        self, fn: Callable[..., Any], calls: Sequence[tuple[Any, ...]]
    ) -> list[Future[Any]]:
        """One task running ``fn(*args)`` for every ``args`` of ``calls``: one future per call,
        each settling with that call's result or its own exception."""


def window(pool: Executor) -> int:
    """Tasks in flight at a time: the executor's ``window`` if it has one (a cluster's), else
    two per worker of a process pool, else 64."""
    size = getattr(pool, "window", None)
    if isinstance(size, int) and size > 0:
        return size
    workers = getattr(pool, "_max_workers", None)
    return 2 * workers if isinstance(workers, int) and workers > 0 else 64


def _failed(exc: Exception) -> Future[Any]:
    future: Future[Any] = Future()
    future.set_exception(exc)
    return future


def stream_runs(
    pool: Executor,
    fn: Callable[..., Any],
    tags: Sequence[T],
    args_of: Callable[[T], tuple[Any, ...]],
) -> Iterator[tuple[T, Future[Any]]]:
    """``(tag, settled future)`` of ``fn(*args_of(tag))`` for every tag, as the runs finish.

    Args:
        pool: any executor; a :class:`BatchingExecutor` gets several runs per task.
        fn: the run (picklable by reference for a process pool or a cluster).
        tags: what identifies each run (yielded back with its future).
        args_of: the run's arguments from its tag, built when it is submitted.

    Raises:
        ExecutorLost: the executor can run nothing more (from a submission, a run, or its
            ``raise_if_lost()`` while the loop waits).
    """
    lost: Callable[[], None] | None = getattr(pool, "raise_if_lost", None)
    batcher = pool if isinstance(pool, BatchingExecutor) else None
    pending: dict[Future[Any], tuple[T, int]] = {}  # a run's future: its tag, its task
    unsettled: dict[int, int] = {}  # runs of each task in flight not settled yet
    ready: list[tuple[T, Future[Any]]] = []  # runs that failed before they were submitted
    start = 0

    def fill() -> None:
        nonlocal start
        while start < len(tags) and len(unsettled) < window(pool):
            size = 1 if batcher is None else max(1, int(batcher.batch_size(len(tags) - start)))
            chunk, start = tags[start : start + size], start + size
            kept: list[T] = []
            calls: list[tuple[Any, ...]] = []
            for tag in chunk:
                try:
                    calls.append(args_of(tag))
                except ExecutorLost:
                    raise
                except Exception as exc:  # e.g. an edit the arm refuses: a failed run
                    ready.append((tag, _failed(exc)))
                    continue
                kept.append(tag)
            if not calls:
                continue
            try:
                if batcher is None:
                    futures = [pool.submit(fn, *calls[0])]
                else:
                    futures = batcher.submit_batch(fn, calls)
            except ExecutorLost:
                raise
            except Exception as exc:  # e.g. a broken pool: report the runs, go on
                ready.extend((tag, _failed(exc)) for tag in kept)
                continue
            task = start
            unsettled[task] = len(futures)
            for tag, future in zip(kept, futures, strict=True):
                pending[future] = (tag, task)

    fill()
    while pending or ready:
        while ready:
            yield ready.pop(0)
        if not pending:
            fill()
            continue
        finished, _ = wait(list(pending), timeout=POLL_S, return_when=FIRST_COMPLETED)
        if not finished and lost is not None:
            lost()
        for future in finished:
            tag, task = pending.pop(future)
            unsettled[task] -= 1
            if not unsettled[task]:
                del unsettled[task]
            yield tag, future
        fill()
