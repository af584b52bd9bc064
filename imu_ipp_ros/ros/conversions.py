"""Pure functions between ROS messages and numpy / core types, validating on the way in.

Every ``*_from_msg`` checks what a node must not trust: NaN/inf, array sizes, unit quaternions,
symmetric positive semi-definite covariances and (optionally) the frame id, and raises the matching
:mod:`imu_ipp_ros.core.errors` type (``NonFiniteError``, ``InputError``, ``CovarianceError``,
``TimestampError``) with a message naming the field and the value. Every ``*_to_msg`` builds a
complete message from float64 arrays. Nothing here keeps state or touches a node, so planner_node,
estimator_node and arm_sim_node share these and tests check them on hand-built messages.

Conventions (see ``../shared/DESIGN.md``):

- Time: ``builtin_interfaces/Time`` <-> int nanoseconds (:func:`time_to_ns`, :func:`time_from_ns`)
  or float seconds (:func:`time_to_sec`, :func:`time_from_sec`).
- Orientation ``R = R_WI`` (IMU/child frame -> world/parent frame); quaternions ``(x, y, z, w)``.
- Pose covariance (6×6, Odometry and PoseWithCovarianceStamped): position ``δr`` [m] then attitude
  ``δθ`` [rad], the attitude being the filter's right (body-frame) perturbation ``R = R̂ Exp(δθ)``.
- Odometry twist: linear velocity and angular velocity in the child (IMU) frame, as REP 105 says.
- Bias message (ROVIO convention, sensor_msgs/Imu): ``linear_acceleration`` = accelerometer bias
  [m/s^2], ``angular_velocity`` = gyroscope bias [rad/s], their covariance fields = the bias
  covariances; ``orientation_covariance[0] = -1`` (no orientation).
- Full covariance: std_msgs/Float64MultiArray, row-major, ``layout.dim = [rows (size n, stride n*n),
  cols (size n, stride n)]``, n = 21 for the error state ``δr, δv, δθ, δb_f, δb_w, δc, δz``.
- Range to a landmark: sensor_msgs/Range with ``header.frame_id = "landmark_<id>"`` (the landmark
  id; the sensor frame is fixed by the extrinsics), ``range`` [m]; ``min_range``/``max_range`` give
  the sensor's limits.
- Frame ids compare without a leading slash (bags hold both ``/imu`` and ``imu``).
"""

from __future__ import annotations

import array
import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import (
    Point,
    Pose,
    PoseStamped,
    PoseWithCovarianceStamped,
    Quaternion,
    Vector3,
)
from nav_msgs.msg import Odometry, Path
from numpy.typing import ArrayLike
from sensor_msgs.msg import CameraInfo, Imu, JointState, PointCloud2, PointField, Range
from std_msgs.msg import ColorRGBA, Float64MultiArray, Header, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from ..core import so3
from ..core.checks import Array, check_array, check_covariance
from ..core.errors import CovarianceError, InputError, NonFiniteError, TimestampError

__all__ = [
    "CameraIntrinsics",
    "ImuSample",
    "JointStateSample",
    "OdometryEstimate",
    "PoseMeasurement",
    "RangeMeasurement",
    "biases_from_msg",
    "biases_to_msg",
    "camera_info_from_msg",
    "camera_info_to_msg",
    "check_frame",
    "cloud_to_points",
    "covariance_from_msg",
    "covariance_to_msg",
    "imu_from_msg",
    "imu_to_msg",
    "joint_state_from_msg",
    "joint_state_to_msg",
    "joint_trajectory_from_msg",
    "joint_trajectory_to_msg",
    "message_covariance",
    "odometry_from_msg",
    "odometry_to_msg",
    "path_from_msg",
    "path_to_msg",
    "points_to_cloud",
    "pose_from_msg",
    "pose_to_msg",
    "range_from_msg",
    "range_to_msg",
    "time_from_ns",
    "time_from_sec",
    "time_to_ns",
    "time_to_sec",
    "tree_to_markers",
]

_COV_RTOL = (
    1e-6  # relative asymmetry / negative eigenvalue of a published covariance tolerated as rounding
)


