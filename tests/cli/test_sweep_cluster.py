"""``sweep --dask`` and ``robustness --dask`` on a loopback cluster of separate processes.

A scheduler (``dask scheduler``) and two single-thread workers (``dask worker --nworkers 2``,
under nannies that restart a killed worker) are started on 127.0.0.1, each in its own process
group that the fixture kills in a ``finally``. Against them:

- a sweep through the CLI writes the ``sweep.json`` of the local pool (timing fields aside);
- a worker killed with ``SIGKILL`` in mid-sweep (while it runs a task) costs only its runs;
- a scheduler killed in mid-sweep ends the sweep with one line, and ``--resume`` on another
  cluster completes the journal to the local ``sweep.json``;
- a run that raises on a worker is failed with its message, as locally, alone when it travels
  in a batch of several runs; a run that kills its
  worker every time is failed with :data:`~twolink_pin.experiments.dask_executor.KILLED_HINT`
  (the scheduler here gives up after a second death);
- ``robustness --dask`` gives the runs and summary of a local study.
"""

from __future__ import annotations

import contextlib
import importlib
import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict
from pathlib import Path
from typing import Any

import pytest

from twolink_pin.cli import main

distributed = pytest.importorskip("distributed")  # the test extra has it

pytestmark = [
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="process groups (Linux)"),
    pytest.mark.filterwarnings("ignore:Couldn't detect a suitable IP address:RuntimeWarning"),
    pytest.mark.filterwarnings("ignore::DeprecationWarning"),
]
ROOT = Path(__file__).resolve().parents[2]
#: 12 runs of 0.4 s at 4 ms, 2 trials
SWEEP = [
    "sweep",
    "--laws",
    "pd",
    "--m1",
    "1.0:1.5",
    "--payload",
    "0:0.2",
    "--samples",
    "12",
    "--trials",
    "2",
    "--horizon",
    "0.4",
    "--dt",
    "0.004",
    "--tol",
    "1e-4",
    "--no-progress",
]
RUNS = 12


def _env() -> dict[str, str]:
    path = os.environ.get("PYTHONPATH", "")
    return {
        **os.environ,
        "PYTHONPATH": f"{ROOT}{os.pathsep}{path}" if path else str(ROOT),
        "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1",  # a second death: KilledWorker
    }


def _start(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    with log.open("wb") as out:
        return subprocess.Popen(
            args, stdout=out, stderr=subprocess.STDOUT, env=_env(), start_new_session=True
        )


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """SIGKILL ``proc``'s whole process group (a nanny's workers too) and reap it."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=10)


def _group_alive(pgid: int) -> list[int]:
    """The live processes of process group ``pgid``."""
    alive = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, ValueError, IndexError):
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[2]) == pgid and fields[0] not in ("Z", "X"):
                alive.append(int(stat.parent.name))
    return alive


def _group_gone(pgid: int, seconds: float = 15.0) -> bool:
    """Whether process group ``pgid`` has no live process within ``seconds``."""
    deadline = time.monotonic() + seconds
    while _group_alive(pgid) and time.monotonic() < deadline:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(pgid, signal.SIGKILL)
        time.sleep(0.1)
    return not _group_alive(pgid)


def _scheduler_address(file: Path, proc: subprocess.Popen[bytes], log: Path) -> str:
    """The address the scheduler ``proc`` writes into its ``file``, once it has (at most 120 s)."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        with contextlib.suppress(OSError, ValueError, KeyError):
            address = json.loads(file.read_text())["address"]
            if address:
                return str(address)
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    pytest.fail(f"the scheduler wrote no {file.name} (exit {proc.poll()}): {log.read_text()}")


@contextlib.contextmanager
def _cluster(where: Path, workers: int) -> Iterator[tuple[Path, Any]]:
    """``(scheduler file, client)`` of a scheduler and ``workers`` workers on 127.0.0.1."""
    where.mkdir(parents=True, exist_ok=True)
    file = where / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]
    procs = [
        _start(
            [
                *dask,
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--dashboard-address",
                "127.0.0.1:0",
                "--scheduler-file",
                str(file),
            ],
            where / "scheduler.log",
        )
    ]
    client = None
    try:
        # connected by address, not by file: a client given a scheduler file waits for it
        # without bound
        address = _scheduler_address(file, procs[0], where / "scheduler.log")
        procs.append(
            _start(
                [
                    *dask,
                    "worker",
                    "--scheduler-file",
                    str(file),
                    "--host",
                    "127.0.0.1",
                    "--nthreads",
                    "1",
                    "--nworkers",
                    str(workers),
                    "--dashboard-address",
                    "127.0.0.1:0",
                    "--death-timeout",
                    "30",
                ],
                where / "workers.log",
            )
        )
        client = distributed.Client(address, timeout="60s")
        client.wait_for_workers(workers, timeout=180)
        client.run(importlib.import_module, "twolink_pin.experiments.sweeps")  # warm workers
        yield file, client
    finally:
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=5)
        for proc in reversed(procs):
            _stop(proc)
        left = [p.pid for p in procs if not _group_gone(p.pid)]
        assert not left, f"cluster processes outlived the test: {[_group_alive(g) for g in left]}"


