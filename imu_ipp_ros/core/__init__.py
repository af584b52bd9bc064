"""The ROS-free core: the math of estimation, trajectories, planning and the arm.

The foundation modules are ``so3`` (batched rotations), ``errors`` (the one error tree),
``checks`` (input validation and the ``Array`` type) and ``config`` (the config loader); above them
``estimation`` (IMU model, ESKF, covariance forecast) and ``trajectories`` (GP and minimum-snap
connectors), then ``planning`` (cost, belief RRT*, greedy, receding horizon) and ``arm`` (UR5
kinematics, joint motions, edge validation). Each layer imports only the ones below it; nothing here
imports ``rclpy``, ``ament``, plotting, Dask or the ``experiments`` and ``ros`` packages. This module
re-exports the error tree and the checks (NumPy only); ``import imu_ipp_ros.core`` loads no
subpackage.
"""

from .checks import Array, check_array, check_covariance, check_positive
from .errors import (
    BagError,
    ConfigError,
    CovarianceError,
    EstimationError,
    ExperimentError,
    ImuIppError,
    InputError,
    KinematicsError,
    NonFiniteError,
    PlanningError,
    RotationError,
    SensorError,
    TimestampError,
    TrajectoryError,
)

__all__ = [
    "Array",
    "BagError",
    "ConfigError",
    "CovarianceError",
    "EstimationError",
    "ExperimentError",
    "ImuIppError",
    "InputError",
    "KinematicsError",
    "NonFiniteError",
    "PlanningError",
    "RotationError",
    "SensorError",
    "TimestampError",
    "TrajectoryError",
    "check_array",
    "check_covariance",
    "check_positive",
]
