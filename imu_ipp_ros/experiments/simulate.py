"""One Monte Carlo run of the free-flying 6-DoF simulation (paper §Results).

A run of method ``m`` with index ``i``:

1. draws its truth from the per-run streams (:mod:`.streams`, shared by every method): the initial
   biases and their random walk (eqs. 8–9) on the whole IMU time grid, the IMU white noise, the
   range noise and the filter's initial estimation error;
2. flies the identical prior exploration trajectory (:func:`.methods.prior_trajectory`) with the ESKF running
   on the simulated IMU (eqs. 3–4) and range measurements to the known landmarks (the map);
3. from the prior's end, plans with method ``m`` from the filter's covariance, executes the plan
   (perfect tracking: the executed motion is the planned one), keeps the ESKF running on the
   measurements along it, and replans when the plan runs out, until the run's duration;
4. records ‖r̂ − r‖, ‖b̂_f − b_f‖ and ‖b̂_w − b_w‖ over time, the NEES of the position and bias
   blocks (:mod:`.consistency`), the bias uncertainty ``δ`` and when it crossed ``λ``, the share of
   range epochs of the planned part that had a landmark in reach, and, in a study whose greedy
   methods differ in their cost, at which decisions the costs chose differently
   (:mod:`.diagnostics`).

The measurements are the paper's models evaluated on pre-drawn streams — ``f̃ = R_WIᵀ(a − g) + b_f +
η_f`` and ``ω̃ = ω + b_ω + η_ω`` at the grid times ``k / rate`` — so that run ``i`` of every method
sees the same biases and the same noise samples at the same instants, whatever its trajectory.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..core import so3
from ..core.checks import Array
from ..core.errors import EstimationError, ExperimentError, PlanningError
from ..core.estimation.eskf import ESKF, NominalState
from ..core.estimation.sensors import Measurement
from ..core.estimation.state import ATTITUDE, BIAS, POSITION, VELOCITY
from ..core.planning.cost import bias_uncertainty
from ..core.trajectories.trajectory import GRAVITY_W, KinematicState, Trajectory
from .config import ExperimentConfig
from .consistency import plannable_covariance, step_nees
from .diagnostics import DecisionLog, lambda_crossing_s
from .methods import (
    filter_noise,
    imu_step_noise_std,
    initial_covariance,
    prior_map,
    prior_trajectory,
    range_sensor,
)
from .planners import compared_costs, method_planner
from .streams import run_generator

__all__ = ["RunNoise", "RunSimulator", "draw_run_noise", "simulate_run"]


@dataclass(frozen=True)
class RunNoise:
    """The truth and noise of one run on the IMU grid ``t_k = k / rate``, k = 0..N.

    Attributes:
        rate_hz: IMU rate [Hz].
        accel_bias: true accelerometer bias, (N+1, 3) [m/s^2].
        gyro_bias: true gyroscope bias, (N+1, 3) [rad/s].
        accel_noise: accelerometer white noise, (N+1, 3) [m/s^2].
        gyro_noise: gyroscope white noise, (N+1, 3) [rad/s].
        range_noise: range noise per landmark, (N+1, L) [m].
        init_error: the filter's initial error ``(δr, δv, δθ)``, (9,) [m, m/s, rad].
    """

    rate_hz: float
    accel_bias: Array
    gyro_bias: Array
    accel_noise: Array
    gyro_noise: Array
    range_noise: Array
    init_error: Array

    @property
    def steps(self) -> int:
        """N, the number of filter steps of the run."""
        return int(self.accel_bias.shape[0] - 1)


def draw_run_noise(config: ExperimentConfig, seed: int, run_index: int) -> RunNoise:
    """Draw run ``run_index``'s truth and noise from its streams (method-independent)."""
    rate = config.sensors.imu_rate_hz
    n = round(config.study.duration_s * rate)
    dt = 1.0 / rate
    truth = run_generator(seed, run_index, "truth")
    tc = config.truth
    b_f0 = truth.normal(0.0, tc.accel_bias_std, 3)
    b_w0 = truth.normal(0.0, tc.gyro_bias_std, 3)
    walk_f = truth.standard_normal((n + 1, 3)) * (tc.accel_bias_rw_std * np.sqrt(dt))
    walk_w = truth.standard_normal((n + 1, 3)) * (tc.gyro_bias_rw_std * np.sqrt(dt))
    walk_f[0] = walk_w[0] = 0.0
    pc = config.prior
    init_std = np.repeat([pc.position_std, pc.velocity_std, pc.attitude_std], 3)
    init_error = truth.standard_normal(9) * init_std
    imu = run_generator(seed, run_index, "imu_noise")
    accel_std, gyro_std = imu_step_noise_std(config)
    accel_noise = imu.standard_normal((n + 1, 3)) * accel_std
    gyro_noise = imu.standard_normal((n + 1, 3)) * gyro_std
    ranges = run_generator(seed, run_index, "range_noise")
    n_landmarks = len(prior_map(config))
    range_noise = ranges.standard_normal((n + 1, n_landmarks)) * config.sensors.range_noise_std
    return RunNoise(
        rate_hz=rate,
        accel_bias=b_f0 + np.cumsum(walk_f, axis=0),
        gyro_bias=b_w0 + np.cumsum(walk_w, axis=0),
        accel_noise=accel_noise,
        gyro_noise=gyro_noise,
        range_noise=range_noise,
        init_error=init_error,
    )


