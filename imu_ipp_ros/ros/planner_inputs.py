"""What planner_node plans from: the latest joint state and the latest estimate, in world_frame.

Read once per tick (:class:`~.subscriptions.PolledSubscription`, so the planner's load does not
grow with the input rates), checked (:class:`~.callback_guard.CallbackGuard`: a bad message is
warned about, counted and dropped), carried from the estimator's frame into ``world_frame``
(:class:`~.frame_aligner.FrameAligner`) and assembled into the 21×21 start belief
(:class:`~.belief_input.BeliefTracker`). :meth:`PlannerInputs.pose_disagreement` compares the
aligned estimate of the IMU pose with FK, the gate before every plan.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from ..core.arm.config import JOINT_NAMES
from ..core.checks import Array
from ..core.estimation.alignment import pose_disagreement
from . import msgs, topics
from .belief_input import BeliefTracker
from .callback_guard import CallbackGuard
from .frame_aligner import FrameAligner
from .subscriptions import PolledSubscription

__all__ = ["PlannerInputs"]


class PlannerInputs:
    """The planner's polled inputs (module docstring).

    Args:
        node: The planner node (the subscriptions are its own).
        tracker: The profile's belief assembler.
        aligner: The estimator frame's alignment.
        estimator_frame: The frame the odometry and landmarks must be in.
        fk: ``q -> T_WI`` (4, 4): the IMU pose of a joint state (FK and the mount).
        guard: Where bad input is reported.

    Attributes:
        joints: The latest good joint state (``None`` before one).
        estimate: The latest estimate carried into ``world_frame`` (``None`` before an alignment).
        belief: ``(stamp [s], P (21, 21), perf_counter when assembled)`` or ``None``.
        odometry_seen: Whether any odometry has arrived (to tell "no estimate" from "not aligned").
    """

    def __init__(
        self,
        node: Node,
        tracker: BeliefTracker,
        aligner: FrameAligner,
        estimator_frame: str,
        fk: Callable[[Array], Array],
        guard: CallbackGuard,
    ) -> None:
        self.tracker, self.aligner, self.fk, self.guard = tracker, aligner, fk, guard
        self.joints: msgs.JointStateSample | None = None
        self.estimate: msgs.OdometryEstimate | None = None
        self.belief: tuple[float, Array, float] | None = None
        self.odometry_seen = False
        self._parse_joints = partial(msgs.joint_state_from_msg, names=JOINT_NAMES)
        self._parse_odometry = partial(msgs.odometry_from_msg, frames=[estimator_frame])
        self._subs = {
            topics.JOINT_STATES: PolledSubscription(node, JointState, topics.JOINT_STATES),
            topics.IMU_BIASES: PolledSubscription(node, Imu, topics.IMU_BIASES),
            topics.ODOMETRY: PolledSubscription(node, Odometry, topics.ODOMETRY),
            topics.COVARIANCE: PolledSubscription(node, Float64MultiArray, topics.COVARIANCE),
        }

    def _latest(self, topic: str, parse: Callable[[Any], Any]) -> Any:
        msg = self._subs[topic].latest()
        return None if msg is None else self.guard.call(topic, parse, msg)

    def poll(self) -> None:
        """Read what arrived since the last tick (biases before odometry before covariance, so a
        belief assembles from one tick's messages) and try a pending alignment."""
        joints = self._latest(topics.JOINT_STATES, self._parse_joints)
        if joints is not None:
            self.joints = joints
            self.aligner.add_joints(joints.t, joints.q, self.fk(joints.q))
        biases = self._latest(topics.IMU_BIASES, msgs.biases_from_msg)
        if biases is not None:
            self.guard.call(topics.IMU_BIASES, self.tracker.on_biases, biases.P_bf, biases.P_bw)
        before = self.tracker.belief
        odom = self._latest(topics.ODOMETRY, self._parse_odometry)
        if odom is not None:
            self.odometry_seen = True
            aligned, reset = self.aligner.add_odometry(odom)
            if reset is not None:
                self.guard.warn(f"{reset}: aligning the frames again", cause="estimator reset")
                self.clear_belief()
            if aligned is not None:
                self.estimate = aligned
                self.guard.call(topics.ODOMETRY, self.tracker.on_odometry, aligned)
        P = self._latest(topics.COVARIANCE, msgs.covariance_from_msg)
        if P is not None:
            P_world = self.guard.call(topics.COVARIANCE, self.aligner.covariance, P)
            if P_world is not None:
                self.guard.call(topics.COVARIANCE, self.tracker.on_covariance, P_world)
        if self.tracker.belief is not before and self.tracker.belief is not None:
            self.belief = (*self.tracker.belief, time.perf_counter())
        self.aligner.try_align()

    def clear_belief(self) -> None:
        """Forget the estimate and the belief (an estimator reset, a clock jump)."""
        self.estimate = self.belief = self.tracker.belief = None

    def pose_disagreement(self, q: Array) -> tuple[float, float, Array, Array]:
        """``(distance [m], angle [rad], estimated p_W, FK p_W)`` of the latest aligned estimate
        against FK at the joint state ``q`` (the arm's configuration at the estimate's stamp)."""
        assert self.estimate is not None
        T = self.fk(q)
        e = self.estimate
        dp, dth = pose_disagreement(e.p, e.R, T[:3, 3], T[:3, :3])
        return dp, dth, np.asarray(e.p), T[:3, 3]
