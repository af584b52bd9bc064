"""ros.msgs.camera: CameraInfo."""

from __future__ import annotations

import numpy as np
import pytest
from sensor_msgs.msg import CameraInfo

from imu_ipp_ros.core.errors import InputError
from imu_ipp_ros.ros import msgs

from .support import wire


def test_camera_info_round_trip_and_uncalibrated_camera() -> None:
    """Intrinsics survive the wire; a zero K (uncalibrated driver) is rejected."""
    K = np.array([[600.0, 0.0, 320.0], [0.0, 610.0, 240.0], [0.0, 0.0, 1.0]])
    cam = msgs.CameraIntrinsics(640, 480, K, np.zeros(5), "plumb_bob", "camera_color_optical_frame")
    got = msgs.camera_info_from_msg(wire(msgs.camera_info_to_msg(cam)))  # type: ignore[arg-type]
    np.testing.assert_array_equal(got.K, K)
    assert (got.width, got.height, got.distortion_model) == (640, 480, "plumb_bob")
    with pytest.raises(InputError, match=r"camera_info K = .* is not calibrated"):
        msgs.camera_info_from_msg(CameraInfo(width=640, height=480))