# --- time ---------------------------------------------------------------------------------------
def time_to_ns(stamp: Time) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def time_from_ns(ns: int) -> Time:
    """Integer nanoseconds (>= 0) -> ``builtin_interfaces/Time``.

    Raises:
        TimestampError: ``ns`` is negative or beyond the int32 seconds range.
    """
    ns = int(ns)
    if ns < 0 or ns >= 2**31 * 1_000_000_000:
        raise TimestampError(f"time {ns} ns is outside builtin_interfaces/Time [0, 2^31 s)")
    sec, nanosec = divmod(ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def time_to_sec(stamp: Time) -> float:
    """``builtin_interfaces/Time`` -> float seconds [s]."""
    return time_to_ns(stamp) * 1e-9


def time_from_sec(t: float) -> Time:
    """Float seconds [s] (finite, >= 0) -> ``builtin_interfaces/Time`` (rounded to 1 ns)."""
    if not math.isfinite(t):
        raise NonFiniteError(f"time {t} s is not finite")
    return time_from_ns(round(t * 1e9))


def _header(t: float, frame_id: str) -> Header:
    return Header(stamp=time_from_sec(t), frame_id=frame_id)


def message_covariance(name: str, P: ArrayLike, n: int) -> Array:
    """A published covariance: semi-definite, with float32-grade rounding tolerated."""
    return check_covariance(name, P, n, definite=False, rtol=_COV_RTOL)


def check_frame(name: str, frame_id: str, expected: Collection[str] | None) -> str:
    """Check ``frame_id`` against the allowed frames (leading slashes ignored).

    Args:
        name: What the frame belongs to, for the message (e.g. ``"imu header.frame_id"``).
        frame_id: The frame id received.
        expected: Allowed frame ids; ``None`` accepts any.

    Returns:
        The frame id without a leading slash.

    Raises:
        InputError: The frame is not one of ``expected``.
    """
    frame = frame_id.lstrip("/")
    if expected is not None and frame not in {e.lstrip("/") for e in expected}:
        raise InputError(
            f"{name} '{frame_id}' is an unknown frame (expected one of {sorted(expected)})"
        )
    return frame


def _vec(v: Vector3 | Point) -> Array:
    return np.array([v.x, v.y, v.z], dtype=np.float64)


def _vector3(v: Array) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _quat_to_R(name: str, q: Quaternion) -> Array:
    try:
        return so3.matrix_from_quaternion([q.x, q.y, q.z, q.w])
    except InputError as err:
        raise InputError(f"{name}: {err}") from err


def _R_to_quat(R: ArrayLike) -> Quaternion:
    x, y, z, w = so3.quaternion_from_matrix(so3.check_rotation(R))
    return Quaternion(x=float(x), y=float(y), z=float(z), w=float(w))


def _pose(p: ArrayLike, R: ArrayLike) -> Pose:
    p = check_array("position", p, (3,))
    return Pose(
        position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])), orientation=_R_to_quat(R)
    )


def _cov_field(name: str, P: ArrayLike | None, n: int) -> Array:
    """Covariance for a message field; ``None`` -> zeros (ROS: "unknown")."""
    if P is None:
        return np.zeros(n * n)
    return message_covariance(name, P, n).ravel()


# --- Imu ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ImuSample:
    """One IMU message.

    Attributes:
        t: Stamp [s].
        accel: Specific force in the IMU frame [m/s^2], shape (3,).
        gyro: Angular velocity in the IMU frame [rad/s], shape (3,).
        frame_id: Frame id without leading slash.
    """

    t: float
    accel: Array
    gyro: Array
    frame_id: str


def imu_from_msg(msg: Imu, frames: Collection[str] | None = None) -> ImuSample:
    """sensor_msgs/Imu -> :class:`ImuSample` (orientation ignored).

    Raises:
        NonFiniteError: NaN/inf in the acceleration or angular velocity.
        InputError: ``header.frame_id`` not in ``frames``.
    """
    frame = check_frame("imu header.frame_id", msg.header.frame_id, frames)
    accel = check_array("imu linear_acceleration", _vec(msg.linear_acceleration))
    gyro = check_array("imu angular_velocity", _vec(msg.angular_velocity))
    return ImuSample(time_to_sec(msg.header.stamp), accel, gyro, frame)


