"""The shadow bias filter (openvins profile): an ESKF on the raw IMU updated with odometry
positions, and its position-fix sensor."""

from __future__ import annotations

import numpy as np
import pytest
from odometry_estimate import Odometry

from imu_ipp_ros.core.arm.config import load_arm_settings
from imu_ipp_ros.core.arm.flange_sim import FlangeSimulator
from imu_ipp_ros.core.arm.joint_motion import JointMotion
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.config import config_path
from imu_ipp_ros.core.errors import ConfigError, InputError
from imu_ipp_ros.core.estimation.imu import ImuNoise
from imu_ipp_ros.core.estimation.odometry_belief import BeliefPrior
from imu_ipp_ros.core.estimation.shadow_bias import PositionFix, ShadowBiasFilter
from imu_ipp_ros.core.planning.scenario import load_scenario


def test_the_shadow_filter_learns_the_biases_from_imu_and_odometry_positions() -> None:
    """OpenVINS publishes no bias covariance: the shadow ESKF, fed the simulated IMU and the true
    positions as odometry, shrinks the accelerometer-bias std from the prior and its estimate lies
    within 3σ of the simulator's bias."""
    arm = UR5.from_config(load_arm_settings(config_path("arm.yaml")).arm)
    sc = load_scenario()
    b_f = np.array([0.05, -0.08, 0.06])
    sim = FlangeSimulator(arm, sc.imu, sc.sensors()[0], sc.extrinsics, np.random.default_rng(1), arm.home, accel_bias0=b_f)  # fmt: skip
    rng = np.random.default_rng(6)
    q = arm.home + np.vstack([np.zeros(6), rng.normal(0.0, 0.15, (7, 6))])
    sim.execute(JointMotion(1.0 + np.arange(8.0), q, np.zeros((8, 6)), np.zeros((8, 6))))
    shadow = ShadowBiasFilter(sc.imu, BeliefPrior(), position_std=0.002)
    noise = np.random.default_rng(7)
    while sim.t < 8.0:
        s = sim.step(sim.t + 0.04)
        assert s.imu is not None
        for k in range(len(s.imu)):
            shadow.add_imu(s.imu.t[k], s.imu.accel[k], s.imu.gyro[k])
        p = s.p + noise.normal(0.0, 0.002, 3)
        shadow.add_odometry(Odometry(s.t, p, s.R, np.zeros(3), np.eye(6) * 4e-6, np.zeros((6, 6))))
    assert shadow.filter is not None and shadow.P_bias is not None
    std = np.sqrt(np.diag(shadow.P_bias)[:3])
    assert np.all(std < 0.3 * BeliefPrior().accel_bias_std)
    assert np.all(np.abs(shadow.filter.state.b_f - sim.accel_bias) < 3 * std)


def test_the_filter_starts_at_the_first_odometry_with_the_prior_and_replays_later_imu() -> None:
    """Before any odometry there is no bias covariance; the first odometry starts the filter with
    the prior's bias stds, drops the buffered IMU samples older than it and predicts through the
    newer ones."""
    prior = BeliefPrior(accel_bias_std=0.2, gyro_bias_std=0.03)
    shadow = ShadowBiasFilter(ImuNoise(), prior)
    still = (np.array([0.0, 0.0, 9.81]), np.zeros(3))
    for t in (0.99, 1.0, 1.01, 1.02):
        shadow.add_imu(t, *still)
    assert shadow.P_bias is None
    shadow.add_odometry(Odometry(1.0, np.zeros(3), np.eye(3), np.zeros(3), np.eye(6) * 1e-4, np.zeros((6, 6))))  # fmt: skip
    assert shadow.filter is not None and shadow.filter.t == pytest.approx(1.02)
    P_bias = shadow.P_bias
    assert P_bias is not None
    np.testing.assert_allclose(np.diag(P_bias)[:3], 0.04, rtol=1e-3)  # 20 ms of bias random walk
    np.testing.assert_allclose(np.diag(P_bias)[3:], 9e-4, rtol=1e-3)


def test_position_fix_measures_the_position_with_an_identity_jacobian() -> None:
    """z = r for every axis, H = [I 0 ...] (the derivative of r), ids outside 0..2 are named."""
    fix = PositionFix(np.array([0.01, 0.02, 0.03]))
    r = np.array([[1.0, 2.0, 3.0]])
    z, H, visible = fix.model(r, np.eye(3)[None], np.zeros((1, 3)), np.eye(3)[None])
    np.testing.assert_array_equal(z[0, :, 0], r[0])
    expected = np.zeros((3, 21))
    expected[:, :3] = np.eye(3)
    np.testing.assert_array_equal(H[0, :, 0, :], expected)
    assert visible.all()
    np.testing.assert_allclose(fix.noise_var, [1e-4, 4e-4, 9e-4])
    with pytest.raises(InputError, match=r"position fix ids must be 0, 1, 2, got \[3\]"):
        fix.select(np.array([3]))


def test_a_non_positive_position_std_is_refused_by_name() -> None:
    """``shadow_position_std`` <= 0 cannot weight an update."""
    with pytest.raises(ConfigError, match=r"shadow_position_std must be > 0 \[m\], got 0\.0"):
        ShadowBiasFilter(ImuNoise(), BeliefPrior(), position_std=0.0)
