"""nav_msgs/Odometry, geometry_msgs/PoseWithCovarianceStamped and sensor_msgs/Range.

- Pose covariance (6×6, Odometry and PoseWithCovarianceStamped): position ``δr`` [m] then attitude
  ``δθ`` [rad], the attitude being the filter's right (body-frame) perturbation ``R = R̂ Exp(δθ)``.
- Odometry twist: linear velocity and angular velocity in the child (IMU) frame, as REP 105 says.
- Range to a landmark: sensor_msgs/Range with ``header.frame_id = "landmark_<id>"`` (the landmark
  id; the sensor frame is fixed by the extrinsics), ``range`` [m]; ``min_range``/``max_range`` give
  the sensor's limits.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from numpy.typing import ArrayLike
from sensor_msgs.msg import Range

from ...core.checks import Array, check_array
from ...core.errors import CovarianceError, InputError, NonFiniteError
from .covariance import covariance_field, covariance_from_field
from .fields import check_frame, pose_msg, rotation_from_msg, vector3_msg, vector_from_msg
from .time import header, time_to_sec

__all__ = [
    "OdometryEstimate",
    "PoseMeasurement",
    "RangeMeasurement",
    "odometry_from_msg",
    "odometry_to_msg",
    "pose_from_msg",
    "pose_to_msg",
    "range_from_msg",
    "range_to_msg",
]

_LANDMARK_PREFIX = "landmark_"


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
    msg = Odometry(header=header(t, frame_id), child_frame_id=child_frame_id)
    msg.pose.pose = pose_msg(p, R)
    msg.pose.covariance = covariance_field("odometry pose covariance", P_pose, 6)
    msg.twist.twist.linear = vector3_msg(check_array("velocity", v, (3,)))
    msg.twist.twist.angular = vector3_msg(check_array("angular velocity", omega, (3,)))
    msg.twist.covariance = covariance_field("odometry twist covariance", P_twist, 6)
    return msg


def odometry_from_msg(msg: Odometry, frames: Collection[str] | None = None) -> OdometryEstimate:
    """nav_msgs/Odometry -> :class:`OdometryEstimate`.

    Raises:
        NonFiniteError: NaN/inf anywhere in pose, twist or covariances.
        InputError: Non-unit quaternion, or ``header.frame_id`` not in ``frames``.
        CovarianceError: A covariance is not symmetric PSD.
    """
    frame = check_frame("odometry header.frame_id", msg.header.frame_id, frames)
    return OdometryEstimate(
        t=time_to_sec(msg.header.stamp),
        p=check_array("odometry position", vector_from_msg(msg.pose.pose.position)),
        R=rotation_from_msg("odometry orientation", msg.pose.pose.orientation),
        v=check_array("odometry linear velocity", vector_from_msg(msg.twist.twist.linear)),
        omega=check_array("odometry angular velocity", vector_from_msg(msg.twist.twist.angular)),
        P_pose=covariance_from_field("odometry pose covariance", msg.pose.covariance, 6),
        P_twist=covariance_from_field("odometry twist covariance", msg.twist.covariance, 6),
        frame_id=frame,
        child_frame_id=msg.child_frame_id.lstrip("/"),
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
    msg = PoseWithCovarianceStamped(header=header(t, frame_id))
    msg.pose.pose = pose_msg(p, R)
    msg.pose.covariance = covariance_field("pose covariance", P, 6)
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
    p = check_array("pose position", vector_from_msg(msg.pose.pose.position))
    R = rotation_from_msg("pose orientation", msg.pose.pose.orientation)
    P = covariance_from_field("pose covariance", msg.pose.covariance, 6)
    if float(np.linalg.eigvalsh(P)[0]) <= 0.0:
        raise CovarianceError(
            "pose covariance is singular: a measurement needs a positive definite covariance"
        )
    return PoseMeasurement(time_to_sec(msg.header.stamp), p, R, P, frame)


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
        header=header(t, f"{_LANDMARK_PREFIX}{int(landmark_id)}"),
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
