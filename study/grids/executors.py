"""Run a list of tasks on local processes (default) or on Dask, in order, with progress.

``run_tasks(fn, tasks, executor=..., workers=..., address=...)`` returns ``[fn(t) for t in
tasks]`` in task order whatever the executor, so a grid's results depend only on its
tasks. The progress bar goes to stderr.
"""

from __future__ import annotations

import multiprocessing
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed

from tqdm import tqdm


def _bar(total: int, desc: str):
    return tqdm(total=total, desc=desc, file=sys.stderr, mininterval=1.0, unit="task")


def run_local(fn: Callable, tasks: Sequence, *, workers: int, desc: str = "grid") -> list:
    """``fn`` over ``tasks`` on ``workers`` spawned processes (in-process when 1)."""
    results: list = [None] * len(tasks)
    with _bar(len(tasks), desc) as bar:
        if workers <= 1 or len(tasks) <= 1:
            for i, t in enumerate(tasks):
                results[i] = fn(t)
                bar.update()
            return results
        # spawn: a clean interpreter per worker (no inherited threads or FMU state).
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = {pool.submit(fn, t): i for i, t in enumerate(tasks)}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                bar.update()
    return results


def run_dask(
    fn: Callable,
    tasks: Sequence,
    *,
    workers: int,
    address: str | None = None,
    desc: str = "grid",
) -> list:
    """``fn`` over ``tasks`` on a Dask cluster: the scheduler at ``address``, or a new
    ``LocalCluster`` of ``workers`` single-threaded worker processes when it is None."""
    from distributed import Client, LocalCluster
    from distributed import as_completed as dask_completed

    cluster = None
    if address is None:
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
    client = Client(cluster if cluster is not None else address)
    try:
        futures = client.map(fn, list(tasks), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list = [None] * len(tasks)
        with _bar(len(tasks), desc) as bar:
            for fut in dask_completed(futures):
                results[index[fut.key]] = fut.result()
                bar.update()
        return results
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_tasks(
    fn: Callable,
    tasks: Sequence,
    *,
    executor: str = "local",
    workers: int = 2,
    address: str | None = None,
    desc: str = "grid",
) -> list:
    """Dispatch to ``run_local`` or ``run_dask``; ``executor`` is "local" or "dask"."""
    if executor == "local":
        return run_local(fn, tasks, workers=workers, desc=desc)
    if executor == "dask":
        return run_dask(fn, tasks, workers=workers, address=address, desc=desc)
    raise ValueError(f"executor must be 'local' or 'dask', got {executor!r}")