def imu_to_msg(
    t: float,
    accel: ArrayLike,
    gyro: ArrayLike,
    frame_id: str,
    *,
    accel_cov: ArrayLike | None = None,
    gyro_cov: ArrayLike | None = None,
) -> Imu:
    """IMU sample -> sensor_msgs/Imu without orientation (``orientation_covariance[0] = -1``).

    Args:
        t: Stamp [s].
        accel: Specific force [m/s^2], shape (3,).
        gyro: Angular velocity [rad/s], shape (3,).
        frame_id: IMU frame.
        accel_cov: Accelerometer noise covariance [(m/s^2)^2], (3, 3); None = unknown (zeros).
        gyro_cov: Gyroscope noise covariance [(rad/s)^2], (3, 3); None = unknown (zeros).
    """
    msg = Imu(header=_header(t, frame_id))
    msg.linear_acceleration = _vector3(check_array("accel", accel, (3,)))
    msg.angular_velocity = _vector3(check_array("gyro", gyro, (3,)))
    msg.linear_acceleration_covariance = _cov_field("accel_cov", accel_cov, 3)
    msg.angular_velocity_covariance = _cov_field("gyro_cov", gyro_cov, 3)
    cov = np.zeros(9)
    cov[0] = -1.0
    msg.orientation_covariance = cov
    msg.orientation.w = 1.0
    return msg


def biases_to_msg(
    t: float, b_f: ArrayLike, b_w: ArrayLike, P_bf: ArrayLike, P_bw: ArrayLike, frame_id: str
) -> Imu:
    """IMU biases and their covariances -> sensor_msgs/Imu in ROVIO's convention (module doc)."""
    msg = imu_to_msg(t, b_f, b_w, frame_id, accel_cov=P_bf, gyro_cov=P_bw)
    return msg


def biases_from_msg(
    msg: Imu, frames: Collection[str] | None = None
) -> tuple[float, Array, Array, Array, Array]:
    """ROVIO-convention bias message -> ``(t [s], b_f (3,), b_w (3,), P_bf (3,3), P_bw (3,3))``.

    Raises:
        NonFiniteError, CovarianceError, InputError: bad values, covariances or frame.
    """
    sample = imu_from_msg(msg, frames)
    P_bf = message_covariance(
        "bias linear_acceleration_covariance",
        np.reshape(msg.linear_acceleration_covariance, (3, 3)),
        3,
    )
    P_bw = message_covariance(
        "bias angular_velocity_covariance", np.reshape(msg.angular_velocity_covariance, (3, 3)), 3
    )
    return sample.t, sample.accel, sample.gyro, P_bf, P_bw


# --- Odometry and poses -------------------------------------------------------------------------
@dataclass(frozen=True)
class OdometryEstimate:
    """A nav_msgs/Odometry as arrays.

    Attributes:
        t: Stamp [s].
        p: Position of the child frame in the parent (world) frame [m], (3,).
        R: Orientation ``R_WI``, (3, 3).
        v: Linear velocity in the child frame [m/s], (3,).
        omega: Angular velocity in the child frame [rad/s], (3,).
        P_pose: Covariance of (δr, δθ), (6, 6).
        P_twist: Covariance of (v, ω), (6, 6).
        frame_id: Parent (world) frame.
        child_frame_id: Child (IMU/body) frame.
    """

    t: float
    p: Array
    R: Array
    v: Array
    omega: Array
    P_pose: Array
    P_twist: Array
    frame_id: str
    child_frame_id: str


def odometry_to_msg(
    t: float,
    p: ArrayLike,
    R: ArrayLike,
    v: ArrayLike,
    omega: ArrayLike,
    P_pose: ArrayLike | None,
    frame_id: str,
    child_frame_id: str,
    P_twist: ArrayLike | None = None,
) -> Odometry:
    """State -> nav_msgs/Odometry; ``v`` and ``omega`` are in the child frame (REP 105).

    Args:
        t: Stamp [s].
        p: Position in ``frame_id`` [m], (3,).
        R: Orientation ``R_WI``, (3, 3).
        v: Linear velocity in the child frame [m/s], (3,).
        omega: Angular velocity in the child frame [rad/s], (3,).
        P_pose: Covariance of (δr, δθ), (6, 6); None = unknown (zeros).
        frame_id: Parent frame (world).
        child_frame_id: Child frame (IMU).
        P_twist: Covariance of (v, ω), (6, 6); None = unknown (zeros).
    """
    msg = Odometry(header=_header(t, frame_id), child_frame_id=child_frame_id)
    msg.pose.pose = _pose(p, R)
    msg.pose.covariance = _cov_field("odometry pose covariance", P_pose, 6)
    msg.twist.twist.linear = _vector3(check_array("velocity", v, (3,)))
    msg.twist.twist.angular = _vector3(check_array("angular velocity", omega, (3,)))
    msg.twist.covariance = _cov_field("odometry twist covariance", P_twist, 6)
    return msg


