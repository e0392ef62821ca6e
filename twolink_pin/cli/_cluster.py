"""The ``--dask ADDRESS`` option of ``sweep`` and ``robustness``: their runs on a Dask cluster.

``--dask tcp://HOST:PORT`` (or the path of a scheduler file) sends every run to that cluster's
scheduler; ``--dask local:N`` starts a cluster of ``N`` worker processes on this machine, bound
to 127.0.0.1, for Dask's dashboard (its link is printed). ``distributed`` is imported only then
(:mod:`~twolink_pin.experiments.dask_executor`).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator
from concurrent.futures import Executor
from typing import Any

from twolink_pin.exceptions import ExecutorLost, InputError


def add_dask_argument(p: argparse.ArgumentParser) -> None:
    """Register ``--dask ADDRESS`` beside ``--workers``."""
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster: its scheduler (tcp://HOST:PORT or a scheduler "
                   "file), or local:N for N local worker processes with the dashboard "
                   "(instead of --workers)")  # fmt: skip


def check_dask_argument(args: argparse.Namespace) -> None:
    """Refuse ``--dask`` with ``--workers``: the one is the cluster's, the other the local
    pool's."""
    if args.dask is not None and args.workers is not None:
        raise InputError(
            "--dask: give --dask (a cluster's workers) or --workers (local processes), not both",
            "--dask",
        )


@contextlib.contextmanager
def cluster_executor(args: argparse.Namespace, command: str) -> Iterator[Executor | None]:
    """The Dask executor ``--dask`` names (``None`` without it), closed afterwards; its one line
    (scheduler, workers, dashboard) goes to stderr."""
    if args.dask is None:
        yield None
        return
    from twolink_pin.experiments.dask_executor import dask_executor

    def say(line: str) -> None:
        print(f"twolink-ilc {command}: {line}", file=sys.stderr)

    with _quiet_dask(), dask_executor(args.dask, say) as executor:
        yield executor


@contextlib.contextmanager
def _quiet_dask() -> Iterator[None]:
    """Keep the client's reconnection chatter off stderr once the scheduler is gone (the
    command says it in one line: :func:`lost_message`), and ``local:N``'s nannies' warnings
    as they stop their workers."""
    import logging

    with contextlib.suppress(ImportError):  # importing it sets its loggers' levels
        import distributed  # noqa: F401
    loggers = {
        name: logging.getLogger(name) for name in ("distributed.client", "distributed.nanny")
    }
    levels = {name: logger.level for name, logger in loggers.items()}
    for logger in loggers.values():
        logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for name, logger in loggers.items():
            logger.setLevel(levels[name])


def lost_message(exc: ExecutorLost, done: int, total: int, where: Any) -> ExecutorLost:
    """The one line of a sweep whose scheduler went away: what is kept, how to finish."""
    return ExecutorLost(
        f"--dask: {exc}; {done} of {total} runs are in {where}: run the same command with "
        "--resume (on this cluster, another one, or locally without --dask) to finish"
    )
