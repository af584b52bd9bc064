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
problem, throttled per cause (:class:`~imu_ipp_ros.ros.callback_guard.CallbackGuard`); the node
keeps the last good state and never plans from invalid data. Every trajectory
passes the stitcher's independent safety check right before it is published.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from functools import partial
from typing import Any

import numpy as np
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Imu, JointState, PointCloud2
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from ..core.arm.config import JOINT_NAMES
from ..core.checks import Array
from ..core.planning.receding import RecedingPlanner, Stretch
from . import msgs, topics
from . import planner_config as pc
from .callback_guard import CallbackGuard
from .node_main import run_node

__all__ = ["PlannerNode", "main"]

_POLL_S = 0.005  # how often a finished plan is collected [s, steady clock]


class PlannerNode(Node):
    """The planner node (module docstring); ``stretches`` and ``warnings`` are kept for tests."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("planner_node", **kwargs)
        self.setup = pc.declare_setup(self)
        cfg = self.config = self.setup.config
        self.landmarks = pc.initial_map(cfg, self.setup.scenario)
        self.intrinsics = cfg.camera if cfg.camera_info_source == "parameters" else None
        self.tracker = tr = pc.make_belief_tracker(cfg, self.setup.scenario)
        self.receding: RecedingPlanner | None = None
        self.rng = np.random.default_rng(cfg.seed)
        self.guard = CallbackGuard(self.get_logger())
        self.warnings = self.guard.warnings
        self.stretches: list[Stretch] = []
        self.latencies: list[float] = []
        self.paused = self._force = False
        self._joints: msgs.JointStateSample | None = None
        self._belief: tuple[float, Array, float] | None = None  # (stamp, P, wall time received)
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="planner")
        self._job: Future[tuple[Stretch, float]] | None = None
        self.pub_traj = self.create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, 10)
        self.pub_path = self.create_publisher(Path, topics.PLANNER_PATH, 1)
        self.pub_tree = self.create_publisher(MarkerArray, topics.PLANNER_TREE, 1)
        joints = partial(msgs.joint_state_from_msg, names=JOINT_NAMES)
        odometry = partial(msgs.odometry_from_msg, frames=[cfg.world_frame])
        inputs: list[tuple[Any, str, Callable[[Any], Any], Callable[[Any], None]]] = [
            (JointState, topics.JOINT_STATES, joints, lambda j: setattr(self, "_joints", j)),
            (Odometry, topics.ODOMETRY, odometry, tr.on_odometry),
            (Imu, topics.IMU_BIASES, msgs.biases_from_msg, lambda b: tr.on_biases(b.P_bf, b.P_bw)),
            (Float64MultiArray, topics.COVARIANCE, msgs.covariance_from_msg, tr.on_covariance),
        ]
        if pc.uses_shadow_filter(cfg):
            shadow = (Imu, topics.IMU, msgs.imu_from_msg, lambda s: tr.on_imu(s.t, s.accel, s.gyro))
            inputs.append(shadow)
        for msg_type, topic, parse, feed in inputs:
            depth = 500 if topic == topics.IMU else 50
            self.create_subscription(msg_type, topic, self._input(topic, parse, feed), depth)
        if cfg.map_source == "topic":
            self.create_subscription(PointCloud2, topics.LANDMARKS, self._on_landmarks, 1)
        if cfg.sensor_model == "camera" and cfg.camera_info_source == "topic":
            self.create_subscription(CameraInfo, topics.CAMERA_INFO, self._on_camera_info, 1)
        self.create_service(Trigger, "~/plan_now", self._srv_plan_now)
        self.create_service(Trigger, "~/pause", self._srv_pause)
        self.create_service(Trigger, "~/resume", self._srv_resume)
        self.create_timer(cfg.tick_period, self._tick)
        # Results are collected (published, logged) on the executor's thread, never the worker's.
        self.create_timer(_POLL_S, self._collect, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # -- helpers ------------------------------------------------------------------------------
    def now(self) -> float:
        """The node clock [s] (simulated with use_sim_time)."""
        return self.get_clock().now().nanoseconds * 1e-9

    @property
    def busy(self) -> bool:
        """Whether a stretch is being planned (or planned and not yet published)."""
        return self._job is not None

    # -- inputs -------------------------------------------------------------------------------
    def _input(
        self, topic: str, parse: Callable[[Any], Any], feed: Callable[[Any], None]
    ) -> Callable[[Any], None]:
        """A callback: parse (warn and drop on bad input), feed (the joint state, or the belief
        tracker), and note when the tracker assembled a new belief."""

        def callback(msg: Any) -> None:
            value = self.guard.call(topic, parse, msg)
            if value is None:
                return
            before = self.tracker.belief
            self.guard.call(topic, feed, value)
            if self.tracker.belief is not before and self.tracker.belief is not None:
                self._belief = (*self.tracker.belief, time.perf_counter())

        return callback

    def _on_landmarks(self, msg: PointCloud2) -> None:
        frames = [self.config.world_frame]
        pts = self.guard.call(topics.LANDMARKS, msgs.cloud_to_points, msg, frames)
        if pts is None:
            return
        changed = self.landmarks is None or len(pts) != len(self.landmarks)
        if len(pts) and changed and not self.busy:
            self.landmarks, self.receding = pts, None  # rebuilt with the new map at the next tick

    def _on_camera_info(self, msg: CameraInfo) -> None:
        cam = self.guard.call(topics.CAMERA_INFO, msgs.camera_info_from_msg, msg)
        if cam is not None and self.intrinsics is None:
            self.intrinsics = pc.camera_params(cam, self.config.camera.noise_std)

    # -- planning -----------------------------------------------------------------------------
    def _pipeline(self) -> RecedingPlanner | None:
        if self.receding is None and self.landmarks is not None and self._joints is not None:
            self.receding = self.setup.pipeline(self.landmarks, self.intrinsics, self._joints.q)
        return self.receding

    def _tick(self) -> None:
        if self.paused or self.busy or self._joints is None or self._belief is None:
            return
        receding = self.guard.call("the planning pipeline", self._pipeline)
        if receding is None or not (self._force or receding.due(self.now())):
            return
        t_est, P, received = self._belief
        age, max_age = self.now() - t_est, self.config.max_estimate_age
        if age > max_age:
            self.guard.warn(
                f"estimate is stale: age {age:.3f} s > max_estimate_age {max_age:g} s; not planning",
                cause="stale estimate",
            )
            return
        self._force = False
        now, q, t_q, rng = self.now(), self._joints.q.copy(), self._joints.t, self.rng
        # The worker makes no ROS call at all (not even the clock: with an events executor that
        # deadlocks); _collect publishes on the executor's thread.
        self._job = self._worker.submit(
            lambda: (
                receding.next_stretch(lambda: now, lambda: q, t_est, P, rng, lambda: t_q),
                received,
            )
        )

    def _collect(self) -> None:
        job = self._job
        if job is None or not job.done():
            return
        self._job = None
        try:
            stretch, received = job.result()
            if self.receding is not None:
                self.publish(self.receding, stretch, received)
        except Exception as err:  # as in CallbackGuard.call: nothing is published, the node runs on
            self.guard.reject("plan", err, action="no trajectory published")

    def publish(self, receding: RecedingPlanner, stretch: Stretch, received: float) -> None:
        """Gate once more (:meth:`RecedingPlanner.release`: re-timed to start now, at the joint
        state), publish trajectory, path and tree, and commit the motion."""
        assert self._joints is not None
        m = receding.release(stretch, self.now(), self._joints.q, self._joints.t)
        self.pub_traj.publish(
            msgs.joint_trajectory_to_msg(JOINT_NAMES, m.t - m.t[0], m.q, m.qd, m.qdd, stamp=m.t[0])
        )
        receding.commit(m)
        self.latencies.append(time.perf_counter() - received)
        self.stretches.append(stretch)
        plan, frame = stretch.plan, self.config.world_frame
        traj = plan.trajectory
        self.pub_path.publish(msgs.path_to_msg(traj.t, traj.p, traj.R, frame))
        if plan.tree is not None:
            tree, waypoints = plan.tree, plan.waypoint_positions
            self.pub_tree.publish(
                msgs.tree_to_markers(tree.p, tree.parent, waypoints, frame, m.t[0])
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
