"""Pure functions between ROS messages and numpy, one module per message family.

``time`` (stamps, durations, headers), ``imu`` (IMU samples and ROVIO-convention biases),
``odometry`` (odometry, poses with covariance, landmark ranges), ``joints`` (joint states and
trajectories), ``path`` (paths and point clouds), ``camera`` (CameraInfo), ``covariance`` (the
covariance fields and the full 21×21 covariance), ``markers`` (the planner's tree), and ``fields``
(frame ids, vectors, quaternions and poses they share). Every ``*_from_msg`` checks what a node must
not trust (NaN/inf, sizes, unit quaternions, symmetric PSD covariances, optionally the frame id) and
raises the matching :mod:`imu_ipp_ros.core.errors` type with a message naming the field and the
value; every ``*_to_msg`` builds a complete message from float64 arrays. Nothing here keeps state or
touches a node, so every node shares these and tests check them on hand-built messages. Modules here
may import numpy, the ROS message packages, :mod:`imu_ipp_ros.core` and each other, never rclpy or
another part of :mod:`imu_ipp_ros.ros`.
"""

from .camera import CameraIntrinsics, camera_info_from_msg, camera_info_to_msg
from .covariance import covariance_from_msg, covariance_to_msg, message_covariance
from .fields import check_frame
from .imu import ImuBiases, ImuSample, biases_from_msg, biases_to_msg, imu_from_msg, imu_to_msg
from .joints import (
    JointStateSample,
    JointTrajectoryPoints,
    joint_state_from_msg,
    joint_state_to_msg,
    joint_trajectory_from_msg,
    joint_trajectory_to_msg,
)
from .markers import tree_to_markers
from .odometry import (
    OdometryEstimate,
    PoseMeasurement,
    RangeMeasurement,
    odometry_from_msg,
    odometry_to_msg,
    pose_from_msg,
    pose_to_msg,
    range_from_msg,
    range_to_msg,
)
from .path import PathPoses, cloud_to_points, path_from_msg, path_to_msg, points_to_cloud
from .time import (
    duration_from_sec,
    duration_to_sec,
    time_from_ns,
    time_from_sec,
    time_to_ns,
    time_to_sec,
)

__all__ = [
    "CameraIntrinsics",
    "ImuBiases",
    "ImuSample",
    "JointStateSample",
    "JointTrajectoryPoints",
    "OdometryEstimate",
    "PathPoses",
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
    "duration_from_sec",
    "duration_to_sec",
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
