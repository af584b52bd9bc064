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

Input sanity: a bad message (NaN, time going backwards, unknown landmark, singular covariance, an
IMU sample beyond the sensor's range ``accel_range`` / ``gyro_range``) is logged (throttled per
cause, :class:`~imu_ipp_ros.ros.callback_guard.CallbackGuard`), counted in ``rejected`` by kind and
ignored; the last good state is kept. A gap in the IMU stamps longer than ``max_dt`` is bridged
(:meth:`~imu_ipp_ros.core.estimation.eskf.ESKF.bridge_gap`: the covariance grows by the IMU noise
over the gap), counted and warned about.

Real rate: every IMU sample is handled on the executor's one thread as it arrives
(``node_main``: a single-threaded executor, see there why), and the lag from its publication to the
end of its handling is measured from the DDS source timestamp (:mod:`.input_stats`).
``/diagnostics`` (1 Hz) reports the state, the IMU rate and lag (p50/p99/max), the rejected counts
by kind and the gaps.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Float64MultiArray

from ..core import so3
from ..core.checks import Array
from ..core.errors import EstimationError, InputError, TimestampError
from ..core.estimation.eskf import ESKF, EskfConfig, NominalState
from ..core.estimation.imu import range_violation
from ..core.estimation.imu_sync import GyroAccelSync
from ..core.estimation.pose_sensor import PoseSensor
from ..core.estimation.sensors import Measurement, RangeSensor
from ..core.estimation.state import ACCEL_BIAS, ATTITUDE, GYRO_BIAS, POSITION, VELOCITY
from ..core.estimation.static_init import static_initialization
from . import msgs, topics
from .callback_guard import CallbackGuard
from .diagnostics import OK, WARN, DiagnosticsPublisher, Status
from .estimator_config import EstimatorNodeConfig
from .input_stats import StreamStats
from .node_main import run_node
from .package_node import PackageNode
from .params import declare_config
from .subscriptions import subscribe_draining

__all__ = ["EstimatorNode", "main"]

_DRAIN = 25
"""Most queued messages one callback handles (0.1 s of a 250 Hz stream): enough to skip most of
the executor's per-message overhead while catching up, short enough for other callbacks."""

_IMU_QUEUE = 5000
"""IMU subscription depth: 20 s of a 250 Hz stream may queue while the node catches up after a
stall, instead of being overwritten (KEEP_LAST) and lost."""


