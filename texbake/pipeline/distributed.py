"""A batch on a Dask cluster: `texbake bake jobs/ --scheduler tcp://host:8786` (or `local`).

One task per config. Workers read inputs and write outputs by path, so every worker must see the
same file system as the machine that submits (the same mounts, at the same paths); each job writes
its files atomically on its worker, as a local run does, and the cache folder (shared too) is safe
for many processes. Results and warnings come back into the same BatchSummary as a local batch.

`local` starts a LocalCluster of worker processes on this machine (one thread each: a job uses
the threads of its own kernels). Dask is an optional extra: `pip install "texbake[dask]"`.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

from texbake.errors import ConfigError

SCHEDULER_TIMEOUT = 5.0
"""Seconds to reach a scheduler before the batch is refused (Dask's own default waits 30 s)."""


def _client(scheduler: str, workers: int, threads: int, timeout: float = SCHEDULER_TIMEOUT) -> tuple[Any, Any]:
    """(client, cluster or None) for `scheduler`: `local` or a scheduler address, reached within `timeout` s."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError(
            f'--scheduler {scheduler}: Dask is not installed; install it with: pip install "texbake[dask]"'
        ) from None
    if scheduler == "local":
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
            env={"NUMBA_NUM_THREADS": str(threads)},
        )
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout=timeout), None
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(
            f"--scheduler {scheduler}: cannot reach the scheduler within {timeout:g} s "
            f"(--scheduler-timeout): {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
        ) from None


def _task(item: Any, args: Any, threads: int | None) -> Any:
    """One job on a worker (its own thread count, if given)."""
    from texbake.pipeline.batch import _work

    if threads:
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    return _work(item, args)


def run_on_dask(
    loaded: list[tuple[int, Any, Any]],
    args: Any,
    scheduler: str,
    workers: int,
    threads: int | None,
    keep_going: bool,
    failed: threading.Event,
    finish: Callable[[int, Any], None],
    timeout: float = SCHEDULER_TIMEOUT,
) -> None:
    """Run the loaded jobs as Dask tasks, `finish(index, result)` as each ends; without `keep_going`
    the first failure cancels the tasks not yet started."""
    from texbake.pipeline.batch import JobResult, _cores

    per_job = threads or max(1, _cores() // max(1, workers))
    client, cluster = _client(scheduler, workers, per_job, timeout)
    try:
        from distributed import as_completed

        futures = {
            client.submit(_task, item, args, threads, pure=False, key=f"texbake-{index}"): (index, item)
            for index, item, _ in loaded
        }
        for future in as_completed(list(futures)):
            index, item = futures.pop(future)
            if future.cancelled():
                finish(index, JobResult(item.label, "skipped", 0))
                continue
            try:
                result = future.result()
            except Exception as exc:  # noqa: BLE001 - a worker lost, a task killed: that job failed
                result = JobResult(item.label, "failed", 1, error=f"the Dask task failed: {exc or type(exc).__name__}")
            finish(index, result)
            if failed.is_set() and not keep_going and futures:
                client.cancel(list(futures))
                for index, item in futures.values():
                    finish(index, JobResult(item.label, "skipped", 0))
                futures.clear()
                break
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
