"""Benchmark: one sweep on the local process pool and on a loopback Dask cluster of as many
workers, in one run: runs per second of each, their ratio, and what the cluster costs per task.

Run on demand (not part of the test suite)::

    python benchmarks/bench_sweep.py                 # 2 workers, 32 arms x 2 laws
    python benchmarks/bench_sweep.py --workers 4 --samples 64 --repeats 3

Both pools are warmed first (the cluster's workers are separate processes that import the
package and load the compiled kernels on their first task; the pool's forked workers inherit
them), then the same sweep (the paper arm, ``model-based`` and ``pd``, seeded draw) runs
``--repeats`` times on each, interleaved; the best time of each counts. The per-task overhead
is ``(t_cluster - t_local) * workers / runs``, and, separately, the round trip of an empty task
(``os.getpid``) submitted one at a time on each. The cluster's workers run without Dask's
statistical profiler, as ``--dask local:N`` starts them (``--profiler`` keeps it); short runs
travel several per task, as in a sweep (``--no-batch``: one per task, as before batching).
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
from concurrent.futures import Executor
from typing import Any

from twolink_pin.experiments.dask_executor import DaskExecutor


def _sweep(executor: Executor, samples: int) -> tuple[float, float, float]:
    """Wall time of the benchmark's sweep on ``executor``, the mean time of a run inside its
    worker and the CPU time this process (scheduler and client, for the cluster) spent [s]."""
    from twolink_pin import ILCSetup
    from twolink_pin.experiments.sweeps import sweep

    setup = ILCSetup(horizon=1.0, dt=2e-3, trials=4, tol=1e-6)
    ranges = {"m1": (1.0, 1.5), "m2": (1.0, 1.5), "payload": (0.0, 0.3)}
    start, cpu = time.perf_counter(), time.process_time()
    result = sweep(setup, ranges, laws=["model-based", "pd"], samples=samples, seed=0,
                   executor=executor, progress=False)  # fmt: skip
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    assert not result.failures(), result.failures()[0].error
    return elapsed, sum(o.wall_time_s for o in result.outcomes) / len(result.outcomes), cpu


def _round_trip(executor: Executor, count: int) -> float:
    """Mean time of an empty task submitted and awaited one at a time [s]."""
    executor.submit(os.getpid).result()
    start = time.perf_counter()
    for _ in range(count):
        executor.submit(os.getpid).result()
    return (time.perf_counter() - start) / count


class _Counted(DaskExecutor):
    """A :class:`DaskExecutor` counting the tasks it submits (one run each unless ``batch``)."""

    def __init__(self, client: Any, batch: bool) -> None:
        super().__init__(client)
        self.batch, self.tasks = batch, 0

    def batch_size(self, remaining: int) -> int:
        return super().batch_size(remaining) if self.batch else 1

    def submit_batch(self, fn: Any, calls: Any) -> Any:
        self.tasks += 1
        return super().submit_batch(fn, calls)


def main() -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--samples", type=int, default=32, help="arms (2 laws each)")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--profiler", action="store_true",
                        help="keep the workers' statistical profiler (Dask's default)")  # fmt: skip
    parser.add_argument("--no-batch", action="store_true",
                        help="one run per task on the cluster (as before batching)")  # fmt: skip
    args = parser.parse_args()
    warnings.filterwarnings("ignore", "Couldn't detect a suitable IP address")

    import dask
    import distributed

    from twolink_pin.experiments.dask_executor import NO_PROFILER
    from twolink_pin.experiments.sweep_pool import process_pool

    runs = 2 * args.samples
    pool = process_pool(args.workers)
    config = {} if args.profiler else NO_PROFILER
    with (
        dask.config.set(config),
        distributed.LocalCluster(
            n_workers=args.workers, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        dask = _Counted(client, batch=not args.no_batch)
        pools: dict[str, Executor] = {"local": pool, "cluster": dask}
        for executor in pools.values():  # warm: imports, kernels, first tasks
            _sweep(executor, args.workers)
        warm = dask.tasks
        times: dict[str, list[float]] = {name: [] for name in pools}
        inside: dict[str, list[float]] = {name: [] for name in pools}
        here: dict[str, list[float]] = {name: [] for name in pools}
        for _ in range(args.repeats):
            for name, executor in pools.items():
                elapsed, run, cpu = _sweep(executor, args.samples)
                times[name].append(elapsed)
                inside[name].append(run)
                here[name].append(cpu)
        tasks = (dask.tasks - warm) / args.repeats
        trips = {name: _round_trip(executor, 50) for name, executor in pools.items()}
    pool.shutdown()
    best = {name: min(t) for name, t in times.items()}
    rate = {name: runs / t for name, t in best.items()}
    profiler = "on" if args.profiler else "off"
    print(
        f"sweep: {runs} runs (paper arm, model-based + pd, 1 s at 2 ms, 4 trials), "
        f"{args.workers} workers, best of {args.repeats}, workers' profiler {profiler}, "
        f"{tasks:.0f} cluster tasks per sweep"
    )
    for name in pools:
        shown = ", ".join(f"{t:.2f}" for t in times[name])
        run, cpu = 1e3 * min(inside[name]), 1e3 * min(here[name]) / runs
        print(f"  {name:8s} {rate[name]:6.2f} runs/s  (times {shown} s; a run inside its "
              f"worker {run:.1f} ms; CPU of this process per run {cpu:.1f} ms)")  # fmt: skip
    ratio = rate["cluster"] / rate["local"]
    overhead = (best["cluster"] - best["local"]) * args.workers / runs
    print(f"  cluster / local throughput: {ratio:.3f}x")
    print(f"  cluster overhead per task: {1e3 * overhead:.1f} ms (from the sweep times)")
    print("  empty-task round trip: "
          + ", ".join(f"{n} {1e3 * t:.2f} ms" for n, t in trips.items()))  # fmt: skip


if __name__ == "__main__":
    main()
