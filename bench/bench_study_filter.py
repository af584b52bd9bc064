"""The studies' own filter: one 20 Hz ESKF step with a range update every 4th, per reading and in
blocks.

A study run filters every simulated reading (7 800 steps for a 390 s run) with the full
:class:`~imu_ipp_ros.core.estimation.eskf.ESKF`. This prints the cost of a step fed one reading at
a time (``predict``) and fed as a block (``predict_each``, what ``RunSimulator.execute`` uses),
checks that both end in the same state and covariance to the bit, and prints a plain numpy
``F @ P @ F.T + Q`` loop of the same number of steps measured in the same run.
Run: ``.venv/bin/python bench/bench_study_filter.py``.
"""

from __future__ import annotations

import numpy as np
from bench_forecast import interleaved_best

from imu_ipp_ros.core.estimation.eskf import ESKF
from imu_ipp_ros.core.estimation.sensors import Measurement
from imu_ipp_ros.experiments.config import load_study_config
from imu_ipp_ros.experiments.methods import prior_trajectory, range_sensor
from imu_ipp_ros.experiments.simulate import RunSimulator, draw_run_noise

STEPS = 800
RANGE_EVERY = 4  # the studies' range_every


def main() -> None:
    cfg = load_study_config("rrt-vs-greedy", runs=1)
    prior = prior_trajectory(cfg.prior, cfg.connector.rate_hz)
    rng = np.random.default_rng(0)
    accel = np.array([0.0, 0.0, 9.81]) + rng.normal(0.0, 0.3, (STEPS, 3))
    gyro = rng.normal(0.0, 0.3, (STEPS, 3))
    dt = 1.0 / cfg.sensors.imu_rate_hz

    def fresh() -> ESKF:
        return RunSimulator(cfg, draw_run_noise(cfg, 7, 0), prior.state_at(0)).filter

    sensor = range_sensor(cfg)

    def range_update(kf: ESKF) -> None:
        """The beacons in reach, as the filter predicts them plus 1 cm."""
        s = kf.state
        z, _, seen = sensor.model(s.r[None], s.R[None], s.c, s.R_IS)
        kf.update(sensor, Measurement(sensor.ids[seen[0]], z[0, seen[0], 0] + 0.01))

    ends: dict[str, ESKF] = {}

    def one_by_one() -> None:
        kf = ends["predict"] = fresh()
        for j in range(STEPS):
            kf.predict(accel[j], gyro[j], dt)
            if j % RANGE_EVERY == RANGE_EVERY - 1:
                range_update(kf)

    def blocks() -> None:
        kf = ends["predict_each"] = fresh()
        for j in kf.predict_each(accel, gyro, dt):
            if j % RANGE_EVERY == RANGE_EVERY - 1:
                range_update(kf)

    F = np.eye(21) + 1e-3 * rng.standard_normal((21, 21))
    Q = np.diag(np.full(21, 1e-6))

    def plain() -> None:
        P = np.eye(21)
        for _ in range(STEPS):
            P = F @ P @ F.T + Q

    best = interleaved_best(
        {
            "predict, one reading a call": one_by_one,
            "predict_each, one block": blocks,
            "plain numpy F @ P @ F.T + Q": plain,
        }
    )
    a, b = ends["predict"], ends["predict_each"]
    same = np.array_equal(a.P, b.P) and np.array_equal(a.state.r, b.state.r)
    plain_wall = best["plain numpy F @ P @ F.T + Q"][0]
    print(f"{STEPS} steps of {dt:g} s, a range update every {RANGE_EVERY}th")
    print(f"{'case':<32}{'us/step':>10}{'CPU us/step':>13}{'x plain':>9}")
    for name, (wall, cpu) in best.items():
        print(
            f"{name:<32}{wall / STEPS * 1e6:>10.1f}{cpu / STEPS * 1e6:>13.1f}{wall / plain_wall:>9.1f}"
        )
    print(f"the same state and covariance to the bit: {same}")


if __name__ == "__main__":
    main()