def odometry_from_msg(msg: Odometry, frames: Collection[str] | None = None) -> OdometryEstimate:
    """nav_msgs/Odometry -> :class:`OdometryEstimate`.

    Raises:
        NonFiniteError: NaN/inf anywhere in pose, twist or covariances.
        InputError: Non-unit quaternion, or ``header.frame_id`` not in ``frames``.
        CovarianceError: A covariance is not symmetric PSD.
    """
    frame = check_frame("odometry header.frame_id", msg.header.frame_id, frames)
    p = check_array("odometry position", _vec(msg.pose.pose.position))
    R = _quat_to_R("odometry orientation", msg.pose.pose.orientation)
    v = check_array("odometry linear velocity", _vec(msg.twist.twist.linear))
    w = check_array("odometry angular velocity", _vec(msg.twist.twist.angular))
    P_pose = message_covariance(
        "odometry pose covariance", np.reshape(msg.pose.covariance, (6, 6)), 6
    )
    P_twist = message_covariance(
        "odometry twist covariance", np.reshape(msg.twist.covariance, (6, 6)), 6
    )
    return OdometryEstimate(
        time_to_sec(msg.header.stamp),
        p,
        R,
        v,
        w,
        P_pose,
        P_twist,
        frame,
        msg.child_frame_id.lstrip("/"),
    )


@dataclass(frozen=True)
class PoseMeasurement:
    """A geometry_msgs/PoseWithCovarianceStamped as arrays.

    Attributes:
        t: Stamp [s].
        p: Position [m], (3,).
        R: Orientation, (3, 3).
        P: Covariance of (δr, δθ), (6, 6), positive definite.
        frame_id: Frame of the pose.
    """

    t: float
    p: Array
    R: Array
    P: Array
    frame_id: str


def pose_to_msg(
    t: float, p: ArrayLike, R: ArrayLike, P: ArrayLike, frame_id: str
) -> PoseWithCovarianceStamped:
    """Pose with covariance (δr, δθ), (6, 6) -> geometry_msgs/PoseWithCovarianceStamped."""
    msg = PoseWithCovarianceStamped(header=_header(t, frame_id))
    msg.pose.pose = _pose(p, R)
    msg.pose.covariance = _cov_field("pose covariance", P, 6)
    return msg


def pose_from_msg(
    msg: PoseWithCovarianceStamped, frames: Collection[str] | None = None
) -> PoseMeasurement:
    """geometry_msgs/PoseWithCovarianceStamped -> :class:`PoseMeasurement`.

    Raises:
        NonFiniteError, InputError, CovarianceError: as :func:`odometry_from_msg`; a measurement
            covariance must also be positive definite (a zero covariance cannot weight an update).
    """
    frame = check_frame("pose header.frame_id", msg.header.frame_id, frames)
    p = check_array("pose position", _vec(msg.pose.pose.position))
    R = _quat_to_R("pose orientation", msg.pose.pose.orientation)
    P = message_covariance("pose covariance", np.reshape(msg.pose.covariance, (6, 6)), 6)
    if float(np.linalg.eigvalsh(P)[0]) <= 0.0:
        raise CovarianceError(
            "pose covariance is singular: a measurement needs a positive definite covariance"
        )
    return PoseMeasurement(time_to_sec(msg.header.stamp), p, R, P, frame)


# --- Range --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RangeMeasurement:
    """A range to a known landmark.

    Attributes:
        t: Stamp [s].
        landmark_id: Id of the landmark in the map.
        distance: Measured range [m].
    """

    t: float
    landmark_id: int
    distance: float


_LANDMARK_PREFIX = "landmark_"


