"""planner_node: receding-horizon informative planning for the UR5 from the estimator's belief.

Reads ``/joint_states``, ``/estimator/odometry``, ``/estimator/imu_biases`` and
``/estimator/covariance`` (profile ``imu_ipp``) once per tick (:mod:`.planner_inputs`), ``/imu``
(profile ``openvins`` with the shadow filter), ``/estimator/landmarks`` (``map_source = topic``)
and ``/camera/camera/color/camera_info`` (``sensor_model = camera``, ``camera_info_source =
topic``). Publishes ``/scaled_joint_trajectory_controller/joint_trajectory``, ``/planner/path``,
``/planner/tree`` and ``/diagnostics``. Services (std_srvs/Trigger): ``~/plan_now``, ``~/pause``
(cancels a plan in progress; the executing stretch finishes), ``~/stop`` (cancels it too and brings
the arm to rest within its acceleration limits, :mod:`imu_ipp_ros.core.arm.braking`; nothing is
published after it until ``~/resume``) and ``~/resume``.

Estimates are carried from ``estimator_frame`` into ``world_frame`` (:mod:`.frame_aligner`);
before every plan the aligned IMU pose must agree with FK at the joint state within
``max_pose_disagreement``. Planning runs in a worker thread
(:class:`~imu_ipp_ros.core.planning.receding.RecedingPlanner`); its result is collected on the
executor's thread when the worker signals a guard condition. Bad input, a stale estimate, a
disagreement, a second publisher on the trajectory topic (another commander) or ``/clock`` going
back are warned about, throttled per cause (:class:`~imu_ipp_ros.ros.callback_guard.
CallbackGuard`), and nothing is planned from them. Every trajectory passes the stitcher's
independent safety check right before it is published.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np
from nav_msgs.msg import Path
from rclpy.clock import JumpThreshold, TimeJump
from rclpy.duration import Duration
from sensor_msgs.msg import CameraInfo, Imu, PointCloud2
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from ..core.arm.braking import braking_motion
from ..core.arm.config import JOINT_NAMES
from ..core.arm.joint_motion import JointMotion
from ..core.errors import ImuIppError
from ..core.planning.receding import RecedingPlanner, Stretch
from . import msgs, topics
from . import planner_config as pc
from .callback_guard import CallbackGuard
from .diagnostics import DiagnosticsPublisher
from .frame_aligner import FrameAligner, resolve_alignment
from .node_main import run_node
from .package_node import PackageNode
from .planner_inputs import PlannerInputs
from .planner_status import PlannerStatus
from .subscriptions import subscribe_draining

__all__ = ["PlannerNode", "main"]


class PlannerNode(PackageNode):
    """The planner node (module docstring); ``stretches``, ``latencies``, ``published`` and
    ``warnings`` are kept for tests and the demo."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("planner_node", **kwargs)
        self.setup = pc.declare_setup(self)
        cfg = self.config = self.setup.config
        self.guard = CallbackGuard(self.get_logger())
        self.warnings = self.guard.warnings
        frame, mode = resolve_alignment(
            cfg.estimator_profile, cfg.estimator_frame, cfg.frame_alignment, cfg.world_frame
        )
        self.estimator_frame = frame
        self.aligner = FrameAligner(mode, cfg.world_frame, cfg.alignment)
        self.tracker = pc.make_belief_tracker(cfg, self.setup.scenario)
        self.inputs = PlannerInputs(
            self, self.tracker, self.aligner, frame, self.setup.ur5.fk, self.guard
        )
        self.landmarks = pc.initial_map(cfg, self.setup.scenario)
        self.intrinsics = cfg.camera if cfg.camera_info_source == "parameters" else None
        self.receding: RecedingPlanner | None = None
        self.rng = np.random.default_rng(cfg.seed)
        self.status = PlannerStatus(self)
        self.stretches: list[Stretch] = []
        self.latencies: list[float] = []
        self.published: list[JointMotion] = []  # every trajectory sent to the arm, stop included
        self.paused = self.stopped = self._force = False
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="planner")
        self._job: Future[tuple[Stretch, float]] | None = None
        # The compile (or cache load) of the kernels, paid before the first plan, in the worker.
        self._warm_up: Future[float] | None = (
            self._worker.submit(self._warm_up_planner) if cfg.warm_up else None
        )
        self.pub_traj = self.create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, 10)
        self.pub_path = self.create_publisher(Path, topics.PLANNER_PATH, 1)
        self.pub_tree = self.create_publisher(MarkerArray, topics.PLANNER_TREE, 1)
        if pc.uses_shadow_filter(cfg):
            subscribe_draining(self, Imu, topics.IMU, self._on_imu, 500)
        if cfg.map_source == "topic":
            self.create_subscription(PointCloud2, topics.LANDMARKS, self._on_landmarks, 1)
        if cfg.sensor_model == "camera" and cfg.camera_info_source == "topic":
            self.create_subscription(CameraInfo, topics.CAMERA_INFO, self._on_camera_info, 1)
        for name, handler in (("plan_now", self._srv_plan_now), ("pause", self._srv_pause),
                              ("stop", self._srv_stop), ("resume", self._srv_resume)):  # fmt: skip
            self.create_service(Trigger, f"~/{name}", handler)
        self.create_timer(cfg.tick_period, self._tick)
        # The worker signals this when a plan is done; it is collected on the executor's thread.
        self._done = self.create_guard_condition(self._collect)
        backwards = JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1))
        self._jump = self.get_clock().create_jump_callback(backwards, post_callback=self._on_jump)
        self.diagnostics = DiagnosticsPublisher(self, "planning", self.status.report)

    def now(self) -> float:
        """The node clock [s] (simulated with use_sim_time)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _warm_up_planner(self) -> float:
        tic = time.perf_counter()
        self.guard.call("the warm-up plan", self.setup.warm_up)
        seconds = time.perf_counter() - tic
        self.get_logger().info(f"planner warmed up in {seconds:.1f} s (kernels compiled or loaded)")
        return seconds

    @property
    def warming_up(self) -> bool:
        """Whether the start-up warm-up plan (``warm_up``) is still running."""
        return self._warm_up is not None and not self._warm_up.done()

    @property
    def busy(self) -> bool:
        """Whether a stretch is being planned (or planned and not yet published)."""
        return self._job is not None

    def _cancel(self) -> None:
        """Drop the plan in progress: the worker finishes it, its result is never published."""
        self._job = None

    # -- inputs read by callbacks ----------------------------------------------------------------
    def _on_imu(self, msg: Imu, _info: Any) -> None:
        sample = self.guard.call(topics.IMU, msgs.imu_from_msg, msg)
        if sample is not None:
            self.guard.call(topics.IMU, self.tracker.on_imu, sample.t, sample.accel, sample.gyro)

    def _on_landmarks(self, msg: PointCloud2) -> None:
        frames = [self.estimator_frame]
        pts = self.guard.call(topics.LANDMARKS, msgs.cloud_to_points, msg, frames)
        if pts is None:
            return
        pts = self.aligner.points(pts)
        if pts is None:
            return  # not aligned yet: the map waits with the estimate
        changed = self.landmarks is None or len(pts) != len(self.landmarks)
        if len(pts) and changed and not self.busy:
            self.landmarks, self.receding = pts, None  # rebuilt with the new map at the next tick

    def _on_camera_info(self, msg: CameraInfo) -> None:
        cam = self.guard.call(topics.CAMERA_INFO, msgs.camera_info_from_msg, msg)
        if cam is not None and self.intrinsics is None:
            self.intrinsics = pc.camera_params(cam, self.config.camera.noise_std)

    def _on_jump(self, jump: TimeJump) -> None:
        """``/clock`` went back: plans against the old clock are void."""
        if jump.delta.nanoseconds >= 0:
            return
        self._cancel()
        if self.receding is not None:
            self.receding.stop()
        self.inputs.clear_belief()
        self.guard.warn(
            f"the clock went back by {-jump.delta.nanoseconds * 1e-9:.3f} s (now {self.now():.3f}"
            " s): the receding-horizon state is reset and any plan in progress dropped",
            cause="clock jump",
        )

    # -- planning -----------------------------------------------------------------------------
    def _pipeline(self) -> RecedingPlanner | None:
        joints = self.inputs.joints
        if self.receding is None and self.landmarks is not None and joints is not None:
            self.receding = self.setup.pipeline(self.landmarks, self.intrinsics, joints.q)
        return self.receding

    def _tick(self) -> None:
        # A bug anywhere in a tick is reported and the next tick tries again: the node stays up.
        self.guard.call("the planning tick", self._tick_once)

    def _tick_once(self) -> None:
        self.inputs.poll()
        reason = self.status.blocker()
        if reason is not None or self.busy:
            return
        receding = self.guard.call("the planning pipeline", self._pipeline)
        if receding is None or not (self._force or receding.due(self.now())):
            return
        if not self.status.estimate_usable(receding):
            return
        assert self.inputs.belief is not None and self.inputs.joints is not None
        t_est, P, received = self.inputs.belief
        self._force = False
        now, rng = self.now(), self.rng
        q, t_q = self.inputs.joints.q.copy(), self.inputs.joints.t
        # The worker makes no ROS call but the guard condition's trigger; _collect publishes on
        # the executor's thread.
        job = self._worker.submit(
            lambda: (
                receding.next_stretch(lambda: now, lambda: q, t_est, P, rng, lambda: t_q),
                received,
            )
        )
        self._job = job
        job.add_done_callback(lambda _: self._done.trigger())

    def _collect(self) -> None:
        job = self._job
        if job is None or not job.done():
            return  # cancelled (pause, stop, clock jump): its result is dropped
        self._job = None
        try:
            stretch, received = job.result()
            if self.receding is not None and not (self.paused or self.stopped):
                self.publish(self.receding, stretch, received)
        except Exception as err:  # as in CallbackGuard.call: nothing is published, the node runs on
            self.guard.reject("plan", err, action="no trajectory published")

    def _send(self, m: JointMotion) -> bool:
        """Publish a checked motion to the arm unless another node commands it too."""
        other = self.status.other_commanders()
        if other:
            self.guard.warn(
                f"not commanding the arm: {', '.join(other)} also publish(es) on "
                f"{self.pub_traj.topic_name}; only one planner may command it",
                cause="another commander",
            )
            return False
        traj = msgs.joint_trajectory_to_msg(
            JOINT_NAMES, m.t - m.t[0], m.q, m.qd, m.qdd, stamp=m.t[0]
        )
        self.pub_traj.publish(traj)
        self.published.append(m)
        return True

    def publish(self, receding: RecedingPlanner, stretch: Stretch, received: float) -> None:
        """Gate once more (:meth:`RecedingPlanner.release`: re-timed to start now, at the joint
        state), publish trajectory, path and tree, and commit the motion."""
        joints = self.inputs.joints
        assert joints is not None
        m = receding.release(stretch, self.now(), joints.q, joints.t)
        if not self._send(m):
            return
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

    def _stop_motion(self) -> JointMotion:
        """The committed motion brought to rest from now, or a hold at the joint state.

        Raises:
            ImuIppError: no joint state yet, or the braking motion fails the safety check.
        """
        now, receding, joints = self.now(), self.receding, self.inputs.joints
        if joints is None:
            raise ImuIppError("no joint state received yet: nothing to stop")
        limits = self.setup.arm_settings.arm.limits
        if receding is not None and receding.executing(now):
            assert receding.committed is not None
            q, qd, qdd = (x[0] for x in receding.committed.evaluate([now]))
        else:
            q, qd, qdd = joints.q, np.zeros_like(joints.q), np.zeros_like(joints.q)
        m = braking_motion(now, q, qd, qdd, limits.acceleration)
        if receding is not None:
            receding.check(m, joints.q, joints.t)
        return m

    # -- services -----------------------------------------------------------------------------
    def _srv_plan_now(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self._force = not (self.paused or self.stopped)
        res.success = self._force
        res.message = (
            "planning requested" if self._force else "stopped" if self.stopped else "paused"
        )
        return res

    def _srv_pause(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self.paused = True
        self._cancel()
        res.success, res.message = True, "paused: the current stretch finishes, none follows"
        return res

    def _srv_stop(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self.stopped = True
        self._cancel()
        try:
            m = self._stop_motion()
        except ImuIppError as err:
            res.success, res.message = False, f"stopped planning, but no stop trajectory: {err}"
            self.guard.warn(res.message, cause="stop")
            return res
        if not self._send(m):
            res.success, res.message = False, "stopped planning; another node commands the arm"
            return res
        if self.receding is not None:
            self.receding.commit(m)  # the next stretch (after ~/resume) starts where this ends
        res.success = True
        res.message = f"stopping: at rest in {m.t[-1] - m.t[0]:.3f} s; ~/resume to plan again"
        return res

    def _srv_resume(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self.paused = self.stopped = False
        res.success, res.message = True, "resumed"
        return res

    def destroy_node(self) -> None:
        self._worker.shutdown(wait=True, cancel_futures=True)
        super().destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``planner_node``."""
    return run_node(PlannerNode, argv)
