"""Minimum-snap solve time (Richter, Bry & Roy closed form) through M waypoints in 3-D.

Prints the time of :func:`imu_ipp_ros.core.trajectories.minsnap.minimum_snap` for M = 3, 10, 30, 100 random
waypoints with trapezoid time allocation (v_max 0.5 m/s, a_max 1 m/s², config/trajectory.yaml),
and of evaluating the result at 20 Hz. Target (issue 3): ≤ 1 ms for 10 waypoints in 3-D.
Run: ``.venv/bin/python bench/bench_minsnap.py``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from imu_ipp_ros.core.trajectories.minsnap import minimum_snap
from imu_ipp_ros.core.trajectories.time_allocation import allocate_times

REPEATS = 200


def best_of(fn: Callable[[], object], repeats: int = REPEATS) -> float:
    """Smallest wall time of ``repeats`` calls [s] (least disturbed by other load)."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return float(best)


def main() -> None:
    rng = np.random.default_rng(0)
    print(
        f"{'waypoints':>9} {'segments':>8} {'solve [µs]':>11} {'eval 20 Hz [µs]':>16} {'samples':>8}"
    )
    for M in (3, 10, 30, 100):
        pts = rng.uniform(-0.5, 0.5, (M, 3))
        times = allocate_times(pts, 0.5, 1.0, min_duration=0.5)
        solve = best_of(lambda pts=pts, times=times: minimum_snap(pts, times))
        poly = minimum_snap(pts, times)
        t = np.arange(times[0], times[-1], 0.05)
        evaluate = best_of(lambda poly=poly, t=t: poly.evaluate(t, 2))
        print(f"{M:>9} {M - 1:>8} {solve * 1e6:>11.1f} {evaluate * 1e6:>16.1f} {t.size:>8}")


if __name__ == "__main__":
    main()