def range_to_msg(
    t: float,
    landmark_id: int,
    distance: float,
    *,
    min_range: float = 0.0,
    max_range: float = math.inf,
) -> Range:
    """Range to landmark ``landmark_id`` -> sensor_msgs/Range (id in ``header.frame_id``)."""
    if not math.isfinite(distance) or distance < 0.0:
        raise InputError(f"range distance {distance} must be finite and >= 0 [m]")
    return Range(
        header=_header(t, f"{_LANDMARK_PREFIX}{int(landmark_id)}"),
        radiation_type=Range.INFRARED,
        field_of_view=float(2 * math.pi),
        min_range=float(min_range),
        max_range=float(max_range),
        range=float(distance),
    )


def range_from_msg(msg: Range) -> RangeMeasurement:
    """sensor_msgs/Range with ``frame_id = "landmark_<id>"`` -> :class:`RangeMeasurement`.

    Raises:
        InputError: The frame id does not name a landmark, or the range is outside
            [min_range, max_range] (ROS: no valid reading).
        NonFiniteError: The range is NaN/inf.
    """
    frame = msg.header.frame_id.lstrip("/")
    suffix = frame[len(_LANDMARK_PREFIX) :]
    if not frame.startswith(_LANDMARK_PREFIX) or not suffix.isdigit():
        raise InputError(f"range header.frame_id '{msg.header.frame_id}' is not 'landmark_<id>'")
    if not math.isfinite(msg.range):
        raise NonFiniteError(f"range to landmark {suffix} is {msg.range}")
    if not msg.min_range <= msg.range <= msg.max_range:
        raise InputError(
            f"range {msg.range} m to landmark {suffix} is outside [{msg.min_range}, {msg.max_range}] m"
        )
    return RangeMeasurement(time_to_sec(msg.header.stamp), int(suffix), float(msg.range))


# --- joints -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class JointStateSample:
    """Joint positions (and velocities) in a requested joint order.

    Attributes:
        t: Stamp [s].
        q: Positions [rad], (J,).
        qd: Velocities [rad/s], (J,), or None when the message has none.
    """

    t: float
    q: Array
    qd: Array | None


def joint_state_to_msg(
    t: float, names: Sequence[str], q: ArrayLike, qd: ArrayLike | None = None
) -> JointState:
    """Joint positions [rad] (and velocities [rad/s]) -> sensor_msgs/JointState."""
    q = check_array("joint positions", q, (len(names),))
    msg = JointState(header=_header(t, ""), name=list(names), position=q.tolist())
    if qd is not None:
        msg.velocity = check_array("joint velocities", qd, (len(names),)).tolist()
    return msg


def joint_state_from_msg(msg: JointState, names: Sequence[str]) -> JointStateSample:
    """sensor_msgs/JointState -> :class:`JointStateSample` reordered to ``names``.

    Raises:
        InputError: A joint of ``names`` is missing, or position/velocity lengths differ from name.
        NonFiniteError: NaN/inf in a needed position or velocity.
    """
    index = {n: i for i, n in enumerate(msg.name)}
    missing = [n for n in names if n not in index]
    if missing:
        raise InputError(f"joint_states is missing joints {missing} (has {list(msg.name)})")
    if len(msg.position) != len(msg.name):
        raise InputError(
            f"joint_states has {len(msg.name)} names but {len(msg.position)} positions"
        )
    order = [index[n] for n in names]
    q = check_array("joint_states position", np.asarray(msg.position, dtype=np.float64)[order])
    qd = None
    if len(msg.velocity) > 0:
        if len(msg.velocity) != len(msg.name):
            raise InputError(
                f"joint_states has {len(msg.name)} names but {len(msg.velocity)} velocities"
            )
        qd = check_array("joint_states velocity", np.asarray(msg.velocity, dtype=np.float64)[order])
    return JointStateSample(time_to_sec(msg.header.stamp), q, qd)


def _duration(t: float) -> Duration:
    sec, nanosec = divmod(round(t * 1e9), 1_000_000_000)
    return Duration(sec=int(sec), nanosec=int(nanosec))


