"""Where a study's runs execute: in-process, local worker processes, or a Dask cluster.

Every executor is a ``concurrent.futures.Executor``; a Dask distributed cluster is reached through
its executor interface (``distributed.Client(address).get_executor()``), imported only when a
``--scheduler`` is given.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
from collections.abc import Callable, Iterator
from typing import Any

from ..core.errors import ExperimentError

__all__ = ["LocalPool", "SerialExecutor", "connect_scheduler", "local_executor"]

# Threads per worker process for BLAS: the 21×21 algebra is faster single-threaded, and the
# worker processes already use the cores.
_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


class SerialExecutor(cf.Executor):
    """In-process execution for ``--workers 1`` (no process start-up).

    :func:`.runner.run_study` runs the tasks one at a time on it, so each result
    is streamed to disk as soon as it exists, as with a pool; :meth:`submit` (the ``Executor``
    protocol) runs a call at once.
    """

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        future: cf.Future[Any] = cf.Future()
        future.set_result(fn(*args, **kwargs))
        return future


class LocalPool(cf.ProcessPoolExecutor):
    """A spawn-started process pool that says how many ``workers`` it has (the runner feeds it
    one run per free worker, see :func:`.runner.run_study`)."""

    def __init__(self, workers: int) -> None:
        super().__init__(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
        self.workers = workers


@contextlib.contextmanager
def local_executor(workers: int) -> Iterator[cf.Executor]:
    """Local execution: in-process for one worker, else a spawn-started process pool.

    Raises:
        ExperimentError: when ``workers < 1``.
    """
    if workers < 1:
        raise ExperimentError(f"--workers must be >= 1, got {workers}")
    if workers == 1:
        yield SerialExecutor()
        return
    for name in _THREAD_ENV:
        os.environ.setdefault(name, "1")
    pool = LocalPool(workers)
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def connect_scheduler(address: str, timeout_s: float = 5.0) -> Iterator[cf.Executor]:
    """Connect to a Dask distributed scheduler and yield its ``concurrent.futures`` executor.

    Args:
        address: scheduler address with its scheme, e.g. ``tcp://10.0.0.5:8786``.
        timeout_s: how long to try to connect [s].

    Raises:
        ExperimentError: when the address has no scheme or the scheduler cannot be reached in time.
    """
    if "://" not in address:
        raise ExperimentError(
            f"--scheduler must be a Dask scheduler address like tcp://host:8786, got {address!r}"
        )
    from distributed import Client

    try:
        client = Client(address, timeout=f"{timeout_s}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        raise ExperimentError(
            f"cannot reach the Dask scheduler at --scheduler {address!r} within {timeout_s} s: {err}"
        ) from err
    try:
        yield client.get_executor(pure=False)
    finally:
        client.close()
