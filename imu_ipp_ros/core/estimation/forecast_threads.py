"""How many threads the compiled forecast runs on, and launching it safely from any Python thread.

The forecast kernel (:mod:`.forecast_kernel`) is a ``numba.prange`` loop. Numba's threading
layer is its default choice (TBB, else OpenMP, else its own ``workqueue``; ``NUMBA_THREADING_LAYER``
overrides it). The workqueue layer — the one every machine has, without TBB or OpenMP — aborts the
process when two Python threads launch parallel kernels at once (the planner node plans in a
worker thread), so every parallel launch holds one process-wide lock: one at a time, each on all
the threads it was given. The thread count is set per launch (numba keeps it per calling thread).

Waking the pool costs about as much as a few hundred filter steps on a loaded 2-core machine (it
dominated a belief RRT*'s small batches), so a batch runs on the calling thread, without the
pool, when one thread is asked for or it has fewer than :data:`PARALLEL_MIN_STEPS` steps; the
result is the same either way.
"""

from __future__ import annotations

import threading
from typing import Any

import numba
import numpy as np

from ..errors import ConfigError
from .forecast_kernel import forecast_parallel, forecast_slot

__all__ = ["PARALLEL_MIN_STEPS", "available_threads", "launch", "resolve_threads"]

_LAUNCH_LOCK = threading.Lock()
PARALLEL_MIN_STEPS = 4000
"""Filter steps a batch needs before it is split over threads (about 4 ms of work on one core)."""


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


def launch(threads: int, steps: int, *args: object) -> None:
    """Forecast a batch of ``steps`` filter steps on ``threads`` threads (a count from
    :func:`resolve_threads`; one when the batch is small, see the module docstring); ``args`` are
    :func:`~.forecast_kernel.forecast_slot`'s arguments after ``slot, slots``."""
    serial: Any = forecast_slot  # numba's dispatchers check the argument types
    parallel: Any = forecast_parallel
    # A read-only or non-contiguous array is another numba type: another 30 s compilation.
    args = tuple(_kernel_array(a) if isinstance(a, np.ndarray) else a for a in args)
    if threads == 1 or steps < PARALLEL_MIN_STEPS:
        serial(0, 1, *args)
        return
    with _LAUNCH_LOCK:
        numba.set_num_threads(threads)
        parallel(threads, *args)


def _kernel_array(a: np.ndarray) -> np.ndarray:
    """``a`` itself when it is C-contiguous and writeable (the usual case, checked by two flag
    reads), else a copy that is: ``np.require`` costs ~20 µs per array, per call."""
    flags = a.flags
    return a if flags.c_contiguous and flags.writeable else np.array(a, order="C")