def _comparable(path: Path) -> dict[str, Any]:
    data = json.loads(path.read_text())
    for outcome in data["outcomes"]:
        outcome.pop("wall_time_s")
    return data  # type: ignore[no-any-return]


def _same(a: Any, b: Any, where: str = "sweep.json") -> None:
    """``a == b`` field by field, numbers to 1e-9 relative: a worker whose kernels were compiled
    afresh (fast math) and one that loaded numba's cache can differ in the last bits."""
    if isinstance(a, dict) and isinstance(b, dict):
        assert a.keys() == b.keys(), f"{where}: keys {sorted(a)} != {sorted(b)}"
        for key in a:
            _same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, list) and isinstance(b, list):
        assert len(a) == len(b), f"{where}: {len(a)} items != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-300), f"{where}: {a} != {b}"
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


@pytest.fixture(scope="module")
def local(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The local pool's sweep (run before any cluster or client exists)."""
    out = tmp_path_factory.mktemp("local")
    assert main([*SWEEP, "--workers", "2", "--out", str(out / "sweep")]) == 0
    return out


@pytest.fixture(scope="module")
def reference(local: Path) -> Path:
    """The local pool's ``sweep.json``."""
    return local / "sweep" / "sweep.json"


@pytest.fixture(scope="module")
def cluster(reference: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """``(scheduler file, client)`` of the loopback cluster of two workers."""
    with _cluster(tmp_path_factory.mktemp("cluster"), 2) as pair:
        yield pair


def _when_journal_has(journal: Path, runs: int, act: Callable[[], None]) -> threading.Thread:
    """A thread that calls ``act`` once ``journal`` holds ``runs`` runs."""

    def watch() -> None:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            with contextlib.suppress(FileNotFoundError):
                if len(journal.read_text().splitlines()) - 1 >= runs:
                    act()
                    return
            time.sleep(0.02)

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    return thread


def _kill_a_busy_worker(client: Any, killed: list[str]) -> None:
    """SIGKILL one worker that is running a task, and note its address in ``killed``."""
    pids = client.run(os.getpid)
    for worker, keys in client.processing().items():
        if keys and worker in pids:
            os.kill(pids[worker], signal.SIGKILL)
            killed.append(worker)
            return


def test_cli_sweep_on_the_cluster_equals_the_local_pool(
    cluster: Any, reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    file, _ = cluster
    assert main([*SWEEP, "--dask", str(file), "--out", str(tmp_path)]) == 0
    assert re.search(
        r"dask: scheduler tcp://127\.0\.0\.1:\d+, 2 worker threads", capsys.readouterr().err
    )
    _same(_comparable(tmp_path / "sweep.json"), _comparable(reference))
    assert (tmp_path / "table.txt").read_bytes() == (reference.parent / "table.txt").read_bytes()


def test_a_worker_killed_mid_sweep_costs_only_its_runs(
    cluster: Any, reference: Path, tmp_path: Path
) -> None:
    file, client = cluster
    killed: list[str] = []

    watcher = _when_journal_has(
        tmp_path / "runs.jsonl", 2, lambda: _kill_a_busy_worker(client, killed)
    )
    assert main([*SWEEP, "--dask", str(file), "--out", str(tmp_path)]) == 0
    watcher.join(timeout=10)
    assert killed, "no worker was running a task when the sweep had 2 runs"
    journal = [json.loads(line) for line in (tmp_path / "runs.jsonl").read_text().splitlines()]
    assert len(journal) == 1 + RUNS and all(run["status"] != "failed" for run in journal[1:])
    _same(_comparable(tmp_path / "sweep.json"), _comparable(reference))
    client.wait_for_workers(2, timeout=120)  # the nanny restarts it, for the tests after


#: the acceptance sweep: 32 UR5 arms (payload, forearm mass), model-based and PD
UR5 = ["sweep", "--robot", "ur5_robot", "--vary", "payload=0:2@tool0", "--vary",
       "forearm_link.mass*=0.8:1.2", "--samples", "32", "--trials", "3", "--horizon", "0.5",
       "--dt", "0.004", "--no-progress"]  # fmt: skip


@pytest.mark.slow
def test_a_32_arm_ur5_sweep_with_a_worker_killed_equals_the_local_pool(
    cluster: Any, tmp_path: Path
) -> None:
    file, client = cluster
    assert main([*UR5, "--workers", "2", "--out", str(tmp_path / "local")]) == 0
    killed: list[str] = []

    out = tmp_path / "cluster"
    watcher = _when_journal_has(out / "runs.jsonl", 20, lambda: _kill_a_busy_worker(client, killed))
    assert main([*UR5, "--dask", str(file), "--out", str(out)]) == 0
    watcher.join(timeout=10)
    assert killed
    _same(_comparable(out / "sweep.json"), _comparable(tmp_path / "local" / "sweep.json"))
    client.wait_for_workers(2, timeout=120)


def test_a_scheduler_killed_mid_sweep_ends_it_and_resume_completes(
    cluster: Any, reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sweep"
    with _cluster(tmp_path / "doomed", 1) as (file, client):
        scheduler_pid = client.run_on_scheduler(os.getpid)
        client.close()  # only the sweep's client sees the scheduler go
        watcher = _when_journal_has(
            out / "runs.jsonl", 2, lambda: os.kill(scheduler_pid, signal.SIGKILL)
        )
        assert main([*SWEEP, "--dask", str(file), "--out", str(out)]) == 1
        watcher.join(timeout=10)
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("twolink")]
    assert len(err) == 2, err  # the cluster's line, then the one line of the loss
    assert re.fullmatch(
        r"twolink-ilc sweep: error: --dask: lost the Dask scheduler at tcp://127\.0\.0\.1:\d+; "
        r"(\d+) of 12 runs are in .*runs\.jsonl: run the same command with --resume \(on this "
        r"cluster, another one, or locally without --dask\) to finish",
        err[1],
    ), err[1]
    journal = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert 2 <= len(journal) - 1 < RUNS and all(r["status"] != "failed" for r in journal[1:])
    assert not (out / "sweep.json").exists()
    other, _ = cluster
    assert main([*SWEEP, "--dask", str(other), "--out", str(out), "--resume"]) == 0
    assert f"resumed: {len(journal) - 1} of {RUNS} runs" in capsys.readouterr().err
    _same(_comparable(out / "sweep.json"), _comparable(reference))


def test_a_run_that_raises_on_a_worker_fails_with_its_message_as_locally(cluster: Any) -> None:
    from twolink_pin.experiments.dask_executor import DaskExecutor
    from twolink_pin.experiments.setup import ILCSetup
    from twolink_pin.experiments.sweeps import sweep

    _, client = cluster
    setup = ILCSetup(horizon=0.2, dt=4e-3, trials=1, tol=1e-4)
    kwargs: Any = {"laws": ["pd"], "samples": 2, "seed": 3, "progress": False}
    ranges = {"payload": (-2.0, -1.0)}  # no arm: every run raises on its worker
    remote = sweep(setup, ranges, executor=DaskExecutor(client), **kwargs)
    with ThreadPoolExecutor(1) as pool:
        local = sweep(setup, ranges, executor=pool, **kwargs)
    assert [o.status for o in remote.outcomes] == ["failed", "failed"]
    assert [o.error for o in remote.outcomes] == [o.error for o in local.outcomes]
    assert re.search(r"ModelError\(.*payload.*expected a value >= 0", str(remote.outcomes[0].error))


def test_a_run_that_raises_in_a_batch_is_failed_alone(cluster: Any) -> None:
    from twolink_pin.experiments.dask_executor import DaskExecutor
    from twolink_pin.experiments.setup import ILCSetup
    from twolink_pin.experiments.sweeps import sweep

    sizes: list[int] = []

    class FourPerTask(DaskExecutor):  # the batch size fixed: the adaptive rule is unit-tested
        def batch_size(self, remaining: int) -> int:
            return min(4, remaining)

        def submit_batch(self, fn: Any, calls: Any) -> Any:
            sizes.append(len(calls))
            return super().submit_batch(fn, calls)

    _, client = cluster
    setup = ILCSetup(horizon=0.2, dt=4e-3, trials=1, tol=1e-4)
    kwargs: Any = {"laws": ["pd"], "samples": 12, "seed": 7, "progress": False}
    ranges = {"payload": (-0.2, 0.4)}  # a negative payload: that run raises on its worker
    executor = FourPerTask(client)
    remote = sweep(setup, ranges, executor=executor, **kwargs)
    with ThreadPoolExecutor(1) as pool:
        local = sweep(setup, ranges, executor=pool, **kwargs)
    assert sizes == [4, 4, 4]
    failed = [o.index for o in remote.failures()]
    assert 0 < len(failed) < 12 and failed == [o.index for o in local.failures()]
    assert all(re.search(r"ModelError\(.*payload.*expected a value >= 0", str(o.error))
               for o in remote.failures())  # fmt: skip
    here = [{**asdict(o), "wall_time_s": 0.0} for o in local.outcomes]
    _same([{**asdict(o), "wall_time_s": 0.0} for o in remote.outcomes], here, "outcomes")


def test_a_run_that_kills_its_worker_every_time_is_failed(cluster: Any) -> None:
    from twolink_pin.experiments.dask_executor import DaskExecutor

    _, client = cluster
    future = DaskExecutor(client).submit(os._exit, 1)  # ends its worker process, every time
    with pytest.raises(RuntimeError, match=r"the worker running it died 2 times"):
        future.result(timeout=180)
    client.wait_for_workers(2, timeout=120)


def test_robustness_through_the_cli_on_the_cluster_equals_a_local_run(
    cluster: Any, tmp_path: Path
) -> None:
    from twolink_pin.experiments.robustness import robustness
    from twolink_pin.experiments.setup import ILCSetup

    file, _ = cluster
    study = ["robustness", "--laws", "pd", "--effects", "friction", "--trials", "2",
             "--horizon", "0.2", "--dt", "0.004", "--no-progress"]  # fmt: skip
    assert main([*study, "--dask", str(file), "--out", str(tmp_path)]) == 0
    remote = json.loads((tmp_path / "robustness.json").read_text())
    setup = ILCSetup(horizon=0.2, dt=4e-3, trials=2, tol=1e-4)
    with ThreadPoolExecutor(1) as pool:
        result = robustness(setup, laws=["pd"], effects=["friction"], seed=0, executor=pool,
                            progress=False)  # fmt: skip
    here = json.loads(json.dumps(result.to_dict()))
    for data in (remote, here):
        for outcome in data["outcomes"]:
            outcome.pop("wall_time_s")
    _same(remote["outcomes"], here["outcomes"], "outcomes")
    _same(remote["summary"], here["summary"], "summary")
