"""planner_node: receding-horizon informative planning for the UR5 from the estimator's belief.

Subscribes ``/estimator/odometry``, ``/estimator/imu_biases``, ``/estimator/covariance`` (profile
``imu_ipp``), ``/imu`` (profile ``openvins`` with the shadow filter), ``/joint_states``,
``/estimator/landmarks`` (``map_source = topic``) and ``/camera/camera/color/camera_info``
(``sensor_model = camera``, ``camera_info_source = topic``). Publishes
``/scaled_joint_trajectory_controller/joint_trajectory``, ``/planner/path`` and ``/planner/tree``.
Services ``~/plan_now``, ``~/pause``, ``~/resume`` (std_srvs/Trigger).

Planning runs in a worker thread (:class:`~imu_ipp_ros.core.planning.receding.RecedingPlanner`),
so callbacks keep flowing while a stretch is planned. Bad input (NaN or non-PSD covariance, an
unknown frame, a joint state missing a joint, a stale estimate) is logged as a warning naming the
problem; the node keeps the last good state and never plans from invalid data. Every trajectory
passes the stitcher's independent safety check right before it is published.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np
from nav_msgs.msg import Odometry, Path
from numpy.typing import NDArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Imu, JointState, PointCloud2
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from ..core.arm.config import JOINT_NAMES
from ..core.arm.ur5 import UR5
from ..core.errors import ImuIppError
from ..core.planning.receding import RecedingPlanner, Stretch
from . import conversions as cv
from .belief_input import BeliefTracker, ShadowBiasFilter
from .node_main import run_node
from .params import check_no_unknown_overrides, declare_config
from .planner_config import (
    PRIOR_SPECS,
    CameraParams,
    PlannerNodeConfig,
    build_receding_planner,
    declare_planner_settings,
    load_inputs,
    load_landmarks,
    make_sensor,
)

Array = NDArray[np.float64]
TRAJECTORY_TOPIC = "/scaled_joint_trajectory_controller/joint_trajectory"
_POLL_S = 0.005  # how often a finished plan is collected [s, steady clock]


class PlannerNode(Node):
    """The planner node (module docstring); ``stretches`` and ``warnings`` are kept for tests."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("planner_node", **kwargs)
        self.config = declare_config(
            self, PlannerNodeConfig, specs=PRIOR_SPECS, check_unknown=False
        )
        self.settings = declare_planner_settings(self)
        check_no_unknown_overrides(self)
        self.scenario, self.arm_settings = load_inputs(self.config)
        self.ur5 = UR5.from_config(self.arm_settings.arm)
        cfg = self.config
        self.landmarks: Array | None = (
            (load_landmarks(cfg.landmarks_file) if cfg.landmarks_file else self.scenario.landmarks)
            if cfg.map_source == "file"
            else None
        )
        self.intrinsics: CameraParams | None = (
            cfg.camera if cfg.camera_info_source == "parameters" else None
        )
        shadow = (
            ShadowBiasFilter(self.scenario.imu, cfg.prior, cfg.shadow_position_std)
            if cfg.estimator_profile == "openvins" and cfg.openvins_bias_source == "shadow_filter"
            else None
        )
        self.tracker = BeliefTracker(cfg.estimator_profile, cfg.prior, shadow)
        self.receding: RecedingPlanner | None = None
        self.rng = np.random.default_rng(cfg.seed)
        self.warnings: deque[str] = deque(maxlen=100)
        self.stretches: list[Stretch] = []
        self.latencies: list[float] = []
        self.paused = False
        self._force = False
        self._joints: cv.JointStateSample | None = None
        self._belief: tuple[float, Array, float] | None = None  # (stamp, P, wall time received)
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="planner")
        self._job: Future[tuple[Stretch, float]] | None = None
        self.pub_traj = self.create_publisher(JointTrajectory, TRAJECTORY_TOPIC, 10)
        self.pub_path = self.create_publisher(Path, "/planner/path", 1)
        self.pub_tree = self.create_publisher(MarkerArray, "/planner/tree", 1)
        sub = self.create_subscription
        sub(Odometry, "/estimator/odometry", self._on_odometry, 50)
        sub(Imu, "/estimator/imu_biases", self._on_biases, 50)
        sub(Float64MultiArray, "/estimator/covariance", self._on_covariance, 50)
        sub(JointState, "/joint_states", self._on_joints, 50)
        if cfg.estimator_profile == "openvins" and cfg.openvins_bias_source == "shadow_filter":
            sub(Imu, "/imu", self._on_imu, 500)
        if cfg.map_source == "topic":
            sub(PointCloud2, "/estimator/landmarks", self._on_landmarks, 1)
        if cfg.sensor_model == "camera" and cfg.camera_info_source == "topic":
            sub(CameraInfo, "/camera/camera/color/camera_info", self._on_camera_info, 1)
        for name, handler in (
            ("~/plan_now", self._srv_plan_now),
            ("~/pause", self._srv_pause),
            ("~/resume", self._srv_resume),
        ):
            self.create_service(Trigger, name, handler)
        self.create_timer(cfg.tick_period, self._tick)
        # Results are collected (published, logged) on the executor's thread, never the worker's.
        self.create_timer(_POLL_S, self._collect, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # -- helpers ------------------------------------------------------------------------------
    def now(self) -> float:
        """The node clock [s] (simulated with use_sim_time)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def warn(self, text: str) -> None:
        """Log a warning about bad input and keep it in ``warnings``."""
        self.warnings.append(text)
        self.get_logger().warning(text)

    def _guard(self, what: str, fn: Any, *args: Any) -> Any:
        try:
            return fn(*args)
        except ImuIppError as err:
            self.warn(f"ignoring {what}: {err}")
            return None

    @property
    def busy(self) -> bool:
        """Whether a stretch is being planned (or planned and not yet published)."""
        return self._job is not None

    # -- inputs -------------------------------------------------------------------------------
    def _on_joints(self, msg: JointState) -> None:
        sample = self._guard("/joint_states", cv.joint_state_from_msg, msg, JOINT_NAMES)
        if sample is not None:
            self._joints = sample

    def _on_odometry(self, msg: Odometry) -> None:
        frames = [self.config.world_frame]
        odom = self._guard("/estimator/odometry", cv.odometry_from_msg, msg, frames)
        if odom is not None:
            self._track("odometry", self.tracker.on_odometry, odom)

    def _on_biases(self, msg: Imu) -> None:
        out = self._guard("/estimator/imu_biases", cv.biases_from_msg, msg)
        if out is not None:
            self._track("biases", self.tracker.on_biases, out[3], out[4])

    def _on_covariance(self, msg: Float64MultiArray) -> None:
        P = self._guard("/estimator/covariance", cv.covariance_from_msg, msg)
        if P is not None:
            self._track("/estimator/covariance", self.tracker.on_covariance, P)

    def _on_imu(self, msg: Imu) -> None:
        s = self._guard("/imu", cv.imu_from_msg, msg)
        if s is not None:
            self._track("/imu in the shadow filter", self.tracker.on_imu, s.t, s.accel, s.gyro)

    def _track(self, what: str, fn: Any, *args: Any) -> None:
        before = self.tracker.belief
        self._guard(what, fn, *args)
        if self.tracker.belief is not before and self.tracker.belief is not None:
            self._belief = (*self.tracker.belief, time.perf_counter())

    def _on_landmarks(self, msg: PointCloud2) -> None:
        pts = self._guard(
            "/estimator/landmarks", cv.cloud_to_points, msg, [self.config.world_frame]
        )
        if pts is None:
            return
        changed = self.landmarks is None or len(pts) != len(self.landmarks)
        if len(pts) and changed and not self.busy:
            self.landmarks, self.receding = pts, None  # rebuilt with the new map at the next tick

    def _on_camera_info(self, msg: CameraInfo) -> None:
        cam = self._guard("camera_info", cv.camera_info_from_msg, msg)
        if cam is not None and self.intrinsics is None:
            K, noise = cam.K, self.config.camera.noise_std
            self.intrinsics = CameraParams(K[0, 0], K[1, 1], K[0, 2], K[1, 2], cam.width, cam.height, noise)  # fmt: skip

    # -- planning -----------------------------------------------------------------------------
    def _pipeline(self) -> RecedingPlanner | None:
        if self.receding is None and self.landmarks is not None and self._joints is not None:
            if self.config.sensor_model == "camera" and self.intrinsics is None:
                return None
            sensor = make_sensor(self.config, self.scenario, self.landmarks, self.intrinsics)
            R_ref = None
            if self.config.orientation_reference == "start":
                R_ref = self.ur5.fk(self._joints.q)[:3, :3]
            self.receding, _ = build_receding_planner(
                self.settings,
                self.config,
                self.scenario,
                self.arm_settings,
                sensor,
                R_ref,
                self.ur5,
            )
        return self.receding

    def _tick(self) -> None:
        if self.paused or self.busy or self._joints is None or self._belief is None:
            return
        receding = self._guard("the planning pipeline", self._pipeline)
        if receding is None or not (self._force or receding.due(self.now())):
            return
        t_est, P, received = self._belief
        age = self.now() - t_est
        if age > self.config.max_estimate_age:
            self.warn(
                f"estimate is stale: age {age:.3f} s > max_estimate_age {self.config.max_estimate_age:g} s; not planning"
            )
            return
        self._force = False
        now, q = self.now(), self._current_q().copy()
        self._job = self._worker.submit(self._plan, receding, now, q, t_est, P, received)

    def _plan(
        self,
        receding: RecedingPlanner,
        now: float,
        q: Array,
        t_est: float,
        P: Array,
        received: float,
    ) -> tuple[Stretch, float]:
        """The worker thread's job. It makes no ROS call at all (not even the clock: with an events
        executor that deadlocks); :meth:`_collect` publishes on the executor's thread."""
        return receding.next_stretch(lambda: now, lambda: q, t_est, P, self.rng), received

    def _collect(self) -> None:
        job = self._job
        if job is None or not job.done():
            return
        self._job = None
        try:
            stretch, received = job.result()
            if self.receding is not None:
                self.publish(self.receding, stretch, received)
        except ImuIppError as err:
            self.warn(f"no trajectory published: {err}")

    def _current_q(self) -> Array:
        assert self._joints is not None
        return self._joints.q

    def publish(self, receding: RecedingPlanner, stretch: Stretch, received: float) -> None:
        """Check once more, publish trajectory, path and tree, and commit the motion.

        The published trajectory starts now (the stitched motion's remainder), at the joint state.
        """
        now, m = self.now(), stretch.motion
        if now > m.t_start and receding.executing(now):
            m = m.after(now)  # planning took a while: continue from where the arm is now
        elif now > stretch.start.t0:
            m = m.after(stretch.start.t0).shifted(now - stretch.start.t0)  # arm waits at t0's pose
        receding.check(m, self._current_q())  # the last gate: raises rather than publish
        self.pub_traj.publish(
            cv.joint_trajectory_to_msg(JOINT_NAMES, m.t - m.t[0], m.q, m.qd, m.qdd, stamp=m.t[0])
        )
        receding.commit(m)
        self.latencies.append(time.perf_counter() - received)
        self.stretches.append(stretch)
        plan, frame = stretch.plan, self.config.world_frame
        traj = plan.trajectory
        self.pub_path.publish(cv.path_to_msg(traj.t, traj.p, traj.R, frame))
        if plan.tree is not None:
            self.pub_tree.publish(
                cv.tree_to_markers(
                    plan.tree.p, plan.tree.parent, plan.waypoint_positions, frame, m.t[0]
                )
            )

    # -- services -----------------------------------------------------------------------------
    def _srv_plan_now(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self._force = not self.paused
        res.success, res.message = self._force, "planning requested" if self._force else "paused"
        return res

    def _srv_pause(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self.paused = True
        res.success, res.message = True, "paused: the current stretch finishes, none follows"
        return res

    def _srv_resume(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self.paused = False
        res.success, res.message = True, "resumed"
        return res

    def destroy_node(self) -> None:
        self._worker.shutdown(wait=True, cancel_futures=True)
        super().destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``planner_node``."""
    return run_node(PlannerNode, argv)