class EstimatorNode(PackageNode):
    """The ESKF as a node; see the module docstring. ``rejected`` counts ignored messages by kind,
    ``imu_stats`` the IMU input (count, rate, lag, gaps)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("estimator_node", allow_undeclared_parameters=False, **kwargs)
        self.config = declare_config(self, EstimatorNodeConfig)
        cfg = self.config
        self.filter: ESKF | None = None
        self.guard = CallbackGuard(self.get_logger())
        self.rejected = self.guard.rejected
        self.imu_stats = StreamStats()
        self.integrated = 0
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
        self._sync: GyroAccelSync | None = None
        if cfg.separate_imu_streams:
            self._sync = GyroAccelSync()
            self._subscribe(Imu, cfg.gyro_topic, "gyro", self._on_gyro, _IMU_QUEUE, self.imu_stats)
            self._subscribe(Imu, cfg.accel_topic, "accel", self._on_accel, _IMU_QUEUE)
        else:
            self._subscribe(Imu, cfg.imu_topic, "imu", self._on_imu, _IMU_QUEUE, self.imu_stats)
        self._subscribe(PoseWithCovarianceStamped, cfg.pose_topic, "pose", self._on_pose, 10)
        self._subscribe(Range, cfg.range_topic, "range", self._on_range, 100)
        self.diagnostics = DiagnosticsPublisher(self, "estimation", self.status)

    # --- input callbacks ------------------------------------------------------------------------
    def _subscribe(
        self,
        msg_type: Any,
        topic: str,
        kind: str,
        handle: Callable[[Any], None],
        depth: int,
        stats: StreamStats | None = None,
    ) -> None:
        """Each message is handled in the guard: a bad one (or a bug) is counted under ``kind``,
        logged and dropped, and the filter keeps its last good state. ``stats`` notes its lag.
        Queued messages are drained by one callback (:func:`.subscriptions.subscribe_draining`)."""

        def one(msg: Any, info: Any) -> None:
            self.guard.call(kind, handle, msg)
            if stats is not None:
                stats.note(info.get("source_timestamp"))

        subscribe_draining(self, msg_type, topic, one, depth, _DRAIN)

    def _imu_sample(self, msg: Imu, kind: str) -> msgs.ImuSample | None:
        """The converted sample, or ``None`` (counted as ``<kind> <sensor> out of range``, a
        throttle of its own) when it lies beyond the sensor's range."""
        s = msgs.imu_from_msg(msg, self.config.imu_frames or None)
        cfg = self.config
        gyro = s.gyro if kind != "accel" else np.zeros(3)  # RealSense: only one field is set
        accel = s.accel if kind != "gyro" else np.zeros(3)
        violation = range_violation(accel, gyro, cfg.accel_range, cfg.gyro_range)
        if violation is None:
            return s
        sensor, why = violation
        name = kind if kind == sensor else f"{kind} {sensor}"
        self.guard.reject(f"{name} out of range", InputError(why), f"ignoring an {kind} sample")
        return None

    def _on_imu(self, msg: Imu) -> None:
        s = self._imu_sample(msg, "imu")
        if s is not None:
            self._process(s.t, s.accel, s.gyro)

    def _on_gyro(self, msg: Imu) -> None:
        s = self._imu_sample(msg, "gyro")
        if s is not None and self._sync is not None:
            for t, a, w in self._sync.add_gyro(s.t, s.gyro):
                self._process(t, a, w)

    def _on_accel(self, msg: Imu) -> None:
        s = self._imu_sample(msg, "accel")
        if s is not None and self._sync is not None:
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
            # A configuration state, not a bad message: said once, then only counted.
            self.rejected["range"] = self.rejected.get("range", 0) + 1
            if self.rejected["range"] == 1:
                self.get_logger().warning(
                    "ranges arrive but no 'landmarks' parameter is set: they are ignored (and "
                    "counted in /diagnostics); give landmarks and landmark_ids to use them"
                )
            return
        m = msgs.range_from_msg(msg)
        self.filter.update(
            self._range_sensor, Measurement(np.array([m.landmark_id]), np.array([[m.distance]]))
        )

    # --- filter ---------------------------------------------------------------------------------
    def _process(self, t: float, accel: Array, gyro: Array) -> None:
        """Initialise from a still period, then predict (bridging gaps); publish at
        ``publish_rate``."""
        if self.filter is None:
            self._initialise(t, accel, gyro)
            return
        dt = t - self.filter.t
        if dt > self.config.max_dt:
            std_before = float(np.sqrt(np.max(np.diag(self.filter.P)[POSITION])))
            self.filter.bridge_gap(t, accel, gyro)
            self.imu_stats.note_gap(dt)
            std_after = float(np.sqrt(np.max(np.diag(self.filter.P)[POSITION])))
            self.guard.warn(
                f"IMU gap of {dt:.3f} s > max_dt {self.config.max_dt:g} s at {t:.3f} s: bridged, "
                f"position std {std_before:.3g} -> {std_after:.3g} m",
                cause="imu gap",
            )
        else:
            self.filter.predict_to(t, accel, gyro)
        self.integrated += 1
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

    # --- diagnostics -----------------------------------------------------------------------------
    def status(self) -> Status:
        """State, IMU rate and lag, rejections by kind and gaps (``/diagnostics``)."""
        values = {f"imu {k}": v for k, v in self.imu_stats.summary().items()}
        values["integrated"] = str(self.integrated)
        values.update({f"rejected {k}": str(n) for k, n in sorted(self.rejected.items())})
        if self._sync is not None:
            values["gyro samples not interpolated"] = str(self._sync.dropped)
        if self.filter is None:
            still = len(self._still)
            return Status(
                WARN, f"waiting for a still period to initialise ({still} samples)", values
            )
        std = np.sqrt(np.diag(self.filter.P))
        values["filter time [s]"] = f"{self.filter.t:.3f}"
        values["position std [m]"] = f"{float(np.max(std[POSITION])):.4g}"
        values["accel bias std [m/s^2]"] = f"{float(np.max(std[ACCEL_BIAS])):.4g}"
        rate = self.imu_stats.rate()
        return Status(OK, f"estimating from {rate:.0f} Hz IMU", values)


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``estimator_node``."""
    return run_node(EstimatorNode, argv)


if __name__ == "__main__":
    sys.exit(main())
