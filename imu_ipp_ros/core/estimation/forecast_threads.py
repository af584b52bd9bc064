"""How many threads the compiled forecast runs on, and launching it safely from any Python thread.

The forecast kernel (:mod:`.forecast_kernel`) is a ``numba.prange`` loop. Numba's threading
layer is its default choice (TBB, else OpenMP, else its own ``workqueue``; ``NUMBA_THREADING_LAYER``
overrides it). The workqueue layer — the one every machine has, without TBB or OpenMP — aborts the
process when two Python threads launch parallel kernels at once (the planner node plans in a
worker thread), so every launch holds one process-wide lock: one forecast at a time, each on all
the threads it was given. The thread count is set per launch (numba keeps it per calling thread).
"""

from __future__ import annotations

import threading
from typing import Any

import numba
import numpy as np

from ..errors import ConfigError
from .forecast_kernel import forecast_kernel

__all__ = ["available_threads", "launch", "resolve_threads"]

_LAUNCH_LOCK = threading.Lock()


def available_threads() -> int:
    """The number of threads numba may use in this process (its ``NUMBA_NUM_THREADS``)."""
    return int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]


def resolve_threads(threads: int) -> int:
    """Threads to run on for the setting ``threads``: 0 = every core numba sees, ``n > 0`` = ``n``
    (at most that many), ``n < 0`` = every core but ``|n|`` (at least one).

    Raises:
        ConfigError: when ``threads`` is not an integer.
    """
    if isinstance(threads, bool) or not isinstance(threads, int | np.integer):
        raise ConfigError(f"threads must be an integer (0 = every core), got {threads!r}")
    n = available_threads()
    if threads == 0:
        return n
    if threads > 0:
        return min(int(threads), n)
    return max(1, n + int(threads))


def launch(threads: int, *args: object) -> None:
    """Run :func:`~.forecast_kernel.forecast_kernel` on ``threads`` threads (a count from
    :func:`resolve_threads`), one launch at a time; ``args`` are its arguments after ``slots``."""
    kernel: Any = forecast_kernel  # numba's dispatcher checks the argument types
    with _LAUNCH_LOCK:
        numba.set_num_threads(threads)
        kernel(threads, *args)
