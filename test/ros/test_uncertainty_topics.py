"""The derived plot topics equal the trace and standard deviations of the covariance sent."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_typestore

from imu_ipp_ros.core.errors import BagError, CovarianceError
from imu_ipp_ros.ros import msgs as cv
from imu_ipp_ros.ros.topics import BIAS_TRACE as BIAS_TRACE_TOPIC
from imu_ipp_ros.ros.topics import POSITION_STD as POSITION_STD_TOPIC
from imu_ipp_ros.ros.uncertainty_topics import CHANNELS, uncertainty_messages

STORE = get_typestore(Stores.ROS2_JAZZY)


def test_bias_trace_and_position_std_of_a_covariance_message() -> None:
    """tr(P_b) is the sum of the 6 bias variances (indices 9..14), the std the square roots of
    the position variances; both decode with rosbags as their declared types."""
    rng = np.random.default_rng(8)
    A = rng.standard_normal((21, 21))
    P = A @ A.T + 21 * np.eye(21)
    out = dict(uncertainty_messages(serialize_message(cv.covariance_to_msg(P))))
    assert set(out) == set(CHANNELS) == {BIAS_TRACE_TOPIC, POSITION_STD_TOPIC}
    trace = STORE.deserialize_cdr(out[BIAS_TRACE_TOPIC], CHANNELS[BIAS_TRACE_TOPIC]).data
    std = STORE.deserialize_cdr(out[POSITION_STD_TOPIC], CHANNELS[POSITION_STD_TOPIC])
    assert trace == pytest.approx(sum(P[i, i] for i in range(9, 15)), rel=1e-15)
    np.testing.assert_allclose([std.x, std.y, std.z], np.sqrt([P[0, 0], P[1, 1], P[2, 2]]))


def test_a_bad_covariance_or_garbage_is_refused() -> None:
    """An indefinite matrix is the conversions' CovarianceError; bytes that are not a
    Float64MultiArray are a BagError."""
    msg = cv.covariance_to_msg(np.eye(21))
    msg.data[0] = -1.0
    with pytest.raises(CovarianceError):
        uncertainty_messages(serialize_message(msg))
    with pytest.raises(BagError, match="covariance does not decode"):
        uncertainty_messages(b"\x00\x01\x00\x00\x01")
