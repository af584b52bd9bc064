"""Forecast throughput: predict + one range update (6 landmarks in range), 21-dim error state.

Prints filter steps per second of :class:`imu_ipp_ros.core.estimation.forecast.Forecaster` (the
compiled kernel) batched over 64 trajectories on every core and on one thread, and for a single
trajectory, and of a plain numpy loop doing ``F @ P @ F.T + Q`` (dense 21×21, one trajectory at a
time) on the same number of steps, measured in the same run; then the issue's targets beside them
(≥ 600 000 steps/s on the idle 2-core machine, ≥ 2× the plain loop). The first line is this
process's first forecast call: the kernel's compile time when numba's cache is cold.
Run: ``.venv/bin/python bench/bench_forecast.py``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.estimation.forecast import Forecaster
from imu_ipp_ros.core.estimation.forecast_threads import available_threads
from imu_ipp_ros.core.estimation.imu import ImuNoise
from imu_ipp_ros.core.estimation.sensors import RangeSensor
from imu_ipp_ros.core.trajectories.trajectory import Trajectory

RATE_HZ = 20.0
STEPS = 200
REPEATS = 5


def planned_trajectory(rng: np.random.Generator, n: int) -> Trajectory:
    """A smooth excited trajectory near the origin, sampled at 20 Hz (n samples)."""
    t = np.arange(n) / RATE_HZ
    amp = rng.uniform(0.1, 0.3, 3)
    freq = rng.uniform(0.5, 1.5, 3)
    tt = t[:, None]
    p = amp * np.sin(freq * tt)
    v = amp * freq * np.cos(freq * tt)
    a = -amp * freq**2 * np.sin(freq * tt)
    phi = 0.5 * np.sin(freq * tt + 1.0)
    dphi = 0.5 * freq * np.cos(freq * tt + 1.0)
    omega = np.einsum("nij,nj->ni", so3.right_jacobian(phi), dphi)
    return Trajectory(t, p, v, a, so3.exp(phi), omega)


def interleaved_best(
    cases: dict[str, Callable[[], object]], repeats: int = REPEATS
) -> dict[str, tuple[float, float]]:
    """Best wall and CPU time [s] of each case over ``repeats`` rounds, the cases alternating within
    a round (so a load change on the shared machine hits every case alike). CPU time (this
    process only) is the steadier figure when other jobs share the cores."""
    best = dict.fromkeys(cases, (np.inf, np.inf))
    for _ in range(repeats):
        for name, fn in cases.items():
            wall, cpu = time.perf_counter(), time.process_time()
            fn()
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            best[name] = (min(best[name][0], wall), min(best[name][1], cpu))
    return best


def main() -> None:
    rng = np.random.default_rng(0)
    # Six landmarks around the workspace, all within the 10 m maximum range.
    angles = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    landmarks = np.stack([2 * np.cos(angles), 2 * np.sin(angles), 0.5 * np.ones(6)], axis=1)
    sensor = RangeSensor(landmarks, noise_std=0.02, max_range=10.0)
    forecaster = Forecaster(ImuNoise(), [sensor])
    serial = Forecaster(ImuNoise(), [sensor], threads=1)
    P0 = np.diag(np.full(21, 1e-2))
    extrinsics = (np.array([0.05, 0.0, 0.02]), np.eye(3))

    trajs = {batch: [planned_trajectory(rng, STEPS + 1) for _ in range(batch)] for batch in (64, 1)}
    wall, cpu = time.perf_counter(), time.process_time()
    forecaster.forecast(P0, trajs[1], extrinsics=extrinsics)
    print(
        f"first forecast call of this process (compile on a cold numba cache, else load): "
        f"{time.perf_counter() - wall:.2f} s wall, {time.process_time() - cpu:.2f} s CPU"
    )
    for batch, group in trajs.items():
        assert forecaster.forecast(P0, group, extrinsics=extrinsics).steps == batch * STEPS
    threads = forecaster.threads

    # Baseline: dense F @ P @ F.T + Q, one 21x21 step at a time, as many steps as batch 64.
    F = np.eye(21) + 1e-3 * rng.standard_normal((21, 21))
    Q = np.diag(np.full(21, 1e-6))
    n_plain = 64 * STEPS

    def plain() -> None:
        P = P0.copy()
        for _ in range(n_plain):
            P = F @ P @ F.T + Q

    many = f"forecast, batch 64, {threads} thr"
    best = interleaved_best(
        {
            many: lambda: forecaster.forecast(P0, trajs[64], extrinsics=extrinsics),
            "forecast, batch 64, 1 thr": lambda: serial.forecast(
                P0, trajs[64], extrinsics=extrinsics
            ),
            "forecast, batch 1": lambda: forecaster.forecast(P0, trajs[1], extrinsics=extrinsics),
            "plain numpy F @ P @ F.T + Q": plain,
        }
    )
    steps = {many: 64 * STEPS, "forecast, batch 64, 1 thr": 64 * STEPS, "forecast, batch 1": STEPS}
    steps["plain numpy F @ P @ F.T + Q"] = n_plain
    plain_wall, plain_cpu = (n_plain / t for t in best["plain numpy F @ P @ F.T + Q"])
    print(f"{'case':<30}{'steps/s':>12}{'x plain':>9}{'CPU steps/s':>14}{'x plain':>9}")
    for name, (wall, cpu) in best.items():
        rate, cpu_rate = steps[name] / wall, steps[name] / cpu
        print(
            f"{name:<30}{rate:>12,.0f}{rate / plain_wall:>9.2f}"
            f"{cpu_rate:>14,.0f}{cpu_rate / plain_cpu:>9.2f}"
        )
    print("(forecast step = predict + one range update with 6 landmarks in range, 21-dim state)")
    rate = 64 * STEPS / best[many][0]
    print(
        f"target: batch 64 >= 600,000 steps/s (idle 2-core machine) and >= 2x plain: "
        f"{rate:,.0f} steps/s, {rate / plain_wall:.2f}x plain, on {threads} of "
        f"{available_threads()} threads"
    )


if __name__ == "__main__":
    main()
