"""What planner_node is doing and why not: the checks before a plan, and its ``/diagnostics``.

:meth:`PlannerStatus.blocker` names the first thing that keeps the node from planning (stopped,
paused, waiting for ``/clock``, another commander, waiting for joint states / an estimate / the
alignment / the map); :meth:`PlannerStatus.estimate_usable` gates the estimate itself (stale, from
the future, or disagreeing with FK at the joint state). Each reason is warned about once per cause
and second (the guard's throttle) and kept for :meth:`PlannerStatus.report`, which also gives the
rejection counts by kind, the last warning, the alignment and the latest planning latency.
"""

from __future__ import annotations

from collections import deque
from typing import Any, Protocol

import numpy as np
from rclpy.clock import Clock
from rclpy.publisher import Publisher

from ..core.arm.joint_motion import JointMotion
from ..core.planning.receding import RecedingPlanner
from .callback_guard import CallbackGuard
from .diagnostics import ERROR, OK, WARN, Status
from .frame_aligner import FrameAligner
from .planner_config import PlannerNodeConfig
from .planner_inputs import PlannerInputs

__all__ = ["PlannerStatus", "PlannerView"]


class PlannerView(Protocol):
    """What :class:`PlannerStatus` reads of the planner node (``PlannerNode`` is one); a protocol,
    so that this module does not import planner_node, which imports it."""

    config: PlannerNodeConfig
    inputs: PlannerInputs
    aligner: FrameAligner
    guard: CallbackGuard
    warnings: deque[str]
    pub_traj: Publisher
    estimator_frame: str
    landmarks: Any
    receding: RecedingPlanner | None
    published: list[JointMotion]
    latencies: list[float]
    paused: bool
    stopped: bool

    @property
    def busy(self) -> bool: ...
    @property
    def warming_up(self) -> bool: ...
    def now(self) -> float: ...
    def get_parameter(self, name: str) -> Any: ...
    def get_clock(self) -> Clock: ...
    def get_logger(self) -> Any: ...
    def get_name(self) -> str: ...
    def get_namespace(self) -> str: ...
    def get_publishers_info_by_topic(self, topic_name: str) -> list[Any]: ...


_NO_CLOCK = "waiting for /clock (use_sim_time is true)"


