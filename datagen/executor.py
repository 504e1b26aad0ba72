"""Where the dataset job's work runs: a local process pool (forked once the kernels are loaded,
where that is safe) or a dask cluster, behind one submit/as-completed call path."""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import threading
from typing import Callable, Iterator


def _can_fork() -> bool:
    """Whether the pool may fork this process: the platform has fork and no other Python thread
    runs but tqdm's monitor (an idle daemon that sleeps on an event; a previous job's progress bar
    leaves it). Any other thread (a dask client, a training loop's loader) could hold a lock at the
    fork, so the pool is spawned then."""
    if "fork" not in multiprocessing.get_all_start_methods():
        return False
    others = [t for t in threading.enumerate() if t is not threading.main_thread()]
    return threading.current_thread() is threading.main_thread() and all(
        t.daemon and t.name == "tqdm_monitor" for t in others)


class JobExecutor:
    """Submit/as-completed over a local process pool or a dask cluster (same call path).

    ``executor``: local or dask (``dask_address``, or a LocalCluster of ``workers``); ``warm_up``
    loads the kernels in this process before a forked pool copies it."""

    def __init__(self, executor: str, workers: int, dask_address: str | None, warm_up: Callable[[], None]):
        self.executor, self.workers, self.dask_address, self.warm_up = executor, workers, dask_address, warm_up
        self._pool = None
        self._client = None
        self._cluster = None

    def __enter__(self) -> "JobExecutor":
        if self.executor == "dask":
            from distributed import Client, LocalCluster

            if self.dask_address:
                self._client = Client(self.dask_address)
            else:
                self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                             processes=True, dashboard_address=None)
                self._client = Client(self._cluster)
        elif self.workers > 1:
            if _can_fork():
                # fork workers from this process once its kernels are loaded: they start in
                # milliseconds with everything imported and compiled (a spawned worker re-imports
                # rubdx and reloads the kernels, 2-4 s each)
                self.warm_up()
                self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("fork"))
                self._pool.submit(int).result()  # a fork context starts all workers at the first submit
            else:
                self._pool = cf.ProcessPoolExecutor(self.workers,
                                                    mp_context=multiprocessing.get_context("spawn"))
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def map_unordered(self, spec, fn: Callable, items: list) -> Iterator:
        """``fn(spec, item)`` for every item, in the order they complete."""
        if self._client is not None:
            from distributed import as_completed

            futures = [self._client.submit(fn, spec, item, pure=False) for item in items]
            for fut in as_completed(futures):
                yield fut.result()
        elif self._pool is not None:
            futures = [self._pool.submit(fn, spec, item) for item in items]
            for fut in cf.as_completed(futures):
                yield fut.result()
        else:
            for item in items:
                yield fn(spec, item)
