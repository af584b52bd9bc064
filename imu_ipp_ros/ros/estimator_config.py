"""The parameters of ``estimator_node`` (``config/estimator.yaml``), one field per parameter."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.checks import Array
from ..core.config import check_fields, param_field
from ..core.errors import ConfigError
from ..core.estimation.imu import ImuNoise
from . import topics

__all__ = ["EstimatorNodeConfig"]


@dataclass(frozen=True)
class EstimatorNodeConfig:
    """Settings of the estimator node (one ROS parameter per field; ``noise.*`` nested)."""

    imu_topic: str = param_field(topics.IMU, "United IMU stream (sensor_msgs/Imu)")
    separate_imu_streams: bool = param_field(
        False, "Use gyro_topic + accel_topic instead of imu_topic"
    )
    gyro_topic: str = param_field(topics.GYRO, "Gyroscope stream when separate (sensor_msgs/Imu)")
    accel_topic: str = param_field(
        topics.ACCEL, "Accelerometer stream when separate (sensor_msgs/Imu)"
    )
    pose_topic: str = param_field(topics.POSE, "Sensor pose updates (PoseWithCovarianceStamped)")
    range_topic: str = param_field(
        topics.RANGES, "Landmark ranges (sensor_msgs/Range, frame landmark_<id>)"
    )
    world_frame: str = param_field("world", "Frame of the odometry (z up)")
    imu_frame: str = param_field("imu", "child_frame_id of the odometry and frame of the biases")
    imu_frames: tuple[str, ...] = param_field(
        (), "Accepted IMU header.frame_id values; empty = any"
    )
    publish_rate: float = param_field(
        50.0, "Rate of the three output topics [Hz]", low=0.1, high=1000.0
    )
    init_duration: float = param_field(
        1.0, "Still period for static initialisation [s]", low=0.05, high=60.0
    )
    init_max_gyro_std: float = param_field(
        0.05, "Max gyro std per axis while still [rad/s]", low=0.0
    )
    gravity: float = param_field(9.81, "Gravity magnitude [m/s^2]", low=9.0, high=10.5)
    init_gravity_tol: float = param_field(1.0, "Allowed | |f| - g | while still [m/s^2]", low=0.0)
    sigma_r0: float = param_field(0.01, "Initial position std [m]", low=0.0)
    sigma_v0: float = param_field(0.01, "Initial velocity std [m/s]", low=0.0)
    sigma_tilt0: float = param_field(0.02, "Initial roll/pitch std [rad]", low=0.0)
    sigma_yaw0: float = param_field(0.1, "Initial yaw std [rad]", low=0.0)
    sigma_bf0: float = param_field(0.1, "Initial accelerometer bias std [m/s^2]", low=0.0)
    sigma_bw0: float = param_field(0.01, "Initial gyroscope bias std [rad/s]", low=0.0)
    sigma_c0: float = param_field(0.01, "Initial extrinsic position std [m]", low=0.0)
    sigma_z0: float = param_field(0.01, "Initial extrinsic rotation std [rad]", low=0.0)
    extrinsic_c: tuple[float, ...] = param_field(
        (0.0, 0.0, 0.0), "Sensor position in the IMU frame [m]"
    )
    extrinsic_rotvec: tuple[float, ...] = param_field(
        (0.0, 0.0, 0.0), "Sensor rotation R_IS as a rotation vector [rad]"
    )
    landmarks: tuple[float, ...] = param_field((), "Landmark positions x,y,z,x,y,z,... in W [m]")
    landmark_ids: tuple[int, ...] = param_field((), "Landmark ids (empty: 0..L-1)")
    range_noise_std: float = param_field(0.02, "Range noise std [m]", low=1e-6)
    max_range: float = param_field(10.0, "Range sensor maximum range [m]", low=1e-3)
    max_dt: float = param_field(
        0.1,
        "Longest IMU interval integrated as usual [s]; a longer gap is bridged, growing the "
        "covariance by the noise over it",
        low=1e-4,
    )
    accel_range: float = param_field(
        16 * 9.80665,
        "Accelerometer range [m/s^2]: a sample beyond it on any axis is rejected (D455 BMI055: "
        "+-16 g at most)",
        low=1.0,
        high=1e4,
    )
    gyro_range: float = param_field(
        np.radians(2000.0),
        "Gyroscope range [rad/s]: a sample beyond it on any axis is rejected (BMI055: "
        "+-2000 deg/s at most)",
        low=0.1,
        high=1e3,
    )
    initial_position: tuple[float, ...] = param_field(
        (0.0, 0.0, 0.0), "Known start position of the IMU in world_frame [m] (std sigma_r0)"
    )
    initial_yaw: float = param_field(
        0.0,
        "Known start yaw of the IMU in world_frame [rad] (std sigma_yaw0); roll, pitch and the "
        "gyro bias come from static initialisation",
        low=-2 * np.pi,
        high=2 * np.pi,
    )
    noise: ImuNoise = field(default_factory=ImuNoise)

    def __post_init__(self) -> None:
        check_fields(self)
        for name in ("extrinsic_c", "extrinsic_rotvec", "initial_position"):
            value = getattr(self, name)
            if len(value) != 3 or not np.all(np.isfinite(value)):
                raise ConfigError(f"parameter '{name}' = {value} must have 3 finite values")
        if len(self.landmarks) % 3:
            raise ConfigError(
                f"parameter 'landmarks' has {len(self.landmarks)} values, not a multiple of 3"
            )
        if self.landmark_ids and 3 * len(self.landmark_ids) != len(self.landmarks):
            raise ConfigError(
                f"parameter 'landmark_ids' has {len(self.landmark_ids)} ids for {len(self.landmarks) // 3} landmarks"
            )

    def initial_covariance(self) -> Array:
        """Diagonal initial error-state covariance, (21, 21), order δr, δv, δθ, δb_f, δb_w, δc, δz."""
        s = [self.sigma_r0] * 3 + [self.sigma_v0] * 3 + [self.sigma_tilt0] * 2 + [self.sigma_yaw0]
        s += [self.sigma_bf0] * 3 + [self.sigma_bw0] * 3 + [self.sigma_c0] * 3 + [self.sigma_z0] * 3
        return np.diag(np.maximum(np.square(s), 1e-12))
