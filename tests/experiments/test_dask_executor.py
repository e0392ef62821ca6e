"""What a Dask task carries (without a cluster): plain values, files by content; the
``--dask`` option's errors; and, with stand-ins for a client and its futures, that the end of a
task never waits on a disconnected client's event loop and a sweep never stalls on futures
nobody settles."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import cloudpickle
import pytest

import twolink_pin.experiments.dask_executor as dask_executor_module
from twolink_pin.cli import main
from twolink_pin.exceptions import ExecutorLost, InputError
from twolink_pin.experiments import run_stream
from twolink_pin.experiments.dask_executor import (
    RESULT_POLL_S,
    DaskExecutor,
    call_with_files,
    dask_executor,
    shipped_files,
)
from twolink_pin.experiments.run_stream import stream_runs
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.experiments.sweeps import run_one
from twolink_pin.model.example_robots import example_robot_urdf


def _task_bytes(setup: ILCSetup) -> int:
    args = (setup, 3)
    return len(cloudpickle.dumps((call_with_files, run_one, shipped_files(args), args, {})))


def test_a_sweep_task_is_its_setup_as_plain_values() -> None:
    paper = ILCSetup(horizon=0.4, dt=4e-3).with_true({"m1": 1.2, "payload": 0.1})
    ur5 = ILCSetup(robot="ur5_robot", horizon=0.4, dt=4e-3).with_true({"payload@tool0": 1.0})
    assert shipped_files((paper, 3)) == {} == shipped_files((ur5, 3))  # found by name
    assert _task_bytes(paper) < 4096 and _task_bytes(ur5) < 4096


def test_a_urdf_given_by_path_travels_with_the_task(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    urdf.write_bytes(example_robot_urdf("ur5_robot").read_bytes())
    setup = ILCSetup(robot=str(urdf), horizon=0.4, dt=4e-3)
    files = shipped_files((setup, 0))
    assert files == {str(urdf): urdf.read_bytes()}
    assert _task_bytes(setup) < len(files[str(urdf)]) + 4096
    nv = call_with_files(lambda s: s.model_arm().nv, files, (setup,), {})
    urdf.unlink()  # a worker where the path holds nothing: the task's copy is used
    seen: list[str] = []

    def robot_and_nv(s: ILCSetup) -> int:
        seen.append(s.robot)
        return int(s.model_arm().nv)

    assert call_with_files(robot_and_nv, files, (setup,), {}) == nv == 6
    assert seen[0] != str(urdf) and Path(seen[0]).read_bytes() == files[str(urdf)]


def test_without_distributed_the_error_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)
    with (
        pytest.raises(
            InputError,
            match=r"--dask: .*needs the 'distributed' package: pip "
            r"install 'twolink-ilc\[dask\]'",
        ),  # fmt: skip
        dask_executor("local:1"),
    ):
        pass


@pytest.mark.parametrize("spec", ["local:0", "local:x", " "])
def test_a_malformed_dask_option_is_refused(spec: str) -> None:
    with pytest.raises(InputError, match=r"--dask: expected") as info, dask_executor(spec):
        pass
    assert info.value.argument == "--dask"


def test_dask_and_workers_together_are_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", "--dask", "local:1", "--workers", "2", "--samples", "1"]) == 1
    assert "--dask: give --dask (a cluster's workers) or --workers (local processes), not both" in (
        capsys.readouterr().err
    )


class _Client:
    """A stand-in for a ``distributed.Client``: its connection status, one worker thread."""

    def __init__(self, status: str = "running") -> None:
        self.scheduler = SimpleNamespace(address="tcp://127.0.0.1:1")
        self.status = status
        self.tasks: list[_Task] = []

    def scheduler_info(self) -> dict[str, Any]:
        return {"workers": {"w": {"nthreads": 1}}}

    def submit(self, *_: Any, **__: Any) -> _Task:
        task = _Task("pending")
        self.tasks.append(task)
        return task


class _Task:
    """A stand-in for a ``distributed.Future`` whose ``result`` waits like one on a client's
    event loop that no longer runs: for ever without a timeout, else that long."""

    def __init__(self, status: str) -> None:
        self.status = status
        self.waits: list[float | None] = []

    def result(self, timeout: float | None = None) -> Any:
        self.waits.append(timeout)
        if timeout is None:
            threading.Event().wait()  # what a wait on a stopped loop does
        raise TimeoutError(f"timed out after {timeout} s.")

    def add_done_callback(self, fn: Callable[[Any], None]) -> None:
        pass  # never ends: its client lost the scheduler


def _settled_in_thread(call: Callable[[], None]) -> bool:
    """Whether ``call`` returns within 10 s (run on a daemon thread, like Dask's callbacks)."""
    thread = threading.Thread(target=call, daemon=True)
    thread.start()
    thread.join(timeout=10)
    return not thread.is_alive()


@pytest.mark.parametrize("status", ["cancelled", "finished", "error"])
def test_a_task_of_a_disconnected_client_is_settled_without_waiting_on_its_loop(
    status: str,
) -> None:
    client = _Client(status="closed")
    executor = DaskExecutor(client)
    task = _Task(status)
    futures: list[Future[Any]] = [Future(), Future()]
    for future in futures:
        future.set_running_or_notify_cancel()
    assert _settled_in_thread(lambda: executor._settle_batch(task, len, [(1,), (2,)], futures))
    assert task.waits == []  # the client's loop was never waited on
    for future in futures:
        with pytest.raises(ExecutorLost, match=r"lost the Dask scheduler at tcp://127\.0\.0\.1:1"):
            future.result(timeout=0)


def test_a_result_still_on_its_way_is_asked_for_again_until_the_client_goes() -> None:
    client = _Client()
    executor = DaskExecutor(client)
    task = _Task("finished")
    waits = 0

    def result(timeout: float | None = None) -> Any:
        nonlocal waits
        waits += 1
        assert timeout == RESULT_POLL_S  # never a wait without a bound
        if waits == 3:
            client.status = "connecting"  # the scheduler went while the result travelled
        raise TimeoutError(f"timed out after {timeout} s.")

    task.result = result  # type: ignore[method-assign]
    with pytest.raises(ExecutorLost, match="lost the Dask scheduler"):
        executor.task_result(task)
    assert waits == 3


def test_a_run_that_raises_timeout_error_itself_is_that_error() -> None:
    executor = DaskExecutor(_Client())
    task = _Task("error")  # its result raises the run's own TimeoutError
    with pytest.raises(TimeoutError, match="timed out after 5"):
        executor.task_result(task)
    assert task.waits == [RESULT_POLL_S]


def test_a_sweep_whose_futures_never_settle_ends_once_the_client_is_disconnected(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(dask_executor_module, "LOST_GRACE_S", 0.5)
    monkeypatch.setattr(run_stream, "POLL_S", 0.05)
    client = _Client()
    executor = DaskExecutor(client)
    runs = stream_runs(executor, len, list(range(6)), lambda i: ((i,),))
    holder: list[BaseException] = []

    def drain() -> None:
        try:
            list(runs)
        except BaseException as exc:
            holder.append(exc)

    thread = threading.Thread(target=drain, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not client.tasks and time.monotonic() < deadline:
        time.sleep(0.01)
    assert client.tasks and thread.is_alive()  # waiting on tasks that never end
    client.status = "closed"  # the scheduler gone; no callback ever comes
    thread.join(timeout=10)
    assert not thread.is_alive(), "the sweep's loop stalled on futures nobody settles"
    assert len(holder) == 1 and isinstance(holder[0], ExecutorLost)
    assert "lost the Dask scheduler at tcp://127.0.0.1:1" in str(holder[0])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", r"is not a scheduler file \(expected the JSON with an 'address'"),
        ('{"type": "Scheduler"}', r"is not a scheduler file \(expected .*KeyError\('address'\)"),
        ('{"address": 8786}', r"its 'address' is 8786, expected a scheduler address"),
        ("[1]", r"is not a scheduler file"),
    ],
)
def test_a_file_that_is_no_scheduler_file_is_refused(
    tmp_path: Path, text: str, message: str
) -> None:
    file = tmp_path / "scheduler.json"
    file.write_text(text)
    with pytest.raises(InputError, match=rf"--dask: .*{message}") as info, dask_executor(str(file)):
        pass
    assert info.value.argument == "--dask"
