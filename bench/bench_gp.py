"""GP connect throughput: one 6-DoF segment of 2 s sampled at 20 Hz (41 samples).

Prints, for :class:`imu_ipp_ros.core.trajectories.gp.GPConnector` and (for reference)
:class:`imu_ipp_ros.core.trajectories.minsnap.MinSnapConnector`: µs per segment and segments per second when
batched (``connect_many`` from one start, ``connect_pairs`` from distinct starts; B segments at
once, weights cached) and for a single ``connect``; plus the one-off cost of building the cached
weight matrices (Gram matrix, Cholesky, prediction matrices) for a new segment length.
Target (issue 3): ≤ 100 µs per segment batched (≥ 10 000 segments/s).
Run: ``.venv/bin/python bench/bench_gp.py``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.trajectories.connectors import BoundaryConnector
from imu_ipp_ros.core.trajectories.gp import GPConnector
from imu_ipp_ros.core.trajectories.minsnap import MinSnapConnector
from imu_ipp_ros.core.trajectories.trajectory import KinematicState

DURATION = 2.0
BATCH = 2000
SINGLES = 300
REPEATS = 5


def best_of(fn: Callable[[], object], repeats: int = REPEATS) -> float:
    """Smallest wall time of ``repeats`` calls [s] (least disturbed by other load)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def moving_start(rng: np.random.Generator) -> KinematicState:
    return KinematicState(
        rng.uniform(-0.5, 0.5, 3),
        rng.normal(0, 0.2, 3),
        rng.normal(0, 0.5, 3),
        so3.exp(rng.normal(0, 1, 3)),
        rng.normal(0, 0.4, 3),
    )


def measure(connector: BoundaryConnector, rng: np.random.Generator) -> dict[str, float]:
    start = moving_start(rng)
    starts = [moving_start(rng) for _ in range(BATCH)]
    goal_p = rng.uniform(-0.5, 0.5, (BATCH, 3))
    goal_R = so3.exp(rng.normal(0, 1, (BATCH, 3)))
    T = np.full(BATCH, DURATION)
    t0 = time.perf_counter()
    connector.connect(start, goal_p[0], goal_R[0], DURATION)  # builds the cached weights
    cold = time.perf_counter() - t0
    many = best_of(lambda: connector.connect_many(start, goal_p, goal_R, T)) / BATCH
    pairs = best_of(lambda: connector.connect_pairs(starts, goal_p, goal_R, T)) / BATCH

    def singles() -> None:
        for b in range(SINGLES):
            connector.connect(start, goal_p[b], goal_R[b], DURATION)

    single = best_of(singles, 3) / SINGLES
    return {"cold": cold, "many": many, "pairs": pairs, "single": single}


def main() -> None:
    rng = np.random.default_rng(0)
    n = len(
        GPConnector().connect(KinematicState.at_rest(np.zeros(3)), np.ones(3), np.eye(3), DURATION)
    )
    print(
        f"6-DoF segment: {DURATION:g} s at 20 Hz = {n} samples; batch B = {BATCH}, best of {REPEATS}"
    )
    print(f"{'connector':<12} {'mode':<24} {'µs/segment':>11} {'segments/s':>11}")
    for name, connector in (("GP", GPConnector()), ("min snap", MinSnapConnector())):
        r = measure(connector, rng)
        for mode, key in (
            ("connect_many (batched)", "many"),
            ("connect_pairs (batched)", "pairs"),
            ("connect (single)", "single"),
            ("first connect (cold)", "cold"),
        ):
            print(f"{name:<12} {mode:<24} {r[key] * 1e6:>11.1f} {1.0 / r[key]:>11.0f}")


if __name__ == "__main__":
    main()