def joint_trajectory_to_msg(
    names: Sequence[str],
    t_from_start: ArrayLike,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    stamp: float = 0.0,
) -> JointTrajectory:
    """Timed joint samples -> trajectory_msgs/JointTrajectory.

    Args:
        names: Joint names, length J.
        t_from_start: Times from ``stamp`` [s], (N,), strictly increasing, >= 0.
        q: Positions [rad], (N, J).
        qd: Velocities [rad/s], (N, J).
        qdd: Accelerations [rad/s^2], (N, J).
        stamp: Header stamp [s]; 0 means "start now" for the UR driver.

    Raises:
        InputError, NonFiniteError, TimestampError: bad shapes, NaN, non-increasing times.
    """
    t = check_array("time_from_start", t_from_start)
    n, j = t.shape[0] if t.ndim == 1 else -1, len(names)
    if t.ndim != 1 or n == 0:
        raise InputError(f"time_from_start must be a non-empty 1-D array, got shape {t.shape}")
    if t[0] < 0.0 or np.any(np.diff(t) <= 0.0):
        raise TimestampError("time_from_start must be >= 0 and strictly increasing")
    Q = check_array("positions", q, (n, j))
    Qd = check_array("velocities", qd, (n, j))
    Qdd = check_array("accelerations", qdd, (n, j))
    msg = JointTrajectory(header=_header(stamp, ""), joint_names=list(names))
    msg.points = [
        JointTrajectoryPoint(
            positions=Q[i].tolist(),
            velocities=Qd[i].tolist(),
            accelerations=Qdd[i].tolist(),
            time_from_start=_duration(float(t[i])),
        )
        for i in range(n)
    ]
    return msg


def joint_trajectory_from_msg(msg: JointTrajectory) -> tuple[list[str], Array, Array, Array, Array]:
    """trajectory_msgs/JointTrajectory -> ``(names, t (N,), q (N,J), qd (N,J), qdd (N,J))``.

    Missing velocities/accelerations are returned as NaN-free zeros only when *all* points lack
    them; a partial set is an error.

    Raises:
        InputError, NonFiniteError, TimestampError: as :func:`joint_trajectory_to_msg`.
    """
    names = list(msg.joint_names)
    j = len(names)
    if not msg.points:
        raise InputError("joint trajectory has no points")
    t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in msg.points])
    if np.any(np.diff(t) <= 0.0):
        raise TimestampError("joint trajectory time_from_start is not strictly increasing")

    def field(attr: str) -> Array:
        rows = [list(getattr(p, attr)) for p in msg.points]
        if all(len(r) == 0 for r in rows) and attr != "positions":
            return np.zeros((len(rows), j))
        if any(len(r) != j for r in rows):
            raise InputError(f"joint trajectory {attr} must have {j} values in every point")
        return check_array(f"joint trajectory {attr}", rows)

    return names, t, field("positions"), field("velocities"), field("accelerations")


# --- Path ---------------------------------------------------------------------------------------
def path_to_msg(t: ArrayLike, p: ArrayLike, R: ArrayLike, frame_id: str) -> Path:
    """Poses ``p (N,3)``, ``R (N,3,3)`` at times ``t (N,)`` [s] -> nav_msgs/Path."""
    t = check_array("path times", t)
    n = t.shape[0]
    P = check_array("path positions", p, (n, 3))
    Rs = np.asarray(R, dtype=np.float64).reshape(n, 3, 3)
    q = so3.quaternion_from_matrix(so3.check_rotation(Rs, "path orientations"))
    msg = Path(header=_header(float(t[0]) if n else 0.0, frame_id))
    msg.poses = [
        PoseStamped(
            header=_header(float(t[i]), frame_id),
            pose=Pose(
                position=Point(x=float(P[i, 0]), y=float(P[i, 1]), z=float(P[i, 2])),
                orientation=Quaternion(
                    x=float(q[i, 0]), y=float(q[i, 1]), z=float(q[i, 2]), w=float(q[i, 3])
                ),
            ),
        )
        for i in range(n)
    ]
    return msg


def path_from_msg(msg: Path) -> tuple[Array, Array, Array]:
    """nav_msgs/Path -> ``(t (N,) [s], p (N,3) [m], R (N,3,3))``."""
    t = np.array([time_to_sec(ps.header.stamp) for ps in msg.poses], dtype=np.float64)
    p = check_array(
        "path positions", np.array([_vec(ps.pose.position) for ps in msg.poses]).reshape(-1, 3)
    )
    o = msg.poses
    q = np.array(
        [
            [x.pose.orientation.x, x.pose.orientation.y, x.pose.orientation.z, x.pose.orientation.w]
            for x in o
        ]
    )
    R = so3.matrix_from_quaternion(q.reshape(-1, 4))
    return t, p, R


# --- PointCloud2 --------------------------------------------------------------------------------
_DTYPES = {PointField.FLOAT32: "f4", PointField.FLOAT64: "f8"}


