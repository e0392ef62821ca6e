"""Sweeps on a Dask cluster: :class:`DaskExecutor`, a :class:`concurrent.futures.Executor` over a
``distributed`` client, and :func:`dask_executor`, the one the CLI's ``--dask ADDRESS`` opens.

Imported only when a cluster is asked for: ``distributed`` is the optional extra
``twolink-ilc[dask]`` (:func:`dask_executor` says so when it is missing).

- Every call is a task of its own (``pure=False`` and a unique key: Dask would otherwise merge
  identical calls into one task).
- A task carries its arguments as plain values: an :class:`~twolink_pin.experiments.setup.ILCSetup`
  names its robot, so a worker finds an example-robot-data arm by name; a URDF or reference file
  given by path travels with the task (its bytes, :func:`shipped_files`) and is written once
  per content into the worker's temporary directory when the path does not hold the same file
  there (:func:`call_with_files`).
- A sweep keeps :attr:`DaskExecutor.window` tasks in flight, a few per worker thread, and
  short runs travel several per task (:meth:`DaskExecutor.submit_batch`,
  :meth:`DaskExecutor.batch_size`): about :data:`BATCH_TARGET_S` of work each (CPU time,
  measured from the runs so far), and never so many that fewer than :data:`TAIL_TASKS` tasks
  per worker thread remain (the last runs spread over every worker). Each run of a batch
  settles on its own: one that raises is failed alone; a batch whose worker keeps dying is
  split into single runs, so only the culprit is failed.
- A worker that dies costs only its runs: the scheduler gives them to the other workers (it
  gives up on a run after ``distributed.scheduler.allowed-failures`` deaths, 3 by default, which
  the run then reports as failed: :data:`KILLED_HINT`).
- A scheduler that goes away cancels every task: each future then raises
  :class:`~twolink_pin.exceptions.ExecutorLost`, which ends the sweep (the journal keeps the
  finished runs, ``--resume`` runs the others). Should a future be left unsettled all the same,
  the sweep's loop asks :meth:`DaskExecutor.raise_if_lost` while it waits, which raises once
  the client has been disconnected for :data:`LOST_GRACE_S`.
- A task's end is handled on Dask's one callback thread of the process: that handler never
  waits on the client's event loop once the client is no longer connected, and never more than
  :data:`RESULT_POLL_S` at a time (:meth:`DaskExecutor.task_result`). A wait on a client whose
  loop stopped as it closed would hold that thread for ever, and with it the callbacks of every
  later client in the process: a sweep resumed in the same process would never end.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import pickle
import statistics
import tempfile
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, Future
from dataclasses import replace
from pathlib import Path
from typing import Any

from twolink_pin.exceptions import ExecutorLost, InputError

__all__ = [
    "BATCH_TARGET_S",
    "CONNECT_TIMEOUT_S",
    "KILLED_HINT",
    "LOST_GRACE_S",
    "MAX_BATCH",
    "NO_PROFILER",
    "PER_THREAD",
    "RESULT_POLL_S",
    "TAIL_TASKS",
    "THREADS_REFRESH_S",
    "DaskExecutor",
    "call_with_files",
    "dask_executor",
    "run_batch",
    "shipped_files",
]

#: how long :func:`dask_executor` waits for a scheduler to answer [s]
CONNECT_TIMEOUT_S = 10.0
#: tasks in flight per worker thread (:attr:`DaskExecutor.window`)
PER_THREAD = 4
#: the work one task of :meth:`DaskExecutor.submit_batch` should carry [s] (a task costs the
#: scheduler and client ~10 ms of CPU on a loopback cluster: docs/sweeps.md; Dask's docs advise
#: tasks of 100 ms or more)
BATCH_TARGET_S = 0.4
#: the fewest tasks per worker thread the runs not submitted yet are split into
#: (:meth:`DaskExecutor.batch_size`): the sweep's end stays balanced over the workers
TAIL_TASKS = 2
#: the most runs one task carries
MAX_BATCH = 64
#: run times the batch size is worked out from (the median of the last ones)
_TIMES_KEPT = 32
#: how long :attr:`DaskExecutor.threads` trusts its last count of worker threads [s] (asking
#: the scheduler is a round trip: asked before every submission it took a third of a sweep's
#: time on a loopback cluster, docs/sweeps.md)
THREADS_REFRESH_S = 1.0
#: the longest a task's handler waits on the client's event loop at a time for the task's
#: result [s] (:meth:`DaskExecutor.task_result`: asked again while the client is connected)
RESULT_POLL_S = 5.0
#: how long the client may be disconnected, with futures of a sweep still unsettled, before
#: :meth:`DaskExecutor.raise_if_lost` ends the sweep [s] (the client gives up reconnecting
#: after :data:`CONNECT_TIMEOUT_S`; every task is cancelled at the moment of the loss anyway)
LOST_GRACE_S = 5.0
#: the error of a run whose workers kept dying (Dask's ``KilledWorker``)
KILLED_HINT = (
    "the worker running it died {n} times (more than distributed.scheduler.allowed-failures); "
    "the run may crash its worker or exhaust its memory"
)
#: the Dask config of the workers ``local:N`` starts: no statistical profiler (sampling every
#: thread's stack every 10 ms, it slowed runs of the paper arm 1.2-1.7x: docs/sweeps.md)
NO_PROFILER = {"distributed.worker.profile.enabled": False}
_INSTALL = "pip install 'twolink-ilc[dask]'"


def _fields(setup: Any) -> list[str]:
    """The fields of ``setup`` that name a file of this machine by path (a URDF robot, a
    reference file; an example-robot-data name is not a path: a worker finds it by name)."""
    from twolink_pin.experiments.setup import ILCSetup

    if not isinstance(setup, ILCSetup):
        return []
    names = ["reference_file"] if setup.reference_file is not None else []
    # a name or a path; an Arm given directly travels pickled, with its URDF text
    robot = setup.robot
    if isinstance(robot, str) and ("/" in robot or "\\" in robot or Path(robot).is_file()):
        names.append("robot")
    return names


def shipped_files(args: tuple[Any, ...]) -> dict[str, bytes]:
    """``{path: bytes}`` of the local files the set-ups among ``args`` name by path (a URDF
    robot, a reference file): what a task carries so that a worker elsewhere can run it."""
    files: dict[str, bytes] = {}
    for arg in args:
        for name in _fields(arg):
            path = str(getattr(arg, name))
            files[path] = Path(path).read_bytes()
    return files


def _local_copy(path: str, data: bytes) -> str:
    """A path on this machine holding ``data``: ``path`` itself if it does, else a copy under
    the temporary directory, written once per content (atomically: a rename)."""
    digest = hashlib.sha256(data).hexdigest()
    with contextlib.suppress(OSError):
        if hashlib.sha256(Path(path).read_bytes()).hexdigest() == digest:
            return path
    dest = Path(tempfile.gettempdir()) / "twolink-ilc-files" / digest[:32] / Path(path).name
    if not dest.is_file():
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = dest.with_name(f".{dest.name}.{uuid.uuid4().hex}.tmp")
        tmp.write_bytes(data)
        os.replace(tmp, dest)
    return str(dest)


def call_with_files(
    fn: Callable[..., Any], files: Mapping[str, bytes], args: tuple[Any, ...],
    kwargs: Mapping[str, Any],
) -> Any:  # fmt: skip
    """The task a worker runs: ``fn(*args, **kwargs)`` with the set-ups' file paths pointing at
    local copies of ``files`` (:func:`shipped_files`) where the paths do not hold them."""
    if files:
        local = {path: _local_copy(path, data) for path, data in files.items()}
        args = tuple(_relocated(a, local) for a in args)
    return fn(*args, **kwargs)


def _picklable(exc: Exception) -> Exception:
    """``exc``, or a ``RuntimeError`` holding its ``repr`` if it cannot travel back pickled."""
    try:
        pickle.dumps(exc)
    except Exception:
        return RuntimeError(repr(exc))
    return exc


def run_batch(
    fn: Callable[..., Any], files: Mapping[str, bytes], calls: Sequence[tuple[Any, ...]]
) -> list[tuple[bool, Any, float]]:
    """The task of :meth:`DaskExecutor.submit_batch`: ``(ok, result or exception, CPU
    seconds)`` of ``fn(*args)`` for each ``args`` of ``calls``, each run apart (one that raises
    does not stop the others), with the files :func:`call_with_files` relocates.

    The time is the CPU time of the worker's thread (``time.thread_time``): the run's work. Its
    wall time is not, on a loaded machine: there a paper-arm run took ~45 ms of CPU in ~280 ms
    of wall time, waiting for a core (docs/sweeps.md)."""
    out: list[tuple[bool, Any, float]] = []
    for args in calls:
        start = time.thread_time()
        try:
            value = call_with_files(fn, files, args, {})
        except Exception as exc:  # this run's own error, the next runs go on
            out.append((False, _picklable(exc), time.thread_time() - start))
        else:
            out.append((True, value, time.thread_time() - start))
    return out


def _relocated(arg: Any, local: Mapping[str, str]) -> Any:
    """``arg`` with its file fields that ``local`` maps moved to their local copies."""
    from twolink_pin.experiments.setup import ILCSetup

    if not isinstance(arg, ILCSetup):
        return arg
    robot, reference = arg.robot, arg.reference_file
    if isinstance(robot, str) and robot in local:
        arg = replace(arg, robot=local[robot])
    if reference is not None and reference in local:
        arg = replace(arg, reference_file=local[reference])
    return arg


class DaskExecutor(Executor):
    """A :class:`concurrent.futures.Executor` running each call as its own task of a
    ``distributed.Client`` (module docstring: keys, files, faults).

    Args:
        client: a connected ``distributed.Client``; not closed by :meth:`shutdown`.

    Attributes:
        address: the scheduler's address.
    """

    def __init__(self, client: Any) -> None:
        self._client = client
        self.address = str(client.scheduler.address)
        self._pending: set[Any] = set()
        self._threads: tuple[float, int] | None = None  # (when counted, count)
        self._times: deque[float] = deque(maxlen=_TIMES_KEPT)  # the last runs' CPU times [s]
        self._lock = threading.Lock()  # _times: appended on the client's callback thread
        self._lost_since: float | None = None  # when raise_if_lost first saw no connection

    @property
    def connected(self) -> bool:
        """Whether the client is connected to its scheduler (``status == "running"``)."""
        return bool(self._client.status == "running")

    @property
    def threads(self) -> int:
        """Threads of the cluster's workers (at least 1), counted at most every
        :data:`THREADS_REFRESH_S` (a worker that joins mid-sweep is used from then on)."""
        now = time.monotonic()
        last = self._threads
        stale = last is None or now - last[0] > THREADS_REFRESH_S
        if last is None or (stale and self.connected):  # never ask a lost one
            workers = self._client.scheduler_info().get("workers", {})
            last = (now, max(1, sum(int(w.get("nthreads", 1)) for w in workers.values())))
            self._threads = last
        return last[1]

    @property
    def window(self) -> int:
        """Tasks a sweep keeps in flight: :data:`PER_THREAD` per worker thread, so a worker
        always has the next task queued while a result travels back (the scheduler holds
        those its workers cannot take yet, and gives them to any worker that frees up)."""
        return PER_THREAD * self.threads

    @property
    def run_time(self) -> float | None:
        """The median CPU time of the last runs of :meth:`submit_batch` inside their workers
        [s] (:func:`run_batch`; ``None`` before the first one finished)."""
        with self._lock:
            times = list(self._times)
        return statistics.median(times) if times else None

    def batch_size(self, remaining: int) -> int:
        """Runs the next task should carry, ``remaining`` runs not submitted yet: about
        :data:`BATCH_TARGET_S` of measured work (:attr:`run_time`; 1 until a run was
        measured, and for runs that long: a UR5's), at most :data:`MAX_BATCH`, and at most
        ``remaining / (TAIL_TASKS * threads)`` so the last tasks are spread over all workers."""
        run = self.run_time
        if run is None:
            return 1
        by_time = int(BATCH_TARGET_S / max(run, 1e-6))
        by_tail = int(remaining) // (TAIL_TASKS * self.threads)
        return max(1, min(by_time, by_tail, MAX_BATCH))

    def submit_batch(
        self, fn: Callable[..., Any], calls: Sequence[tuple[Any, ...]]
    ) -> list[Future[Any]]:
        """Run ``fn(*args)`` for every ``args`` of ``calls`` in one task (:func:`run_batch`):
        one future per call, settling with its result or its own exception when the task
        ends. A killed worker's task is run again by Dask; a task Dask gives up on
        (``KilledWorker``) is submitted again one call per task, so only the call that kills
        its worker is failed (:data:`KILLED_HINT`).

        Raises:
            ExecutorLost: the client is no longer connected to the scheduler.
        """
        if not self.connected:
            raise self._lost()
        calls = [tuple(args) for args in calls]
        files: dict[str, bytes] = {}
        for args in calls:
            files.update(shipped_files(args))
        key = f"{getattr(fn, '__name__', 'task')}-x{len(calls)}-{uuid.uuid4().hex}"
        task = self._client.submit(run_batch, fn, files, calls, key=key, pure=False)
        futures: list[Future[Any]] = []
        for _ in calls:
            future: Future[Any] = Future()
            future.set_running_or_notify_cancel()
            futures.append(future)
        self._pending.add(task)
        task.add_done_callback(lambda t: self._settle_batch(t, fn, calls, futures))
        return futures

    def _settle_batch(self, task: Any, fn: Callable[..., Any], calls: list[tuple[Any, ...]],
                      futures: list[Future[Any]]) -> None:  # fmt: skip
        """Settle each future of a batch as ``task`` ended (on the client's callback thread;
        never raises)."""
        from distributed.scheduler import KilledWorker

        self._pending.discard(task)
        try:
            results = self.task_result(task)
        except BaseException as exc:
            if isinstance(exc, KilledWorker) and len(calls) > 1 and self._split(fn, calls, futures):
                return
            error = self._task_error(exc)
            for future in futures:
                if not future.done():
                    future.set_exception(error)
            return
        with self._lock:
            self._times.extend(seconds for _, _, seconds in results)
        for (ok, value, _), future in zip(results, futures, strict=True):
            if ok:
                future.set_result(value)
            else:
                future.set_exception(value)

    def _split(self, fn: Callable[..., Any], calls: list[tuple[Any, ...]],
               futures: list[Future[Any]]) -> bool:  # fmt: skip
        """Submit each call of a batch Dask gave up on as a task of its own, settling
        ``futures`` as those do; whether that could be done (the scheduler still there)."""
        try:
            for args, future in zip(calls, futures, strict=True):
                single = self.submit_batch(fn, [args])[0]
                single.add_done_callback(functools.partial(_copy, target=future))
        except ExecutorLost:
            return False
        return True

    def task_result(self, task: Any) -> Any:
        """The result of ``task``, a ``distributed.Future`` that has ended, or its exception
        raised; :class:`~twolink_pin.exceptions.ExecutorLost` as soon as the client is no
        longer connected.

        It is called on Dask's callback thread, which serves every client of the process, so it
        never waits on the client's event loop once the client is not connected (a loop that
        stopped as the client closed would never answer), and waits at most
        :data:`RESULT_POLL_S` at a time (a result still on its way, e.g. recomputed after the
        worker holding it died, is asked for again while the client is connected).
        """
        while True:
            if not self.connected:
                raise self._lost()
            try:
                return task.result(timeout=RESULT_POLL_S)
            except TimeoutError:
                if task.status in ("error", "cancelled"):  # the run's own TimeoutError, or
                    raise  # ended meanwhile: _task_error tells which
                # the result is still on its way: ask again, the connection checked first

    def raise_if_lost(self) -> None:
        """Raise :class:`~twolink_pin.exceptions.ExecutorLost` once the client has not been
        connected for :data:`LOST_GRACE_S`: the tasks still in flight will not end.

        A backstop for the loop that waits on this executor's futures
        (:func:`~twolink_pin.experiments.run_stream.stream_runs` asks it while it waits):
        the futures of a lost scheduler's tasks are normally failed with ``ExecutorLost`` as
        the connection goes.
        """
        if self.connected:
            self._lost_since = None
            return
        now = time.monotonic()
        if self._lost_since is None:
            self._lost_since = now
        if now - self._lost_since >= LOST_GRACE_S:
            raise self._lost()

    def _task_error(self, exc: BaseException) -> BaseException:
        """What the futures of a task that ended with ``exc`` (not a run's own error) hold."""
        from distributed.client import FutureCancelledError
        from distributed.scheduler import KilledWorker

        if isinstance(exc, FutureCancelledError):
            lost = exc.reason == "scheduler-connection-lost" or not self.connected
            return self._lost() if lost else exc
        if isinstance(exc, KilledWorker):
            return RuntimeError(KILLED_HINT.format(n=int(exc.args[2]) + 1))
        return self._lost() if self._connection_lost(exc) else exc

    def _lost(self) -> ExecutorLost:
        return ExecutorLost(f"lost the Dask scheduler at {self.address}")

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        """Run ``fn(*args, **kwargs)`` as a new task; its future settles as the task does.

        Raises:
            ExecutorLost: the client is no longer connected to the scheduler.
        """
        if not self.connected:
            raise self._lost()
        key = f"{getattr(fn, '__name__', 'task')}-{uuid.uuid4().hex}"
        task = self._client.submit(
            call_with_files, fn, shipped_files(args), args, kwargs, key=key, pure=False
        )
        done: Future[Any] = Future()
        done.set_running_or_notify_cancel()
        self._pending.add(task)
        task.add_done_callback(lambda t: self._settle(t, done))
        return done

    def _settle(self, task: Any, done: Future[Any]) -> None:
        """Settle ``done`` as ``task`` ended (on the client's callback thread; never raises:
        a future left unsettled would stall the sweep)."""
        self._pending.discard(task)
        try:
            result = self.task_result(task)
        except BaseException as exc:  # the run's own error, as a local pool gives it, or
            if not done.done():  # the connection gone (the run never ended: resume it)
                done.set_exception(self._task_error(exc))
        else:
            done.set_result(result)

    def _connection_lost(self, exc: BaseException) -> bool:
        """Whether ``exc`` of a task says the scheduler went, not the run failed."""
        from distributed.comm.core import CommClosedError

        return isinstance(exc, CommClosedError) or not self.connected

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Cancel the tasks not finished if ``cancel_futures``; the client stays open."""
        if cancel_futures and self._pending and self.connected:
            self._client.cancel(list(self._pending))


def _copy(source: Future[Any], target: Future[Any]) -> None:
    """Settle ``target`` as ``source`` settled."""
    exc = source.exception()
    if exc is not None:
        target.set_exception(exc)
    else:
        target.set_result(source.result())


def _address(spec: str) -> tuple[str | None, int]:
    """``(scheduler address or file, 0)`` or ``(None, workers)`` of a ``--dask`` value."""
    text = spec.strip()
    if text.startswith("local:"):
        count = text.removeprefix("local:")
        if not count.isdigit() or int(count) < 1:
            raise InputError(
                f"--dask: expected local:N with N >= 1 workers, got {spec!r}", "--dask"
            )
        return None, int(count)
    if not text:
        raise InputError("--dask: expected a scheduler address (tcp://HOST:PORT), a "
                         "scheduler file or local:N, got ''", "--dask")  # fmt: skip
    return text, 0


@contextlib.contextmanager
def dask_executor(spec: str, say: Callable[[str], None] = print) -> Iterator[DaskExecutor]:
    """A :class:`DaskExecutor` on the cluster ``spec`` names, closed afterwards.

    Args:
        spec: a scheduler address (``tcp://127.0.0.1:8786``), the path of a scheduler file
            (``dask scheduler --scheduler-file``), or ``local:N``: an in-process cluster of
            ``N`` single-thread worker processes bound to 127.0.0.1, shut down afterwards.
        say: where the cluster's one line (address, workers, dashboard) goes.

    Raises:
        InputError: ``argument="--dask"``: ``distributed`` is not installed (naming the
            extra), a malformed ``local:N``, or no scheduler answered within
            :data:`CONNECT_TIMEOUT_S`.
    """
    try:
        import distributed
    except ImportError:
        raise InputError(
            f"--dask: running on a Dask cluster needs the 'distributed' package: {_INSTALL}",
            "--dask",
        ) from None
    address, workers = _address(spec)
    with contextlib.ExitStack() as stack:
        if address is None:
            import dask

            with dask.config.set(NO_PROFILER):  # its workers copy the config as they start
                local = distributed.LocalCluster(
                    n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                    dashboard_address="127.0.0.1:0",
                )  # fmt: skip
            cluster = stack.enter_context(local)
            target: Any = cluster
        else:
            target = address
        if address is not None and Path(address).is_file():
            # read here: a Client given the file itself waits for ever on one with no address
            target = _scheduler_file_address(address)
        try:
            client = stack.enter_context(
                distributed.Client(target, timeout=f"{CONNECT_TIMEOUT_S}s")
            )
        except (OSError, TimeoutError) as exc:
            raise InputError(
                f"--dask: no Dask scheduler answered at {spec!r} within "
                f"{CONNECT_TIMEOUT_S:g} s ({exc})",
                "--dask",
            ) from None
        executor = DaskExecutor(client)
        link = client.dashboard_link
        if not _has_dashboard():
            link += " (needs bokeh: pip install 'dask[diagnostics]')"
        say(f"dask: scheduler {executor.address}, {executor.threads} worker threads, "
            f"dashboard {link}")  # fmt: skip
        yield executor
        executor.shutdown(cancel_futures=True)


def _scheduler_file_address(path: str) -> str:
    """The scheduler address that the scheduler file ``path`` holds.

    Raises:
        InputError: ``argument="--dask"``: the file is not a scheduler file (JSON with an
            ``address``).
    """
    import json

    try:
        address = json.loads(Path(path).read_text(encoding="utf-8"))["address"]
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as exc:
        raise InputError(
            f"--dask: {path!r} is not a scheduler file (expected the JSON with an 'address' "
            f"that dask scheduler --scheduler-file writes): {exc!r}",
            "--dask",
        ) from None
    if not isinstance(address, str) or not address:
        raise InputError(
            f"--dask: {path!r} is not a scheduler file: its 'address' is {address!r}, expected "
            "a scheduler address such as tcp://127.0.0.1:8786",
            "--dask",
        )
    return address


def _has_dashboard() -> bool:
    """Whether Dask's dashboard can be served here (it needs ``bokeh``)."""
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None