class PlannerStatus:
    """The planner node's checks and report (module docstring).

    Args:
        node: The planner node (:class:`PlannerView`).

    Attributes:
        reason: Why the node did not plan at its last tick (``None``: it could).
        disagreement: The last pose disagreement ``(distance [m], angle [rad])`` checked.
    """

    def __init__(self, node: PlannerView) -> None:
        self.node = node
        self.reason: str | None = None
        self.disagreement: tuple[float, float] | None = None
        self._said_clock = False

    def _waiting_for_clock(self) -> bool:
        """use_sim_time without a /clock yet (said once; then only in /diagnostics). The tick
        timer runs on that clock, so :meth:`report`, on a steady timer, is what notices."""
        use_sim_time = self.node.get_parameter("use_sim_time").value
        waiting = bool(use_sim_time) and self.node.get_clock().now().nanoseconds == 0
        if waiting and not self._said_clock:
            self._said_clock = True
            self.node.get_logger().warning(_NO_CLOCK)
        return waiting

    def other_commanders(self) -> list[str]:
        """The other nodes publishing on the trajectory topic. This node has one publisher there,
        so a second one under its own name is another node of the same name (``ros2 run
        imu_ipp_ros planner_node`` started twice)."""
        node = self.node
        infos = node.get_publishers_info_by_topic(node.pub_traj.topic_name)
        me = (node.get_name(), node.get_namespace())
        names = [f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos]
        mine = [
            n for n, i in zip(names, infos, strict=True) if (i.node_name, i.node_namespace) == me
        ]
        others = [
            n for n, i in zip(names, infos, strict=True) if (i.node_name, i.node_namespace) != me
        ]
        return others + [f"{n} (another node of this name)" for n in mine[1:]]

    def blocker(self) -> str | None:
        """Why not to plan now, or ``None`` (warned about where the operator must act)."""
        node, inputs = self.node, self.node.inputs
        if node.stopped:
            reason = "stopped: call ~/resume to plan again"
        elif node.paused:
            reason = "paused: call ~/resume to plan again"
        elif self._waiting_for_clock():
            reason = _NO_CLOCK
        elif others := self.other_commanders():
            reason = f"another node commands the arm: {', '.join(others)}"
            node.guard.warn(f"not planning: {reason}", cause="another commander")
        elif node.warming_up:
            reason = "warming up: compiling (first run on this machine) or loading the kernels"
        elif inputs.joints is None:
            reason = "waiting for joint states"
        elif inputs.estimate is None and inputs.odometry_seen:
            why = node.aligner.refusal or "waiting for a still window"
            reason = f"waiting for the frame alignment: {why}"
            if node.aligner.refusal and not node.aligner.refusal.startswith("collecting"):
                node.guard.warn(f"frame alignment refused: {node.aligner.refusal}", "alignment")
        elif inputs.belief is None:
            reason = "waiting for an estimate"
        elif node.landmarks is None:
            reason = "waiting for the map (/estimator/landmarks)"
        else:
            reason = None
        self.reason = reason
        return reason

    def estimate_usable(self, receding: RecedingPlanner) -> bool:
        """The estimate is recent, not from the future, and agrees with FK (warned otherwise)."""
        node, inputs = self.node, self.node.inputs
        assert inputs.belief is not None and inputs.joints is not None
        age, max_age = node.now() - inputs.belief[0], node.config.max_estimate_age
        if age > max_age:
            self.reason = f"estimate is stale: age {age:.3f} s > max_estimate_age {max_age:g} s"
            node.guard.warn(f"{self.reason}; not planning", cause="stale estimate")
            return False
        if age < -max_age:
            self.reason = f"estimate is stamped {-age:.3f} s in the future (did the clock jump?)"
            node.guard.warn(f"{self.reason}; not planning", cause="estimate from the future")
            return False
        if inputs.estimate is None:
            return True
        q = inputs.joints.q
        committed = receding.committed
        if committed is not None and committed.t_start <= inputs.estimate.t <= committed.t_end:
            q = committed.evaluate([inputs.estimate.t])[0][0]  # where the arm was at the stamp
        dp, dth, p_est, p_fk = inputs.pose_disagreement(q)
        self.disagreement = (dp, dth)
        tol = node.config.max_pose_disagreement
        if dp > tol.position or dth > tol.rotation:
            self.reason = (
                f"the estimated IMU pose disagrees with FK at the joint state by {dp:.3f} m and "
                f"{dth:.3f} rad (max_pose_disagreement {tol.position:g} m, {tol.rotation:g} rad):"
                f" estimate at {np.round(p_est, 3).tolist()} m, FK at {np.round(p_fk, 3).tolist()}"
                " m in world_frame; check the IMU mount, the frame alignment or the estimator"
            )
            node.guard.warn(f"not planning: {self.reason}", cause="pose disagreement")
            return False
        return True

    def report(self) -> Status:
        """The node's ``/diagnostics`` status."""
        node = self.node
        values = dict(node.aligner.describe())
        values["estimator frame"] = node.estimator_frame
        values["trajectories published"] = str(len(node.published))
        values.update({f"rejected {k}": str(n) for k, n in sorted(node.guard.rejected.items())})
        if node.warnings:
            values["last warning"] = node.warnings[-1]
        if node.latencies:
            values["last latency [s]"] = f"{node.latencies[-1]:.3f}"
        if self.disagreement is not None:
            dp, dth = self.disagreement
            values["pose disagreement (m, rad)"] = f"{dp:.4f}, {dth:.4f}"
        if self._waiting_for_clock():
            return Status(WARN, _NO_CLOCK, values)
        receding = node.receding
        executing = receding is not None and receding.executing(node.now())
        if node.busy:
            return Status(OK, "planning the next stretch", values)
        if self.reason is not None:
            level = ERROR if self.reason.startswith("another node") else WARN
            if node.paused or (executing and not node.stopped):
                level = OK
            return Status(level, self.reason, values)
        return Status(OK, "executing" if executing else "idle: waiting until a plan is due", values)
