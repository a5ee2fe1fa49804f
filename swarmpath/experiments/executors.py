"""Where batch work runs: local worker processes, or an existing Dask cluster.

Both take module-level functions and plain-data arguments (the scenario's text, seeds,
options), so results do not depend on which executor ran them. This is the only
module that imports ``distributed``.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
from typing import Any, Callable, Protocol

from swarmpath.errors import SwarmpathError


class Executor(Protocol):
    #: how many tasks run at once (a batch keeps that many busy, and one waiting)
    slots: int

    def submit(self, fn: Callable, *args: Any) -> Any: ...

    def wait_any(self, futures: list) -> list:
        """Block until at least one future is done; return the done ones."""

    def close(self) -> None: ...


class LocalExecutor:
    """A pool of ``workers`` processes on this machine (spawned: no state inherited)."""

    def __init__(self, workers: int | None = None):
        workers = workers or os.cpu_count() or 1
        if workers < 1:
            raise SwarmpathError(f"workers must be >= 1 (got {workers})", key="workers")
        self.pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
        self.slots = workers

    def submit(self, fn, *args):
        return self.pool.submit(fn, *args)

    def wait_any(self, futures):
        done, _ = cf.wait(futures, return_when=cf.FIRST_COMPLETED)
        return list(done)

    def close(self):
        self.pool.shutdown(wait=True, cancel_futures=True)


class InlineExecutor:
    """Runs each task at once in this process (tests, debugging, ``--workers 0``)."""

    slots = 1

    def submit(self, fn, *args):
        f = cf.Future()
        try:
            f.set_result(fn(*args))
        except BaseException as exc:  # re-raised by result(), as a pool would
            f.set_exception(exc)
        return f

    def wait_any(self, futures):
        return list(futures)

    def close(self):
        pass


class DaskExecutor:
    """Tasks on an existing Dask distributed cluster at ``address`` (``tcp://host:8786``)."""

    def __init__(self, address: str, *, timeout_s: float = 10.0):
        try:
            import distributed
        except ImportError:
            raise SwarmpathError("scheduler needs Dask: pip install 'swarmpath[dask]'", key="scheduler") from None
        self._distributed = distributed
        try:
            self.client = distributed.Client(address, timeout=timeout_s, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise SwarmpathError(f"scheduler {address}: cannot reach the Dask scheduler ({exc})", key="scheduler") from None
        self.slots = max(1, sum(self.client.nthreads().values()))

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False)

    def wait_any(self, futures):
        with self.client.as_current():  # our client, not a process-wide default
            done, _ = self._distributed.wait(futures, return_when="FIRST_COMPLETED")
        return list(done)

    def close(self):
        self.client.close()


def make_executor(*, workers: int | None, scheduler: str | None) -> Executor:
    if scheduler:
        return DaskExecutor(scheduler)
    if workers == 0:
        return InlineExecutor()
    return LocalExecutor(workers)
