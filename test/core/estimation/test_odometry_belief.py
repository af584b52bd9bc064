"""The covariance blocks an odometry gives, and the prior for the others."""

from __future__ import annotations

import numpy as np
import pytest
from odometry_estimate import Odometry

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import ConfigError
from imu_ipp_ros.core.estimation.odometry_belief import BeliefPrior, odometry_blocks
from imu_ipp_ros.core.estimation.state import (
    ATTITUDE,
    BIAS,
    EXTRINSIC_POSITION,
    EXTRINSIC_ROTATION,
    POSITION,
    VELOCITY,
)


def _odometry(rng: np.random.Generator, P_twist: np.ndarray | None = None) -> Odometry:
    A, B = rng.normal(size=(6, 6)), rng.normal(size=(6, 6))
    twist = B @ B.T if P_twist is None else P_twist
    return Odometry(0.0, np.zeros(3), so3.exp(rng.normal(size=3)), np.zeros(3), A @ A.T, twist)


def test_pose_blocks_and_the_velocity_rotated_into_the_world_frame() -> None:
    """(δr, δθ) and their cross term where the error state has them; the body-frame velocity
    covariance as R Σ Rᵀ (a velocity sample v_I maps to R v_I); extrinsics from the prior; biases
    left zero for the caller."""
    rng = np.random.default_rng(1)
    odom = _odometry(rng)
    prior = BeliefPrior(extrinsic_position_std=2e-3, extrinsic_rotation_std=3e-3)
    P = odometry_blocks(odom, prior)
    np.testing.assert_array_equal(P[POSITION, POSITION], odom.P_pose[:3, :3])
    np.testing.assert_array_equal(P[POSITION, ATTITUDE], odom.P_pose[:3, 3:])
    np.testing.assert_array_equal(P[ATTITUDE, ATTITUDE], odom.P_pose[3:, 3:])
    samples = rng.multivariate_normal(np.zeros(3), odom.P_twist[:3, :3], 200_000) @ odom.R.T
    np.testing.assert_allclose(P[VELOCITY, VELOCITY], np.cov(samples.T), atol=0.05 * np.abs(P[VELOCITY, VELOCITY]).max())  # fmt: skip
    np.testing.assert_allclose(P[EXTRINSIC_POSITION, EXTRINSIC_POSITION], np.eye(3) * 4e-6)
    np.testing.assert_allclose(P[EXTRINSIC_ROTATION, EXTRINSIC_ROTATION], np.eye(3) * 9e-6)
    assert not P[BIAS, :].any() and not P[:, BIAS].any()


def test_an_unknown_twist_covariance_takes_the_prior_velocity_std() -> None:
    """A twist covariance of zeros (ROS: unknown) gives velocity_std² on the velocity block."""
    odom = _odometry(np.random.default_rng(2), P_twist=np.zeros((6, 6)))
    P = odometry_blocks(odom, BeliefPrior(velocity_std=0.05))
    np.testing.assert_allclose(P[VELOCITY, VELOCITY], np.eye(3) * 0.0025)


def test_a_non_positive_prior_std_is_refused_by_name() -> None:
    """Each std must be finite and > 0, the floor >= 0 (the field's range is in the message)."""
    with pytest.raises(
        ConfigError, match=r"prior\.gyro_bias_std = 0\.0 is out of range: allowed \[1e-09, 10\]"
    ):
        BeliefPrior(gyro_bias_std=0.0)
    with pytest.raises(
        ConfigError, match=r"prior\.variance_floor = -1\.0 is out of range: allowed \[0"
    ):
        BeliefPrior(variance_floor=-1.0)