class RunSimulator:
    """Executes trajectories on the truth of one run, with the ESKF following on the measurements.

    Args:
        config: the study configuration.
        noise: the run's truth and noise (:func:`draw_run_noise`).
        start: the true kinematic state at ``t = 0``.
    """

    def __init__(self, config: ExperimentConfig, noise: RunNoise, start: KinematicState) -> None:
        self.config = config
        self.noise = noise
        self.sensor = range_sensor(config)
        self.lever_arm = np.asarray(config.sensors.lever_arm_m)
        self.rate_hz = noise.rate_hz
        n = noise.steps
        self.record_every = max(1, round(self.rate_hz / config.study.record_rate_hz))
        self.position_error = np.zeros(n + 1)
        self.accel_bias_error = np.zeros(n + 1)
        self.gyro_bias_error = np.zeros(n + 1)
        # δ of the cost (every step: the λ crossing), NEES of the position and bias blocks (on the
        # record grid only: a Cholesky each).
        self.bias_uncertainty = np.zeros(n + 1)
        self.position_nees = np.full(n + 1, np.nan)
        self.bias_nees = np.full(n + 1, np.nan)
        self.range_epochs = 0
        self.range_updates = 0
        self.failed_updates = 0
        e = noise.init_error
        state = NominalState(
            r=start.p + e[POSITION],
            v=start.v + e[VELOCITY],
            R=start.R @ so3.exp(e[ATTITUDE]),
            c=self.lever_arm,
        )
        accel0, gyro0 = self._imu(np.array([0]), start.R[None], start.a[None], start.omega[None])
        self.filter = ESKF(
            state,
            initial_covariance(config),
            filter_noise(config),
            imu0=(accel0[0], gyro0[0]),
        )
        self._record(0, start.p)
        self.k = 0

    @property
    def done(self) -> bool:
        """Whether the run's last grid time has been reached."""
        return self.k >= self.noise.steps

    @property
    def t(self) -> float:
        """Time of the last filter step [s]."""
        return self.k / self.rate_hz

    def _imu(self, ks: NDArray[np.int_], R: Array, a: Array, omega: Array) -> tuple[Array, Array]:
        """Accelerometer and gyroscope readings at grid indices ``ks`` (eqs. 3–4)."""
        f = np.einsum("nji,nj->ni", R, a - GRAVITY_W)
        nz = self.noise
        return f + nz.accel_bias[ks] + nz.accel_noise[ks], omega + nz.gyro_bias[ks] + nz.gyro_noise[
            ks
        ]

    def _record(self, k: int, p_true: Array) -> None:
        state, P = self.filter.state, self.filter.P
        e_r = state.r - p_true
        e_b = np.concatenate(
            [state.b_f - self.noise.accel_bias[k], state.b_w - self.noise.gyro_bias[k]]
        )
        self.position_error[k] = np.linalg.norm(e_r)
        self.accel_bias_error[k] = np.linalg.norm(e_b[:3])
        self.gyro_bias_error[k] = np.linalg.norm(e_b[3:])
        self.bias_uncertainty[k] = bias_uncertainty(P, self.config.cost.delta)[0]
        if k % self.record_every == 0 or k == self.noise.steps:
            self.position_nees[k] = step_nees(e_r, P[POSITION, POSITION])
            self.bias_nees[k] = step_nees(e_b, P[BIAS, BIAS])

    def execute(self, traj: Trajectory) -> None:
        """Fly ``traj`` from the current time to its end (or the run's end), filtering along it.

        Raises:
            ExperimentError: when ``traj`` does not start at the current time.
        """
        if abs(traj.t_start - self.t) > 1e-6:
            raise ExperimentError(
                f"a trajectory starting at {traj.t_start:.6f} s cannot continue the run at "
                f"{self.t:.6f} s"
            )
        k_end = min(self.noise.steps, int(np.floor(traj.t_end * self.rate_hz + 1e-6)))
        if k_end <= self.k:
            return
        ks = np.arange(self.k + 1, k_end + 1)
        truth = traj.evaluate(np.clip(ks / self.rate_hz, traj.t_start, traj.t_end))
        accel, gyro = self._imu(ks, truth.R, truth.a, truth.omega)
        ranges, _, visible = self.sensor.model(truth.p, truth.R, self.lever_arm, np.eye(3))
        noisy = ranges[..., 0] + self.noise.range_noise[ks]
        every = self.config.sensors.range_every
        dt = 1.0 / self.rate_hz
        ids = self.sensor.ids
        for j in self.filter.predict_each(accel, gyro, dt):
            k = ks[j]
            seen = visible[j]
            if k % every == 0:
                self.range_epochs += 1
                if seen.any():
                    self._update(Measurement(ids[seen], noisy[j, seen]))
            self._record(int(k), truth.p[j])
        self.k = k_end

    def _update(self, measurement: Measurement) -> None:
        """A range update; one the filter refuses because its covariance is no longer positive
        definite (a diverged filter) is skipped and counted, so the run goes on and is flagged
        (``failed_updates``) instead of stopping the study."""
        try:
            self.filter.update(self.sensor, measurement)
        except EstimationError:
            self.failed_updates += 1
            return
        self.range_updates += 1

    def series(self) -> dict[str, list[float]]:
        """The recorded series on the record grid (every ``record_every`` steps, end included):
        the error norms, the NEES of the position and bias blocks and ``δ``."""
        idx = np.arange(0, self.noise.steps + 1, self.record_every)
        if idx[-1] != self.noise.steps:
            idx = np.append(idx, self.noise.steps)
        return {
            "t": (idx / self.rate_hz).tolist(),
            "position_error_m": self.position_error[idx].tolist(),
            "accel_bias_error": self.accel_bias_error[idx].tolist(),
            "gyro_bias_error": self.gyro_bias_error[idx].tolist(),
            "position_nees": self.position_nees[idx].tolist(),
            "bias_nees": self.bias_nees[idx].tolist(),
            "bias_uncertainty": self.bias_uncertainty[idx].tolist(),
        }

    def lambda_crossing_s(self, plan_start_s: float) -> float | None:
        """When (after ``plan_start_s``) the filter's ``δ`` first fell below ``λ`` [s], at the
        filter rate; ``None`` if it never did."""
        t = np.arange(self.noise.steps + 1) / self.rate_hz
        return lambda_crossing_s(t, self.bias_uncertainty, self.config.cost.threshold, plan_start_s)


