"""A sweep through dask.distributed (a loopback LocalCluster) gives the local numbers exactly."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import distributed  # test extra: required, never skipped

from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.experiments.sweeps import sweep


def test_dask_executor_gives_identical_results() -> None:
    setup = ILCSetup(horizon=1.0, dt=4e-3, trials=3, tol=1e-4)
    ranges = {"m1": (1.0, 1.5), "payload": (0.0, 0.2)}
    kwargs = {"samples": 2, "seed": 11, "laws": ["model-based", "pd"], "progress": False}
    with ThreadPoolExecutor(1) as pool:
        local = sweep(setup, ranges, executor=pool, **kwargs)  # type: ignore[arg-type]
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        remote = sweep(setup, ranges, executor=client.get_executor(), **kwargs)  # type: ignore[arg-type]
    assert len(remote.outcomes) == 4
    for a, b in zip(local.outcomes, remote.outcomes, strict=True):
        assert (a.law, a.index, a.params, a.status) == (b.law, b.index, b.params, b.status)
        assert a.rms_error == b.rms_error and a.max_error == b.max_error
    assert local.summary() == remote.summary()
