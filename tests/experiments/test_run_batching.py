"""Short runs travel several per task on a cluster, each still settling on its own: the batch
size rule of :meth:`DaskExecutor.batch_size`, and :class:`DaskExecutor` over a fake client (a
thread pool standing in for the scheduler: no cluster) against a plain pool."""

from __future__ import annotations

import json
import os
import re
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict
from pathlib import Path
from typing import Any

import pytest
from distributed.client import FutureCancelledError
from distributed.scheduler import KilledWorker

from twolink_pin.exceptions import ExecutorLost
from twolink_pin.experiments import dask_executor as de
from twolink_pin.experiments.dask_executor import DaskExecutor, run_batch
from twolink_pin.experiments.robustness import robustness
from twolink_pin.experiments.run_stream import BatchingExecutor, stream_runs
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.experiments.sweeps import sweep


class _Scheduler:
    address = "tcp://127.0.0.1:1"


class FakeClient:
    """What :class:`DaskExecutor` uses of a ``distributed.Client``, over a thread pool of
    ``threads`` "workers"; a task whose calls hold ``"kill"`` ends in ``KilledWorker``, and
    ``lose()`` cancels every later task as a lost scheduler does."""

    def __init__(self, threads: int = 2) -> None:
        self.status = "running"
        self.scheduler = _Scheduler()
        self.threads = threads
        self.pool = ThreadPoolExecutor(threads)
        self.sizes: list[int] = []  # runs per task, in submission order
        self.lost = False

    def scheduler_info(self) -> dict[str, Any]:
        return {"workers": {f"w{k}": {"nthreads": 1} for k in range(self.threads)}}

    def submit(self, fn: Any, *args: Any, key: str, pure: bool) -> Future[Any]:
        assert pure is False and key
        if fn is run_batch:
            self.sizes.append(len(args[2]))
        if self.lost:
            failed: Future[Any] = Future()
            failed.set_exception(FutureCancelledError(key, "scheduler-connection-lost"))
            return failed

        def task() -> Any:
            if fn is run_batch and any(call[:1] == ("kill",) for call in args[2]):
                raise KilledWorker(key, "tcp://127.0.0.1:2", 3)
            return fn(*args)

        return self.pool.submit(task)

    def cancel(self, futures: list[Any]) -> None:
        for future in futures:
            future.cancel()

    def close(self) -> None:
        self.pool.shutdown(wait=True)


@pytest.fixture
def client() -> Any:
    fake = FakeClient()
    yield fake
    fake.close()


def test_the_batch_size_follows_the_measured_run_time_and_the_runs_left(client: Any) -> None:
    ex = DaskExecutor(client)
    assert isinstance(ex, BatchingExecutor)
    assert ex.run_time is None and ex.batch_size(1000) == 1  # nothing measured yet
    ex._times.extend([0.025, 0.020, 0.030])  # the paper arm's runs: ~25 ms
    assert ex.run_time == pytest.approx(0.025)
    assert ex.batch_size(1000) == int(de.BATCH_TARGET_S / 0.025) == 16
    # at least TAIL_TASKS tasks per worker thread for the runs left: 2 x 2 threads
    assert ex.batch_size(40) == 40 // (de.TAIL_TASKS * 2) == 10
    assert ex.batch_size(3) == 1
    ex._times.clear()
    ex._times.extend([1e-4] * 5)
    assert ex.batch_size(10**6) == de.MAX_BATCH
    ex._times.clear()
    ex._times.extend([0.8, 1.2, 1.0])  # a UR5 model-based run: one per task
    assert ex.batch_size(1000) == 1


def test_a_batch_settles_each_run_alone_a_raising_one_failed(client: Any) -> None:
    ex = DaskExecutor(client)

    def inverse(x: float) -> float:
        return 1.0 / x

    futures = ex.submit_batch(inverse, [(2.0,), (0.0,), (4.0,)])
    assert client.sizes == [3]
    assert futures[0].result(timeout=10) == 0.5 and futures[2].result(timeout=10) == 0.25
    with pytest.raises(ZeroDivisionError, match="division by zero"):
        futures[1].result(timeout=10)
    assert ex.run_time is not None  # the three runs were timed