def _hold(state: KinematicState, t_end: float, rate_hz: float) -> Trajectory:
    """At rest at ``state``'s pose from its time to ``t_end`` (at least one sample interval)."""
    n = max(1, math.ceil((t_end - state.t) * rate_hz - 1e-9))
    t = state.t + np.arange(n + 1) / rate_hz
    zeros = np.zeros((n + 1, 3))
    p = np.repeat(state.p[None], n + 1, axis=0)
    return Trajectory(t, p, zeros, zeros, np.repeat(state.R[None], n + 1, axis=0), zeros)


def simulate_run(
    config: ExperimentConfig,
    method: str,
    run_index: int,
    seed: int,
    shared_path: Trajectory | None = None,
) -> dict[str, Any]:
    """Simulate run ``run_index`` of ``method`` and return its record (see :mod:`.metrics`).

    Raises:
        ExperimentError: for an unknown method; estimation errors of the filter propagate.
    """
    started, cpu_started = time.perf_counter(), time.process_time()
    costs = compared_costs(config)
    log = DecisionLog(costs) if costs is not None else None
    plan = method_planner(config, method, seed, run_index, shared_path, decision_log=log)
    noise = draw_run_noise(config, seed, run_index)
    prior = prior_trajectory(config.prior, config.connector.rate_hz)
    sim = RunSimulator(config, noise, prior.state_at(0))
    sim.execute(prior)
    plan_start = sim.t
    prior_epochs, prior_updates = sim.range_epochs, sim.range_updates
    state = prior.final_state
    executed: list[Trajectory] = []
    calls = repaired_plans = 0
    while not sim.done:
        P, repaired = plannable_covariance(sim.filter.P)
        repaired_plans += repaired
        try:
            traj = plan(state, P)
        except (EstimationError, PlanningError):
            if not repaired:
                raise
            # A filter so far gone that even the repaired covariance cannot be forecast: the
            # planner has nothing to plan from, so the vehicle holds its pose to the run's end
            # (the run is flagged diverged through repaired_plans).
            traj = _hold(state, config.study.duration_s, config.connector.rate_hz)
        calls += 1
        sim.execute(traj)
        executed.append(traj)
        state = traj.final_state
    record: dict[str, Any] = {
        "method": method,
        "run": run_index,
        "seed": seed,
        "plan_start_s": plan_start,
        **sim.series(),
        "filter_steps": noise.steps,
        "range_updates": sim.range_updates,
        "failed_updates": sim.failed_updates,
        "repaired_plans": repaired_plans,
        "planner_calls": calls,
        "lambda_crossing_s": sim.lambda_crossing_s(plan_start),
    }
    epochs = sim.range_epochs - prior_epochs
    record["aided_fraction"] = (sim.range_updates - prior_updates) / epochs if epochs else None
    if log is not None and log.picks:
        record["decisions"] = log.record()
    flown = Trajectory.concatenate(executed)
    keep = flown.t <= config.study.duration_s + 1e-9
    accel = flown.a[keep]
    record["accel_rms"] = np.sqrt(np.mean(accel**2, axis=0)).tolist()
    record["accel_peak"] = np.abs(accel).max(axis=0).tolist()
    if run_index == 0:
        record["accel_profile"] = {"t": flown.t[keep].tolist(), "a": accel.tolist()}
    record["wall_s"] = time.perf_counter() - started
    record["cpu_s"] = time.process_time() - cpu_started
    return record
