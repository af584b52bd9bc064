"""The error-state layout: the named slices tile the 21 indices in the documented order, and each
one is the block the ESKF's error injection applies to the matching nominal-state field."""

from __future__ import annotations

import numpy as np
import pytest

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.estimation import state
from imu_ipp_ros.core.estimation.eskf import ESKF, NominalState
from imu_ipp_ros.core.estimation.imu import ImuNoise
from imu_ipp_ros.core.estimation.pose_sensor import PoseSensor
from imu_ipp_ros.core.estimation.sensors import PinholeCamera, RangeSensor


def test_the_seven_blocks_tile_the_state_in_the_documented_order() -> None:
    """δr, δv, δθ, δb_f, δb_ω, δc, δz are consecutive 3-blocks covering 0..20 exactly once."""
    expected = [slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)]
    expected += [slice(15, 18), slice(18, 21)]
    assert list(state.BLOCKS) == expected
    assert state.indices(*state.BLOCKS) == tuple(range(21))
    assert state.STATE_DIM == 21
    assert state.indices(state.BIAS) == tuple(range(9, 15))
    assert state.indices(state.KINEMATICS) == tuple(range(9))
    assert state.indices(state.IMU_STATE) == tuple(range(15))


def test_the_noise_blocks_tile_the_twelve_noise_indices() -> None:
    """η_f, η_ω, Δb_f, Δb_ω are consecutive 3-blocks; white noise first, then the walks."""
    blocks = (state.ACCEL_NOISE, state.GYRO_NOISE, state.ACCEL_BIAS_WALK, state.GYRO_BIAS_WALK)
    assert state.indices(*blocks) == tuple(range(state.NOISE_DIM))
    assert state.indices(state.WHITE_NOISE, state.BIAS_WALK) == tuple(range(12))
    assert state.indices(state.WHITE_NOISE) == tuple(range(6))


def test_sensor_columns_are_the_ones_their_jacobians_touch() -> None:
    """Range rows touch δr, δθ, δc; camera and pose rows also δz (the literal columns of before)."""
    assert RangeSensor(np.zeros((1, 3))).state_columns == (0, 1, 2, 6, 7, 8, 15, 16, 17)
    camera = PinholeCamera(np.array([[0.0, 0.0, 2.0]]))
    full = (0, 1, 2, 6, 7, 8, 15, 16, 17, 18, 19, 20)
    assert camera.state_columns == full
    assert PoseSensor(np.zeros(3), np.eye(3), np.eye(6)).state_columns == full


@pytest.mark.parametrize(
    ("block", "field", "rotation"),
    [
        (state.POSITION, "r", False),
        (state.VELOCITY, "v", False),
        (state.ATTITUDE, "R", True),
        (state.ACCEL_BIAS, "b_f", False),
        (state.GYRO_BIAS, "b_w", False),
        (state.EXTRINSIC_POSITION, "c", False),
        (state.EXTRINSIC_ROTATION, "R_IS", True),
    ],
)
def test_each_block_is_injected_into_its_nominal_field(
    block: slice, field: str, rotation: bool
) -> None:
    """A correction in one block changes exactly the named field (additively or as R Exp(δ))."""
    before = NominalState(
        r=np.array([0.1, 0.2, 0.3]),
        v=np.array([-0.1, 0.0, 0.4]),
        R=so3.exp([0.2, -0.1, 0.5]),
        b_f=np.array([0.01, 0.02, -0.03]),
        b_w=np.array([0.001, -0.002, 0.003]),
        c=np.array([0.05, 0.0, 0.02]),
        R_IS=so3.exp([0.0, 0.1, -0.2]),
    )
    kf = ESKF(before, np.eye(21) * 1e-2, ImuNoise())
    delta = np.array([0.03, -0.02, 0.01])
    dx = np.zeros(21)
    dx[block] = delta
    kf._inject(dx, kf.P)  # the update's last step, driven with a chosen correction
    after = kf.state
    for name in ("r", "v", "b_f", "b_w", "c", "R", "R_IS"):
        old, new = getattr(before, name), getattr(after, name)
        if name != field:
            np.testing.assert_allclose(new, old, atol=1e-15, err_msg=name)
        elif rotation:
            np.testing.assert_allclose(so3.log(old.T @ new), delta, atol=1e-12)
        else:
            np.testing.assert_allclose(new - old, delta, atol=1e-15)
