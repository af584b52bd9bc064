"""IMU model (eqs. 3-4, 8-9) and strapdown integration against a closed-form trajectory."""

from __future__ import annotations

import numpy as np
import pytest
from motions import LissajousTrajectory, still

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import ConfigError, TrajectoryError
from imu_ipp_ros.core.estimation.imu import ImuNoise, integrate_imu, simulate_imu
from imu_ipp_ros.core.trajectories.trajectory import GRAVITY_W

NOISE_FREE = ImuNoise(0.0, 0.0, 0.0, 0.0)


def test_noise_free_samples_are_specific_force_and_body_rate_plus_constant_bias() -> None:
    """With zero noise the readings equal Rᵀ(a - g) + b_f and ω + b_ω of the closed form."""
    traj = LissajousTrajectory(duration=2.0)
    b_f, b_w = np.array([0.1, -0.2, 0.05]), np.array([0.01, 0.0, -0.02])
    imu = simulate_imu(traj, NOISE_FREE, np.random.default_rng(0), accel_bias0=b_f, gyro_bias0=b_w)
    truth = traj.evaluate(imu.t)
    # Independent form: rotate (a - g) into I sample by sample.
    f = np.array([R.T @ (a - GRAVITY_W) for R, a in zip(truth.R, truth.a, strict=True)])
    np.testing.assert_allclose(imu.accel, f + b_f, atol=1e-12)
    np.testing.assert_allclose(imu.gyro, truth.omega + b_w, atol=1e-12)
    np.testing.assert_allclose(np.diff(imu.t), 1 / 200.0, atol=1e-12)
    assert len(imu) == 401


def test_white_noise_and_bias_random_walk_have_the_configured_statistics() -> None:
    """Per-sample noise stds are 0.0196 / 0.0017 and bias increments have std σ_rw √dt."""
    noise = ImuNoise(accel_bias_rw_std=1e-3, gyro_bias_rw_std=1e-4)
    imu = simulate_imu(still(100.0), noise, np.random.default_rng(1))
    resid_f = imu.accel - imu.accel_bias - np.array([0.0, 0.0, 9.81])
    resid_w = imu.gyro - imu.gyro_bias
    # 20 001 samples per axis: the std estimate is within ±2 % at > 4σ.
    np.testing.assert_allclose(resid_f.std(axis=0), 0.0196, rtol=0.03)
    np.testing.assert_allclose(resid_w.std(axis=0), 0.0017, rtol=0.03)
    dt = 1 / 200.0
    np.testing.assert_allclose(
        np.diff(imu.accel_bias, axis=0).std(axis=0), 1e-3 * dt**0.5, rtol=0.03
    )
    np.testing.assert_allclose(
        np.diff(imu.gyro_bias, axis=0).std(axis=0), 1e-4 * dt**0.5, rtol=0.03
    )


def _dead_reckoning_error(rate_hz: float, duration: float = 2.0) -> float:
    traj = LissajousTrajectory(duration=duration)
    imu = simulate_imu(traj, NOISE_FREE, np.random.default_rng(0), rate_hz=rate_hz)
    truth = traj.evaluate(imu.t)
    r, v, R = integrate_imu(imu.t, imu.accel, imu.gyro, truth.p[0], truth.v[0], truth.R[0])
    rot_err = np.linalg.norm(so3.log(np.swapaxes(truth.R, 1, 2) @ R), axis=1)
    return float(max(np.abs(r - truth.p).max(), np.abs(v - truth.v).max(), rot_err.max()))


def test_strapdown_recovers_the_trajectory_with_second_order_convergence() -> None:
    """Dead-reckoning the noise-free IMU tracks the closed form; log error vs log dt has slope 2."""
    rates = np.array([100.0, 200.0, 400.0, 800.0])
    errors = np.array([_dead_reckoning_error(rate) for rate in rates])
    slope = np.polyfit(np.log(1 / rates), np.log(errors), 1)[0]
    assert 1.8 < slope < 2.2, (slope, errors)
    assert errors[1] < 1e-3  # 200 Hz over 2 s of vigorous motion: below a millimetre


def test_noise_parameters_are_validated_by_name() -> None:
    """Negative or non-finite noise and a zero rate raise ConfigError naming the field."""
    with pytest.raises(
        ConfigError, match=r"accel_noise_std = -1.0 is out of range: allowed \[0, inf\)"
    ):
        ImuNoise(accel_noise_std=-1.0)
    with pytest.raises(ConfigError, match=r"gyro_bias_rw_std = nan is out of range"):
        ImuNoise(gyro_bias_rw_std=float("nan"))
    with pytest.raises(
        ConfigError, match=r"rate_hz = 0.0 is out of range: allowed \[0.001, inf\) \(.*\[Hz\]\)"
    ):
        ImuNoise(rate_hz=0.0)


def test_simulation_rejects_bad_biases_and_too_short_trajectories() -> None:
    """A (2,) bias and a trajectory shorter than one sample interval are rejected by message."""
    rng = np.random.default_rng(0)
    with pytest.raises(ConfigError, match=r"accel_bias0 must have shape \(3,\)"):
        simulate_imu(still(1.0), ImuNoise(), rng, accel_bias0=[0.0, 0.0])
    with pytest.raises(TrajectoryError, match="too short for one IMU interval at 200 Hz"):
        simulate_imu(still(0.001), ImuNoise(), rng)
