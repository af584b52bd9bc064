"""``estimator_node``: the 21-state ESKF (``core.estimation.eskf``) on ROS topics.

Inputs:

- ``imu_topic`` (sensor_msgs/Imu, default ``/imu``): a united IMU stream; or, with
  ``separate_imu_streams``, RealSense's ``gyro/sample`` and ``accel/sample`` streams, the accelerometer
  linearly interpolated onto the gyro times (:class:`~imu_ipp_ros.core.estimation.imu_sync.GyroAccelSync`).
- ``pose_topic`` (geometry_msgs/PoseWithCovarianceStamped): pose of the exteroceptive sensor frame in
  the world, covariance position then rotation (:mod:`imu_ipp_ros.core.estimation.pose_sensor`).
- ``range_topic`` (sensor_msgs/Range, ``header.frame_id = "landmark_<id>"``): range to a landmark
  of the map given by the ``landmarks`` / ``landmark_ids`` parameters (the simulation's sensor).

Static initialisation: the first ``init_duration`` seconds in which the gyro is still (per-axis std
below ``init_max_gyro_std``) and the mean specific force has gravity's magnitude give roll, pitch
and the gyro bias (``core.estimation.static_init.static_initialization``); position and yaw are the known start pose
``initial_position`` [m] and ``initial_yaw`` [rad] (default: the origin, yaw 0), i.e.
``r = initial_position`` and ``R = R_z(initial_yaw) R_y(pitch) R_x(roll)``; their uncertainty is
``sigma_r0`` and ``sigma_yaw0``. (A later pose fix goes to ``pose_topic`` as an ordinary update.)

Outputs (stamped with the filter time, at most ``publish_rate``): ``/estimator/odometry``
(nav_msgs/Odometry, pose covariance position then attitude, twist in the IMU frame),
``/estimator/imu_biases`` (sensor_msgs/Imu, ROVIO convention: ``linear_acceleration`` = accel bias,
``angular_velocity`` = gyro bias, covariances = bias covariances) and ``/estimator/covariance``
(std_msgs/Float64MultiArray 21×21, row-major, dims ``rows``, ``cols``).

A bad message (NaN, time going backwards, unknown landmark, singular covariance, a gap longer than
``max_dt``) is logged (throttled per cause, :class:`~imu_ipp_ros.ros.callback_guard.CallbackGuard`),
counted in ``rejected`` and ignored; the last good state is kept.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Float64MultiArray

from ..core import so3
from ..core.checks import Array
from ..core.config import check_fields, param_field
from ..core.errors import ConfigError, EstimationError, TimestampError
from ..core.estimation.eskf import ESKF, EskfConfig, NominalState
from ..core.estimation.imu import ImuNoise
from ..core.estimation.imu_sync import GyroAccelSync
from ..core.estimation.pose_sensor import PoseSensor
from ..core.estimation.sensors import Measurement, RangeSensor
from ..core.estimation.state import ACCEL_BIAS, ATTITUDE, GYRO_BIAS, POSITION, VELOCITY
from ..core.estimation.static_init import static_initialization
from . import msgs, topics
from .callback_guard import CallbackGuard
from .node_main import run_node
from .params import declare_config

__all__ = ["EstimatorNode", "EstimatorNodeConfig", "main"]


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
        0.1, "Longest IMU gap integrated [s]; longer gaps restart from there", low=1e-4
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


class EstimatorNode(Node):
    """The ESKF as a node; see the module docstring. ``rejected`` counts ignored messages by kind."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("estimator_node", allow_undeclared_parameters=False, **kwargs)
        self.config = declare_config(self, EstimatorNodeConfig)
        cfg = self.config
        self.filter: ESKF | None = None
        self.guard = CallbackGuard(self.get_logger())
        self.rejected = self.guard.rejected
        self._still: list[tuple[float, Array, Array]] = []
        self._last_pub = -np.inf
        self._omega = np.zeros(3)
        self._range_sensor: RangeSensor | None = None
        if cfg.landmarks:
            ids = {"ids": np.asarray(cfg.landmark_ids, dtype=np.int64)} if cfg.landmark_ids else {}
            self._range_sensor = RangeSensor(
                np.reshape(cfg.landmarks, (-1, 3)),
                noise_std=cfg.range_noise_std,
                max_range=cfg.max_range,
                **ids,
            )
        self._odom_pub = self.create_publisher(Odometry, topics.ODOMETRY, 10)
        self._bias_pub = self.create_publisher(Imu, topics.IMU_BIASES, 10)
        self._cov_pub = self.create_publisher(Float64MultiArray, topics.COVARIANCE, 10)
        qos = 1000
        if cfg.separate_imu_streams:
            self._sync = GyroAccelSync()
            self._subscribe(Imu, cfg.gyro_topic, "gyro", self._on_gyro, qos)
            self._subscribe(Imu, cfg.accel_topic, "accel", self._on_accel, qos)
        else:
            self._subscribe(Imu, cfg.imu_topic, "imu", self._on_imu, qos)
        self._subscribe(PoseWithCovarianceStamped, cfg.pose_topic, "pose", self._on_pose, 10)
        self._subscribe(Range, cfg.range_topic, "range", self._on_range, 100)

    # --- input callbacks ------------------------------------------------------------------------
    def _subscribe(
        self, msg_type: Any, topic: str, kind: str, handle: Callable[[Any], None], depth: int
    ) -> None:
        """Each message is handled in the guard: a bad one (or a bug) is counted under ``kind``,
        logged and dropped, and the filter keeps its last good state."""
        self.create_subscription(msg_type, topic, partial(self.guard.call, kind, handle), depth)

    def _imu_sample(self, msg: Imu) -> msgs.ImuSample:
        return msgs.imu_from_msg(msg, self.config.imu_frames or None)

    def _on_imu(self, msg: Imu) -> None:
        s = self._imu_sample(msg)
        self._process(s.t, s.accel, s.gyro)

    def _on_gyro(self, msg: Imu) -> None:
        s = self._imu_sample(msg)
        for t, a, w in self._sync.add_gyro(s.t, s.gyro):
            self._process(t, a, w)

    def _on_accel(self, msg: Imu) -> None:
        s = self._imu_sample(msg)
        for t, a, w in self._sync.add_accel(s.t, s.accel):
            self._process(t, a, w)

    def _on_pose(self, msg: PoseWithCovarianceStamped) -> None:
        if self.filter is None:
            return
        m = msgs.pose_from_msg(msg, [self.config.world_frame])
        sensor = PoseSensor(m.p, m.R, m.P)
        self.filter.update(sensor, sensor.measurement)

    def _on_range(self, msg: Range) -> None:
        if self.filter is None:
            return
        if self._range_sensor is None:
            raise ConfigError("range received but no 'landmarks' parameter is set")
        m = msgs.range_from_msg(msg)
        self.filter.update(
            self._range_sensor, Measurement(np.array([m.landmark_id]), np.array([[m.distance]]))
        )

    # --- filter ---------------------------------------------------------------------------------
    def _process(self, t: float, accel: Array, gyro: Array) -> None:
        """Initialise from a still period, then predict; publish at ``publish_rate``."""
        if self.filter is None:
            self._initialise(t, accel, gyro)
            return
        dt = t - self.filter.t
        if dt > self.config.max_dt:
            self.guard.warn(
                f"IMU gap of {dt:.3f} s > max_dt: restarting integration at {t:.3f} s",
                cause="imu gap",
            )
            self.filter = ESKF(
                self.filter.state,
                self.filter.P,
                self.config.noise,
                self.filter.config,
                imu0=(accel, gyro),
                t0=t,
            )
            return
        self.filter.predict_to(t, accel, gyro)
        self._omega = gyro - self.filter.state.b_w
        if t - self._last_pub >= 1.0 / self.config.publish_rate:
            self._last_pub = t
            self._publish(t)

    def _initialise(self, t: float, accel: Array, gyro: Array) -> None:
        cfg = self.config
        if self._still and t <= self._still[-1][0]:
            raise TimestampError(f"IMU time {t:.9f} s does not follow {self._still[-1][0]:.9f} s")
        self._still.append((t, accel, gyro))
        if t - self._still[0][0] < cfg.init_duration:
            return
        f = np.array([a for _, a, _ in self._still])
        w = np.array([g for _, _, g in self._still])
        try:
            if float(np.max(np.std(w, axis=0))) > cfg.init_max_gyro_std:
                raise EstimationError("gyro not still")
            init = static_initialization(f, w, gravity=cfg.gravity, tol=cfg.init_gravity_tol)
        except EstimationError:
            del self._still[: len(self._still) // 2]  # slide the window and wait for stillness
            return
        yaw = so3.exp(np.array([0.0, 0.0, cfg.initial_yaw]))
        state = NominalState(
            r=np.asarray(cfg.initial_position, dtype=float),
            v=np.zeros(3),
            R=so3.normalize_rotation(yaw @ init.R),
            b_w=init.gyro_bias,
            c=np.asarray(cfg.extrinsic_c),
            R_IS=so3.exp(np.asarray(cfg.extrinsic_rotvec)),
        )
        self.filter = ESKF(
            state,
            cfg.initial_covariance(),
            cfg.noise,
            EskfConfig(max_dt=cfg.max_dt),
            imu0=(accel, gyro),
            t0=t,
        )
        self._still = []
        self.get_logger().info(
            f"initialised at t = {t:.3f} s: roll {np.degrees(init.roll):.1f} deg, pitch "
            f"{np.degrees(init.pitch):.1f} deg, yaw {np.degrees(cfg.initial_yaw):.1f} deg, position "
            f"{list(cfg.initial_position)} m, gyro bias {np.round(init.gyro_bias, 5).tolist()} rad/s"
        )

    def _publish(self, t: float) -> None:
        assert self.filter is not None
        s, P, cfg = self.filter.state, self.filter.P, self.config
        idx = np.r_[POSITION, ATTITUDE]
        P_twist = np.zeros((6, 6))
        P_twist[:3, :3] = s.R.T @ P[VELOCITY, VELOCITY] @ s.R
        P_twist[3:, 3:] = P[GYRO_BIAS, GYRO_BIAS] + cfg.noise.gyro_noise_std**2 * np.eye(3)
        self._odom_pub.publish(
            msgs.odometry_to_msg(
                t,
                s.r,
                s.R,
                s.R.T @ s.v,
                self._omega,
                P[np.ix_(idx, idx)],
                cfg.world_frame,
                cfg.imu_frame,
                P_twist,
            )
        )
        self._bias_pub.publish(
            msgs.biases_to_msg(
                t, s.b_f, s.b_w, P[ACCEL_BIAS, ACCEL_BIAS], P[GYRO_BIAS, GYRO_BIAS], cfg.imu_frame
            )
        )
        self._cov_pub.publish(msgs.covariance_to_msg(P))


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``estimator_node``."""
    return run_node(EstimatorNode, argv)


if __name__ == "__main__":
    sys.exit(main())
