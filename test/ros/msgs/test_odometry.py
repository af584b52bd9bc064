"""ros.msgs.odometry: odometry, poses with covariance and landmark ranges."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Range

from imu_ipp_ros.core.errors import CovarianceError, InputError, NonFiniteError
from imu_ipp_ros.ros import msgs

from .support import rotation, spd, wire


def test_odometry_round_trip_and_covariance_checks() -> None:
    """Pose, twist and both covariances survive the wire; an asymmetric or indefinite covariance,
    a non-unit quaternion and NaN are each rejected with a clear message."""
    rng = np.random.default_rng(3)
    p, R, v, w, P, Pt = (
        rng.standard_normal(3),
        rotation(rng),
        rng.standard_normal(3),
        rng.standard_normal(3),
        spd(rng, 6),
        spd(rng, 6),
    )
    msg = msgs.odometry_to_msg(1.25, p, R, v, w, P, "world", "imu", Pt)
    o = msgs.odometry_from_msg(wire(msg), ["world"])  # type: ignore[arg-type]
    np.testing.assert_allclose(o.p, p, atol=1e-15)
    np.testing.assert_allclose(o.R, R, atol=1e-12)
    np.testing.assert_allclose(o.v, v, atol=1e-15)
    np.testing.assert_allclose(o.omega, w, atol=1e-15)
    np.testing.assert_allclose(o.P_pose, P, atol=1e-12)
    np.testing.assert_allclose(o.P_twist, Pt, atol=1e-12)
    assert (o.frame_id, o.child_frame_id, o.t) == ("world", "imu", 1.25)
    bad = wire(msg)
    cov = np.array(bad.pose.covariance)  # type: ignore[attr-defined]
    cov[1] += 1.0
    bad.pose.covariance = cov  # type: ignore[attr-defined]
    with pytest.raises(CovarianceError, match="odometry pose covariance is not symmetric"):
        msgs.odometry_from_msg(bad)  # type: ignore[arg-type]
    bad.pose.covariance = -np.eye(6).ravel()  # type: ignore[attr-defined]
    with pytest.raises(CovarianceError, match="not positive semi-definite: smallest eigenvalue -1"):
        msgs.odometry_from_msg(bad)  # type: ignore[arg-type]
    w_ok = msg.pose.pose.orientation.w
    msg.pose.pose.orientation.w = 2.0
    with pytest.raises(InputError, match="odometry orientation: quaternion norm"):
        msgs.odometry_from_msg(msg)
    msg.pose.pose.orientation.w = w_ok
    msg.twist.twist.linear.x = math.inf
    with pytest.raises(NonFiniteError, match="odometry linear velocity"):
        msgs.odometry_from_msg(Odometry(pose=msg.pose, twist=msg.twist))


def test_pose_with_covariance_round_trip_and_singular_covariance() -> None:
    """A pose measurement survives the wire; a zero covariance (cannot weight an update) is
    rejected."""
    rng = np.random.default_rng(4)
    p, R, P = rng.standard_normal(3), rotation(rng), spd(rng, 6)
    m = msgs.pose_from_msg(wire(msgs.pose_to_msg(2.0, p, R, P, "world")), ["world"])  # type: ignore[arg-type]
    np.testing.assert_allclose(m.p, p, atol=1e-15)
    np.testing.assert_allclose(m.R, R, atol=1e-12)
    np.testing.assert_allclose(m.P, P, atol=1e-12)
    with pytest.raises(CovarianceError, match="pose covariance is singular"):
        msgs.pose_from_msg(PoseWithCovarianceStamped())


def test_range_encoding_carries_the_landmark_id() -> None:
    """Range to landmark 17 round trips; a frame that is not landmark_<id>, NaN and out-of-limits
    ranges are rejected."""
    m = msgs.range_from_msg(wire(msgs.range_to_msg(4.0, 17, 2.5, max_range=10.0)))  # type: ignore[arg-type]
    assert (m.t, m.landmark_id, m.distance) == (4.0, 17, 2.5)
    msg = msgs.range_to_msg(4.0, 17, 2.5, max_range=2.0)
    with pytest.raises(InputError, match=r"range 2.5 m to landmark 17 is outside \[0.0, 2.0\] m"):
        msgs.range_from_msg(msg)
    with pytest.raises(InputError, match=r"range header\.frame_id 'sonar' is not 'landmark_<id>'"):
        msgs.range_from_msg(Range(header=msg.header.__class__(frame_id="sonar")))
    msg.range = math.nan
    with pytest.raises(NonFiniteError, match="range to landmark 17 is nan"):
        msgs.range_from_msg(msg)
