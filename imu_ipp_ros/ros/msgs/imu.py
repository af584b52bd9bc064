"""sensor_msgs/Imu: IMU samples, and IMU biases in ROVIO's convention.

Bias message (ROVIO convention, sensor_msgs/Imu): ``linear_acceleration`` = accelerometer bias
[m/s^2], ``angular_velocity`` = gyroscope bias [rad/s], their covariance fields = the bias
covariances; ``orientation_covariance[0] = -1`` (no orientation).
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from sensor_msgs.msg import Imu

from ...core.checks import Array, check_array
from .covariance import covariance_field, covariance_from_field
from .fields import check_frame, vector3_msg, vector_from_msg
from .time import header, time_to_sec

__all__ = [
    "ImuBiases",
    "ImuSample",
    "biases_from_msg",
    "biases_to_msg",
    "imu_from_msg",
    "imu_to_msg",
]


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


@dataclass(frozen=True)
class ImuBiases:
    """A bias message (ROVIO convention, module docstring).

    Attributes:
        t: Stamp [s].
        b_f: Accelerometer bias [m/s^2], (3,).
        b_w: Gyroscope bias [rad/s], (3,).
        P_bf: Accelerometer bias covariance [(m/s^2)^2], (3, 3).
        P_bw: Gyroscope bias covariance [(rad/s)^2], (3, 3).
        frame_id: IMU frame, without leading slash.
    """

    t: float
    b_f: Array
    b_w: Array
    P_bf: Array
    P_bw: Array
    frame_id: str


def imu_from_msg(msg: Imu, frames: Collection[str] | None = None) -> ImuSample:
    """sensor_msgs/Imu -> :class:`ImuSample` (orientation ignored).

    Raises:
        NonFiniteError: NaN/inf in the acceleration or angular velocity.
        InputError: ``header.frame_id`` not in ``frames``.
    """
    frame = check_frame("imu header.frame_id", msg.header.frame_id, frames)
    accel = check_array("imu linear_acceleration", vector_from_msg(msg.linear_acceleration))
    gyro = check_array("imu angular_velocity", vector_from_msg(msg.angular_velocity))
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
    msg = Imu(header=header(t, frame_id))
    msg.linear_acceleration = vector3_msg(check_array("accel", accel, (3,)))
    msg.angular_velocity = vector3_msg(check_array("gyro", gyro, (3,)))
    msg.linear_acceleration_covariance = covariance_field("accel_cov", accel_cov, 3)
    msg.angular_velocity_covariance = covariance_field("gyro_cov", gyro_cov, 3)
    cov = np.zeros(9)
    cov[0] = -1.0
    msg.orientation_covariance = cov
    msg.orientation.w = 1.0
    return msg


def biases_to_msg(
    t: float, b_f: ArrayLike, b_w: ArrayLike, P_bf: ArrayLike, P_bw: ArrayLike, frame_id: str
) -> Imu:
    """IMU biases and their covariances -> sensor_msgs/Imu in ROVIO's convention (module doc)."""
    return imu_to_msg(t, b_f, b_w, frame_id, accel_cov=P_bf, gyro_cov=P_bw)


def biases_from_msg(msg: Imu, frames: Collection[str] | None = None) -> ImuBiases:
    """ROVIO-convention bias message -> :class:`ImuBiases`.

    Raises:
        NonFiniteError, CovarianceError, InputError: bad values, covariances or frame.
    """
    sample = imu_from_msg(msg, frames)
    P_bf = covariance_from_field(
        "bias linear_acceleration_covariance", msg.linear_acceleration_covariance, 3
    )
    P_bw = covariance_from_field(
        "bias angular_velocity_covariance", msg.angular_velocity_covariance, 3
    )
    return ImuBiases(sample.t, sample.accel, sample.gyro, P_bf, P_bw, sample.frame_id)