def test_a_batch_dask_gives_up_on_is_split_and_only_the_killer_fails(client: Any) -> None:
    ex = DaskExecutor(client)

    def echo(x: Any) -> Any:
        return x

    futures = ex.submit_batch(echo, [(1,), ("kill",), (3,)])
    assert futures[0].result(timeout=10) == 1 and futures[2].result(timeout=10) == 3
    with pytest.raises(RuntimeError, match=r"the worker running it died 4 times"):
        futures[1].result(timeout=10)
    assert client.sizes == [3, 1, 1, 1]  # the batch, then each run alone


def test_a_lost_scheduler_fails_every_run_of_a_batch_with_executor_lost(client: Any) -> None:
    ex = DaskExecutor(client)
    client.lost = True
    futures = ex.submit_batch(os.getpid, [(), ()])
    for future in futures:
        with pytest.raises(ExecutorLost, match=r"lost the Dask scheduler at tcp://127\.0\.0\.1:1"):
            future.result(timeout=10)
    client.status = "closed"
    with pytest.raises(ExecutorLost, match="lost the Dask scheduler"):
        ex.submit_batch(os.getpid, [()])


def test_stream_runs_never_holds_more_tasks_than_the_window(client: Any) -> None:
    ex = DaskExecutor(client)
    seen = list(stream_runs(ex, abs, list(range(-50, 50)), lambda x: (x,)))
    assert sorted(tag for tag, _ in seen) == list(range(-50, 50))
    assert all(future.result() == abs(tag) for tag, future in seen)
    assert sum(client.sizes) == 100 and client.sizes[0] == 1  # nothing measured yet
    assert max(client.sizes) > 1  # once runs were measured, several per task


def _runs(result: Any) -> list[dict[str, Any]]:
    runs = [asdict(o) for o in result.outcomes]
    for run in runs:
        run.pop("wall_time_s")
    return runs


def test_a_batched_sweep_equals_the_local_one_each_run_journalled(
    client: Any, tmp_path: Path
) -> None:
    setup = ILCSetup(horizon=0.1, dt=4e-3, trials=1, tol=1e-4)
    ranges = {"payload": (-0.3, 0.3)}  # a negative payload: that run raises on its worker
    kwargs: Any = {"laws": ["pd"], "samples": 40, "seed": 5, "progress": False}
    remote = sweep(setup, ranges, executor=DaskExecutor(client), journal=tmp_path / "j", **kwargs)
    with ThreadPoolExecutor(2) as pool:
        local = sweep(setup, ranges, executor=pool, **kwargs)
    assert max(client.sizes) > 1 and sum(client.sizes) == 40
    assert _runs(remote) == _runs(local)
    failed = remote.failures()
    assert 0 < len(failed) < 40
    assert all(re.search(r"payload.*expected a value >= 0", str(o.error)) for o in failed)
    journal = [json.loads(line) for line in (tmp_path / "j").read_text().splitlines()[1:]]
    assert sorted(run["index"] for run in journal) == list(range(40))  # one line per run


def test_a_batched_robustness_study_equals_the_local_one(client: Any) -> None:
    setup = ILCSetup(horizon=0.1, dt=4e-3, trials=1, tol=1e-4)
    kwargs: Any = {"laws": ["pd"], "effects": ["delay", "quantization"], "samples": 6, "seed": 1}
    remote = robustness(setup, executor=DaskExecutor(client), **kwargs)
    with ThreadPoolExecutor(2) as pool:
        local = robustness(setup, executor=pool, **kwargs)
    assert max(client.sizes) > 1 and sum(client.sizes) == len(local.outcomes) == 24
    assert _runs(remote) == _runs(local)
