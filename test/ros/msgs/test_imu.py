"""ros.msgs.imu: IMU samples and ROVIO-convention biases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sensor_msgs.msg import Imu

from imu_ipp_ros.core.errors import InputError, NonFiniteError
from imu_ipp_ros.ros import msgs

from .support import spd, wire


def test_imu_round_trip_and_frame_check() -> None:
    """Imu values survive the wire; a leading slash in the frame is accepted; an unknown frame or a
    NaN reading is rejected by name."""
    rng = np.random.default_rng(1)
    a, w = rng.standard_normal(3), rng.standard_normal(3)
    msg = msgs.imu_to_msg(12.5, a, w, "/imu", accel_cov=np.eye(3) * 0.01)
    s = msgs.imu_from_msg(wire(msg), frames=["imu"])  # type: ignore[arg-type]
    assert s.t == 12.5 and s.frame_id == "imu"
    np.testing.assert_array_equal(s.accel, a)
    np.testing.assert_array_equal(s.gyro, w)
    assert msg.orientation_covariance[0] == -1.0
    with pytest.raises(
        InputError,
        match=r"imu header.frame_id '/imu' is an unknown frame \(expected one of \['camera'\]\)",
    ):
        msgs.imu_from_msg(msg, frames=["camera"])
    msg.angular_velocity.y = math.nan
    with pytest.raises(NonFiniteError, match="imu angular_velocity contains NaN"):
        msgs.imu_from_msg(msg)


def test_biases_round_trip_in_rovio_convention() -> None:
    """Bias message: linear_acceleration = accel bias, angular_velocity = gyro bias, covariance
    fields = bias covariances, all recovered exactly."""
    rng = np.random.default_rng(2)
    b_f, b_w, P_bf, P_bw = (
        rng.standard_normal(3),
        rng.standard_normal(3),
        spd(rng, 3),
        spd(rng, 3),
    )
    msg = wire(msgs.biases_to_msg(3.0, b_f, b_w, P_bf, P_bw, "imu"))
    assert msg.linear_acceleration.x == b_f[0] and msg.angular_velocity.z == b_w[2]  # type: ignore[attr-defined]
    b = msgs.biases_from_msg(msg)  # type: ignore[arg-type]
    assert b.t == 3.0 and b.frame_id == "imu"
    for x, y in ((b.b_f, b_f), (b.b_w, b_w), (b.P_bf, P_bf), (b.P_bw, P_bw)):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)


def test_imu_message_from_conversions_is_a_valid_sensor_msgs_imu() -> None:
    """imu_to_msg builds a real sensor_msgs/Imu (not a look-alike) with a unit orientation."""
    msg = msgs.imu_to_msg(0.0, np.zeros(3), np.zeros(3), "imu")
    assert isinstance(msg, Imu) and msg.orientation.w == 1.0