def points_to_cloud(points: ArrayLike, frame_id: str, t: float = 0.0) -> PointCloud2:
    """Points ``(N, 3)`` [m] -> sensor_msgs/PointCloud2 with float32 fields x, y, z (dense)."""
    pts = check_array("points", points)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InputError(f"points must have shape (N, 3), got {pts.shape}")
    data = pts.astype("<f4").tobytes()
    fields = [
        PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
        for i, n in enumerate("xyz")
    ]
    return PointCloud2(
        header=_header(t, frame_id),
        height=1,
        width=pts.shape[0],
        fields=fields,
        is_bigendian=False,
        point_step=12,
        row_step=12 * pts.shape[0],
        data=array.array("B", data),
        is_dense=True,
    )


def cloud_to_points(msg: PointCloud2, frames: Collection[str] | None = None) -> Array:
    """sensor_msgs/PointCloud2 (x, y, z as float32 or float64) -> points ``(N, 3)`` float64 [m].

    Points holding NaN/inf (how non-dense clouds mark invalid points) are dropped.

    Raises:
        InputError: Missing x/y/z field, unsupported field type, or data size not matching
            ``height * row_step``; ``header.frame_id`` not in ``frames``.
    """
    check_frame("cloud header.frame_id", msg.header.frame_id, frames)
    by_name = {f.name: f for f in msg.fields}
    missing = [n for n in "xyz" if n not in by_name]
    if missing:
        raise InputError(f"point cloud lacks fields {missing} (has {sorted(by_name)})")
    n = msg.width * msg.height
    if len(msg.data) != msg.row_step * msg.height or msg.row_step < msg.point_step * msg.width:
        raise InputError(
            f"point cloud data has {len(msg.data)} bytes, expected height*row_step = "
            f"{msg.height}*{msg.row_step} with row_step >= point_step*width"
        )
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.row_step)
    raw = raw[:, : msg.point_step * msg.width].reshape(n, msg.point_step)
    out = np.empty((n, 3), dtype=np.float64)
    endian = ">" if msg.is_bigendian else "<"
    for k, name in enumerate("xyz"):
        f = by_name[name]
        if f.datatype not in _DTYPES:
            raise InputError(
                f"point cloud field '{name}' has datatype {f.datatype}; need FLOAT32/FLOAT64"
            )
        dt = np.dtype(endian + _DTYPES[f.datatype])
        if f.offset + dt.itemsize > msg.point_step:
            raise InputError(f"point cloud field '{name}' offset {f.offset} exceeds point_step")
        out[:, k] = raw[:, f.offset : f.offset + dt.itemsize].copy().view(dt).ravel()
    return out[np.all(np.isfinite(out), axis=1)]


