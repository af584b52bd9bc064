"""ros.conversions on hand-built messages: round trips and every rejection by its message."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, Imu, JointState, PointCloud2, PointField, Range
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import CovarianceError, InputError, NonFiniteError, TimestampError
from imu_ipp_ros.ros import conversions as conv

UR = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    A = rng.standard_normal((n, n))
    return A @ A.T + n * np.eye(n)


def _rot(rng: np.random.Generator) -> np.ndarray:
    return so3.exp(rng.standard_normal(3))


def _wire(msg: object) -> object:
    """Serialize and deserialize, so round trips go through the CDR encoding."""
    return deserialize_message(serialize_message(msg), type(msg))


def test_time_round_trips_through_nanoseconds_and_seconds() -> None:
    """ns -> Time -> ns is exact; seconds round to the nanosecond; bad times are rejected."""
    for ns in (0, 1, 999_999_999, 1_360_242_236_211_477_457):
        assert conv.time_to_ns(conv.time_from_ns(ns)) == ns
    assert conv.time_to_ns(conv.time_from_sec(47.58)) == 47_580_000_000
    with pytest.raises(TimestampError, match="outside builtin_interfaces/Time"):
        conv.time_from_ns(-1)
    with pytest.raises(NonFiniteError, match="time nan s is not finite"):
        conv.time_from_sec(math.nan)


def test_imu_round_trip_and_frame_check() -> None:
    """Imu values survive the wire; a leading slash in the frame is accepted; an unknown frame or a
    NaN reading is rejected by name."""
    rng = np.random.default_rng(1)
    a, w = rng.standard_normal(3), rng.standard_normal(3)
    msg = conv.imu_to_msg(12.5, a, w, "/imu", accel_cov=np.eye(3) * 0.01)
    s = conv.imu_from_msg(_wire(msg), frames=["imu"])  # type: ignore[arg-type]
    assert s.t == 12.5 and s.frame_id == "imu"
    np.testing.assert_array_equal(s.accel, a)
    np.testing.assert_array_equal(s.gyro, w)
    assert msg.orientation_covariance[0] == -1.0
    with pytest.raises(
        InputError,
        match=r"imu header.frame_id '/imu' is an unknown frame \(expected one of \['camera'\]\)",
    ):
        conv.imu_from_msg(msg, frames=["camera"])
    msg.angular_velocity.y = math.nan
    with pytest.raises(NonFiniteError, match="imu angular_velocity contains NaN"):
        conv.imu_from_msg(msg)


def test_biases_round_trip_in_rovio_convention() -> None:
    """Bias message: linear_acceleration = accel bias, angular_velocity = gyro bias, covariance
    fields = bias covariances, all recovered exactly."""
    rng = np.random.default_rng(2)
    b_f, b_w, P_bf, P_bw = (
        rng.standard_normal(3),
        rng.standard_normal(3),
        _spd(rng, 3),
        _spd(rng, 3),
    )
    msg = _wire(conv.biases_to_msg(3.0, b_f, b_w, P_bf, P_bw, "imu"))
    assert msg.linear_acceleration.x == b_f[0] and msg.angular_velocity.z == b_w[2]  # type: ignore[attr-defined]
    t, bf2, bw2, Pf2, Pw2 = conv.biases_from_msg(msg)  # type: ignore[arg-type]
    assert t == 3.0
    for x, y in ((bf2, b_f), (bw2, b_w), (Pf2, P_bf), (Pw2, P_bw)):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)


def test_odometry_round_trip_and_covariance_checks() -> None:
    """Pose, twist and both covariances survive the wire; an asymmetric or indefinite covariance,
    a non-unit quaternion and NaN are each rejected with a clear message."""
    rng = np.random.default_rng(3)
    p, R, v, w, P, Pt = (
        rng.standard_normal(3),
        _rot(rng),
        rng.standard_normal(3),
        rng.standard_normal(3),
        _spd(rng, 6),
        _spd(rng, 6),
    )
    msg = conv.odometry_to_msg(1.25, p, R, v, w, P, "world", "imu", Pt)
    o = conv.odometry_from_msg(_wire(msg), ["world"])  # type: ignore[arg-type]
    np.testing.assert_allclose(o.p, p, atol=1e-15)
    np.testing.assert_allclose(o.R, R, atol=1e-12)
    np.testing.assert_allclose(o.v, v, atol=1e-15)
    np.testing.assert_allclose(o.omega, w, atol=1e-15)
    np.testing.assert_allclose(o.P_pose, P, atol=1e-12)
    np.testing.assert_allclose(o.P_twist, Pt, atol=1e-12)
    assert (o.frame_id, o.child_frame_id, o.t) == ("world", "imu", 1.25)
    bad = _wire(msg)
    cov = np.array(bad.pose.covariance)  # type: ignore[attr-defined]
    cov[1] += 1.0
    bad.pose.covariance = cov  # type: ignore[attr-defined]
    with pytest.raises(CovarianceError, match="odometry pose covariance is not symmetric"):
        conv.odometry_from_msg(bad)  # type: ignore[arg-type]
    bad.pose.covariance = -np.eye(6).ravel()  # type: ignore[attr-defined]
    with pytest.raises(CovarianceError, match="not positive semi-definite: smallest eigenvalue -1"):
        conv.odometry_from_msg(bad)  # type: ignore[arg-type]
    w_ok = msg.pose.pose.orientation.w
    msg.pose.pose.orientation.w = 2.0
    with pytest.raises(InputError, match="odometry orientation: quaternion norm"):
        conv.odometry_from_msg(msg)
    msg.pose.pose.orientation.w = w_ok
    msg.twist.twist.linear.x = math.inf
    with pytest.raises(NonFiniteError, match="odometry linear velocity"):
        conv.odometry_from_msg(Odometry(pose=msg.pose, twist=msg.twist))


def test_pose_with_covariance_round_trip_and_singular_covariance() -> None:
    """A pose measurement survives the wire; a zero covariance (cannot weight an update) is
    rejected."""
    rng = np.random.default_rng(4)
    p, R, P = rng.standard_normal(3), _rot(rng), _spd(rng, 6)
    m = conv.pose_from_msg(_wire(conv.pose_to_msg(2.0, p, R, P, "world")), ["world"])  # type: ignore[arg-type]
    np.testing.assert_allclose(m.p, p, atol=1e-15)
    np.testing.assert_allclose(m.R, R, atol=1e-12)
    np.testing.assert_allclose(m.P, P, atol=1e-12)
    with pytest.raises(CovarianceError, match="pose covariance is singular"):
        conv.pose_from_msg(PoseWithCovarianceStamped())


def test_range_encoding_carries_the_landmark_id() -> None:
    """Range to landmark 17 round trips; a frame that is not landmark_<id>, NaN and out-of-limits
    ranges are rejected."""
    m = conv.range_from_msg(_wire(conv.range_to_msg(4.0, 17, 2.5, max_range=10.0)))  # type: ignore[arg-type]
    assert (m.t, m.landmark_id, m.distance) == (4.0, 17, 2.5)
    msg = conv.range_to_msg(4.0, 17, 2.5, max_range=2.0)
    with pytest.raises(InputError, match=r"range 2.5 m to landmark 17 is outside \[0.0, 2.0\] m"):
        conv.range_from_msg(msg)
    with pytest.raises(InputError, match=r"range header\.frame_id 'sonar' is not 'landmark_<id>'"):
        conv.range_from_msg(Range(header=msg.header.__class__(frame_id="sonar")))
    msg.range = math.nan
    with pytest.raises(NonFiniteError, match="range to landmark 17 is nan"):
        conv.range_from_msg(msg)


def test_joint_state_reorders_and_reports_missing_joints() -> None:
    """JointState in any order is returned in the requested order; a missing joint is named."""
    q = np.arange(6) * 0.1
    msg = conv.joint_state_to_msg(1.0, UR, q, qd=-q)
    shuffled = JointState(
        header=msg.header, name=UR[::-1], position=q[::-1].tolist(), velocity=(-q[::-1]).tolist()
    )
    s = conv.joint_state_from_msg(_wire(shuffled), UR)  # type: ignore[arg-type]
    np.testing.assert_array_equal(s.q, q)
    np.testing.assert_array_equal(s.qd, -q)  # type: ignore[arg-type]
    partial = JointState(name=UR[:5], position=q[:5].tolist())
    with pytest.raises(InputError, match=r"joint_states is missing joints \['wrist_3_joint'\]"):
        conv.joint_state_from_msg(partial, UR)


def test_joint_trajectory_round_trip_and_time_checks() -> None:
    """Times, positions, velocities and accelerations survive the wire to 1 ns; non-increasing
    times and NaN are rejected."""
    rng = np.random.default_rng(5)
    t = np.array([0.0, 0.008, 0.5, 1.25])
    q, qd, qdd = (rng.standard_normal((4, 6)) for _ in range(3))
    names, t2, q2, qd2, qdd2 = conv.joint_trajectory_from_msg(
        _wire(conv.joint_trajectory_to_msg(UR, t, q, qd, qdd))
    )  # type: ignore[arg-type]
    assert names == UR
    np.testing.assert_allclose(t2, t, atol=1e-9)
    for a, b in ((q2, q), (qd2, qd), (qdd2, qdd)):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(TimestampError, match="strictly increasing"):
        conv.joint_trajectory_to_msg(UR, [0.0, 0.5, 0.5, 1.0], q, qd, qdd)
    q[2, 3] = math.nan
    with pytest.raises(NonFiniteError, match="positions contains NaN"):
        conv.joint_trajectory_to_msg(UR, t, q, qd, qdd)
    with pytest.raises(InputError, match=r"velocities must have shape \(4, 6\)"):
        conv.joint_trajectory_to_msg(UR, t, qd, qd[:, :5], qdd)


def test_path_round_trip() -> None:
    """A path of poses survives the wire (positions exact, rotations to 1e-12)."""
    rng = np.random.default_rng(6)
    t = np.linspace(0.0, 1.0, 5)
    p = rng.standard_normal((5, 3))
    R = np.stack([_rot(rng) for _ in range(5)])
    t2, p2, R2 = conv.path_from_msg(_wire(conv.path_to_msg(t, p, R, "base_link")))  # type: ignore[arg-type]
    np.testing.assert_allclose(t2, t, atol=1e-9)
    np.testing.assert_array_equal(p2, p)
    np.testing.assert_allclose(R2, R, atol=1e-12)


def test_point_cloud_float32_and_float64_layouts() -> None:
    """A float32 cloud round trips; a hand-built float64 cloud with padding and a NaN point is
    read field by field (NaN point dropped); a cloud without z is rejected."""
    rng = np.random.default_rng(7)
    pts = rng.standard_normal((10, 3))
    got = conv.cloud_to_points(_wire(conv.points_to_cloud(pts, "world")))  # type: ignore[arg-type]
    np.testing.assert_allclose(got, pts, rtol=1e-6, atol=1e-6)
    rec = np.zeros(3, dtype=[("x", "<f8"), ("y", "<f8"), ("pad", "<f4"), ("z", "<f8")])
    rec["x"], rec["y"], rec["z"] = [1.0, 2.0, math.nan], [3.0, 4.0, 0.0], [5.0, 6.0, 0.0]
    fields = [
        PointField(name="x", offset=0, datatype=PointField.FLOAT64, count=1),
        PointField(name="y", offset=8, datatype=PointField.FLOAT64, count=1),
        PointField(name="z", offset=20, datatype=PointField.FLOAT64, count=1),
    ]
    cloud = PointCloud2(
        height=1,
        width=3,
        fields=fields,
        point_step=28,
        row_step=84,
        data=rec.tobytes(),
        is_dense=False,
    )
    np.testing.assert_array_equal(conv.cloud_to_points(cloud), [[1.0, 3.0, 5.0], [2.0, 4.0, 6.0]])
    cloud.fields = fields[:2]
    with pytest.raises(InputError, match=r"point cloud lacks fields \['z'\]"):
        conv.cloud_to_points(cloud)


def test_camera_info_round_trip_and_uncalibrated_camera() -> None:
    """Intrinsics survive the wire; a zero K (uncalibrated driver) is rejected."""
    K = np.array([[600.0, 0.0, 320.0], [0.0, 610.0, 240.0], [0.0, 0.0, 1.0]])
    cam = conv.CameraIntrinsics(640, 480, K, np.zeros(5), "plumb_bob", "camera_color_optical_frame")
    got = conv.camera_info_from_msg(_wire(conv.camera_info_to_msg(cam)))  # type: ignore[arg-type]
    np.testing.assert_array_equal(got.K, K)
    assert (got.width, got.height, got.distortion_model) == (640, 480, "plumb_bob")
    with pytest.raises(InputError, match=r"camera_info K = .* is not calibrated"):
        conv.camera_info_from_msg(CameraInfo(width=640, height=480))


def test_full_covariance_layout_and_validation() -> None:
    """The 21×21 covariance is row-major with dims rows/cols and strides 441/21 and round trips
    exactly; a wrong layout, length or NaN is rejected."""
    rng = np.random.default_rng(8)
    P = _spd(rng, 21)
    msg = _wire(conv.covariance_to_msg(P))
    dims = [(d.label, d.size, d.stride) for d in msg.layout.dim]  # type: ignore[attr-defined]
    assert dims == [("rows", 21, 441), ("cols", 21, 21)]
    assert msg.data[1] == P[0, 1] and msg.data[21] == P[1, 0]  # type: ignore[attr-defined]
    np.testing.assert_array_equal(conv.covariance_from_msg(msg), 0.5 * (P + P.T))  # type: ignore[arg-type]
    wrong = Float64MultiArray(data=P.ravel().tolist())
    wrong.layout.dim = [
        MultiArrayDimension(label="cols", size=21, stride=441),
        MultiArrayDimension(label="rows", size=21, stride=21),
    ]
    with pytest.raises(InputError, match=r"covariance layout\.dim"):
        conv.covariance_from_msg(wrong)
    short = conv.covariance_to_msg(P)
    short.data = short.data[:-1]
    with pytest.raises(InputError, match="covariance has 440 values after offset 0, expected 441"):
        conv.covariance_from_msg(short)
    nan = conv.covariance_to_msg(P)
    nan.data[5] = math.nan
    with pytest.raises(NonFiniteError, match="covariance contains NaN"):
        conv.covariance_from_msg(nan)


def test_imu_message_from_conversions_is_a_valid_sensor_msgs_imu() -> None:
    """imu_to_msg builds a real sensor_msgs/Imu (not a look-alike) with a unit orientation."""
    msg = conv.imu_to_msg(0.0, np.zeros(3), np.zeros(3), "imu")
    assert isinstance(msg, Imu) and msg.orientation.w == 1.0