# --- CameraInfo ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics from sensor_msgs/CameraInfo.

    Attributes:
        width: Image width [px].
        height: Image height [px].
        K: Camera matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] [px], (3, 3).
        D: Distortion coefficients, (k,).
        distortion_model: e.g. ``plumb_bob``.
        frame_id: Optical frame.
    """

    width: int
    height: int
    K: Array
    D: Array
    distortion_model: str
    frame_id: str


def camera_info_from_msg(
    msg: CameraInfo, frames: Collection[str] | None = None
) -> CameraIntrinsics:
    """sensor_msgs/CameraInfo -> :class:`CameraIntrinsics`.

    Raises:
        InputError: Zero image size or non-positive focal length (an uncalibrated camera).
        NonFiniteError: NaN in K or D.
    """
    frame = check_frame("camera_info header.frame_id", msg.header.frame_id, frames)
    K = check_array("camera_info K", np.reshape(msg.k, (3, 3)))
    D = check_array("camera_info D", np.asarray(msg.d, dtype=np.float64))
    if msg.width == 0 or msg.height == 0:
        raise InputError(f"camera_info image size {msg.width}x{msg.height} must be positive")
    if K[0, 0] <= 0.0 or K[1, 1] <= 0.0 or K[2, 2] != 1.0:
        raise InputError(
            f"camera_info K = {K.ravel().tolist()} is not calibrated (fx, fy > 0, K[2,2] = 1)"
        )
    return CameraIntrinsics(int(msg.width), int(msg.height), K, D, msg.distortion_model, frame)


def camera_info_to_msg(cam: CameraIntrinsics, t: float = 0.0) -> CameraInfo:
    """:class:`CameraIntrinsics` -> sensor_msgs/CameraInfo (R = I, P = [K | 0])."""
    K = check_array("K", cam.K, (3, 3))
    P = np.zeros((3, 4))
    P[:, :3] = K
    return CameraInfo(
        header=_header(t, cam.frame_id),
        width=cam.width,
        height=cam.height,
        distortion_model=cam.distortion_model,
        d=check_array("D", cam.D).tolist(),
        k=K.ravel(),
        r=np.eye(3).ravel(),
        p=P.ravel(),
    )


# --- full covariance ----------------------------------------------------------------------------
def covariance_to_msg(P: ArrayLike, n: int = 21) -> Float64MultiArray:
    """Covariance ``(n, n)`` -> std_msgs/Float64MultiArray, row-major, dims ``rows``, ``cols``."""
    P = message_covariance("covariance", P, n)
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label="rows", size=n, stride=n * n),
        MultiArrayDimension(label="cols", size=n, stride=n),
    ]
    msg.layout.data_offset = 0
    msg.data = array.array("d", P.ravel().tobytes())
    return msg


def covariance_from_msg(msg: Float64MultiArray, n: int = 21) -> Array:
    """std_msgs/Float64MultiArray (layout of :func:`covariance_to_msg`) -> covariance ``(n, n)``.

    Raises:
        InputError: Layout labels/sizes/strides or data length differ from an n×n row-major array.
        NonFiniteError, CovarianceError: NaN, asymmetric or indefinite matrix.
    """
    dims = [(d.label, d.size, d.stride) for d in msg.layout.dim]
    if dims != [("rows", n, n * n), ("cols", n, n)]:
        raise InputError(
            f"covariance layout.dim {dims} is not [('rows', {n}, {n * n}), ('cols', {n}, {n})]"
        )
    data = np.asarray(msg.data, dtype=np.float64)
    off = msg.layout.data_offset
    if data.size != off + n * n:
        raise InputError(f"covariance has {data.size} values after offset {off}, expected {n * n}")
    return message_covariance("covariance", data[off:].reshape(n, n), n)


# --- Planner tree markers (added by the planner_node work, issue 6) -------------------------------
def tree_to_markers(
    p: ArrayLike, parent: ArrayLike, branch: ArrayLike, frame_id: str, t: float = 0.0
) -> MarkerArray:
    """A planning tree and its chosen branch -> visualization_msgs/MarkerArray (RViz, Foxglove).

    Args:
        p: Node positions, (n, 3) [m].
        parent: Parent index per node, (n,), negative for the root.
        branch: Positions along the chosen branch, (m, 3) [m].
        frame_id: Frame of the positions.
        t: Stamp [s].

    Returns:
        Marker ``tree`` (id 0, LINE_LIST, one segment per edge, grey) and marker ``branch`` (id 1,
        LINE_STRIP, green), both with ``action = ADD``.
    """
    P = check_array("tree positions", p)
    if P.ndim != 2 or P.shape[1] != 3:
        raise InputError(f"tree positions must have shape (n, 3), got {P.shape}")
    par = np.asarray(parent, dtype=np.int64).reshape(-1)
    if par.shape != (P.shape[0],) or np.any(par >= P.shape[0]):
        raise InputError(f"tree parents must be {P.shape[0]} indices < {P.shape[0]}")
    B = check_array("branch positions", branch).reshape(-1, 3)
    child = np.flatnonzero(par >= 0)
    ends = np.stack([P[par[child]], P[child]], axis=1).reshape(-1, 3)

    def marker(
        ident: int, ns: str, kind: int, pts: Array, rgb: tuple[float, float, float]
    ) -> Marker:
        m = Marker(header=_header(t, frame_id), ns=ns, id=ident, type=kind, action=Marker.ADD)
        m.pose.orientation.w = 1.0
        m.scale.x = 0.004 if kind == Marker.LINE_LIST else 0.01
        m.color = ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=1.0)
        m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in pts]
        return m

    return MarkerArray(
        markers=[
            marker(0, "tree", Marker.LINE_LIST, ends, (0.6, 0.6, 0.6)),
            marker(1, "branch", Marker.LINE_STRIP, B, (0.1, 0.8, 0.2)),
        ]
    )
