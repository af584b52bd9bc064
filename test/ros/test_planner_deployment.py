"""planner_node on a rig as a user has it: an estimator in its own frame, ~/stop and ~/pause while
the arm moves, simulated time going back, a second commander, a flood of bad input, parameters.

No result here depends on the machine's speed: every plan is a 4-node tree (``FAST`` of
test_planner_node, or 30 nodes where a plan must be caught in progress), the kernels are compiled
before the first test (``planner_compiled``), every wait is for an event with a generous timeout
(a loaded machine only makes it return later), and "nothing follows" is checked after the event it
would have followed (the cancelled plan finished, the stop motion executed)."""

from __future__ import annotations

import re
import time
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry, Path
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, PointCloud2
from test_planner_node import Feeder, planner_compiled, planner_params  # noqa: F401 (a fixture)
from trajectory_msgs.msg import JointTrajectory

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.arm.config import JOINT_NAMES, load_arm_settings
from imu_ipp_ros.core.arm.joint_motion import JointMotion, check_motion
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.config import config_path
from imu_ipp_ros.core.errors import ConfigError
from imu_ipp_ros.ros import msgs, topics
from imu_ipp_ros.ros.planner_node import PlannerNode

LIMITS = load_arm_settings(config_path("arm.yaml")).arm.limits


@pytest.fixture(scope="module")
def arm() -> UR5:
    return UR5.from_config(load_arm_settings(config_path("arm.yaml")).arm)


def _T(R: np.ndarray, t: Any) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


class Rig:
    """An arm that executes the published trajectories as the UR driver does, and a ROVIO-like
    estimator that sees the IMU pose ``FK(q)`` from its own frame: ``T_EI = T_EW FK(q)``, published
    in ``frame`` with ROVIO's odometry and biases, at 50 Hz with stamps of ``clock()``."""

    def __init__(
        self, ros: RosHarness, arm: UR5, frame: str = "base_link", T_EW: np.ndarray | None = None
    ) -> None:
        self.node = ros.node("rig")
        self.arm, self.frame = arm, frame
        self.T_EW = np.eye(4) if T_EW is None else T_EW
        self.clock_offset = 0.0  # sim time = wall time - offset (with publish_clock)
        self.publish_clock = False
        self.motion: JointMotion | None = None
        self.trajectories: list[tuple[float, JointMotion]] = []  # (received at, motion)
        pub = self.node.create_publisher
        self.pub_odom = pub(Odometry, topics.ODOMETRY, 10)
        self.pub_bias = pub(Imu, topics.IMU_BIASES, 10)
        self.pub_joints = pub(JointState, topics.JOINT_STATES, 10)
        self.pub_clock = pub(Clock, topics.CLOCK, 10)
        self.node.create_subscription(JointTrajectory, topics.JOINT_TRAJECTORY, self.execute, 10)
        self.node.create_timer(0.02, self.tick)

    def now(self) -> float:
        return time.time() - self.clock_offset

    def execute(self, msg: JointTrajectory) -> None:
        pts = msgs.joint_trajectory_from_msg(msg)
        now = self.now()
        motion = JointMotion((pts.stamp or now) + pts.t, pts.q, pts.qd, pts.qdd)
        self.trajectories.append((now, motion))
        self.motion = motion

    def joints(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        if self.motion is None:
            return np.array(self.arm.home), np.zeros(6)
        q, qd, _ = self.motion.evaluate([t])
        return q[0], qd[0]

    def tick(self) -> None:
        now = self.now()
        if self.publish_clock:
            self.pub_clock.publish(Clock(clock=msgs.time_from_sec(now)))
        q, qd = self.joints(now)
        T = self.T_EW @ self.arm.fk(q)
        P_pose = np.diag([1e-6] * 3 + [1e-6] * 3)
        zero = np.zeros(3)
        odom = msgs.odometry_to_msg(
            now, T[:3, 3], T[:3, :3], zero, zero, P_pose, self.frame, "imu", np.eye(6) * 1e-4
        )
        self.pub_odom.publish(odom)
        self.pub_bias.publish(
            msgs.biases_to_msg(
                now, np.zeros(3), np.zeros(3), np.eye(3) * 1e-2, np.eye(3) * 1e-4, "imu"
            )
        )
        self.pub_joints.publish(msgs.joint_state_to_msg(now, JOINT_NAMES, q, qd))


def _start(ros: RosHarness, **params: Any) -> PlannerNode:
    return ros.add(
        PlannerNode, parameter_overrides=planner_params(estimator_profile="rovio", **params)
    )


def test_a_rovio_frame_estimate_is_aligned_and_the_plan_starts_at_fk(
    ros: RosHarness, arm: UR5
) -> None:
    """ROVIO in its gravity-aligned ``world`` frame, yawed by 0.7 rad and offset by 0.3 m from
    base_link, with the rovio profile's defaults (estimator_frame world, frame_alignment
    joint_state): the alignment found from 1 s of the still arm is that transform, the first
    trajectory starts at the joint state and the published /planner/path (in base_link) starts at
    FK's IMU position. Before, the planner refused the frame, or (world_frame:=world) planned in
    ROVIO's frame as if it were base_link."""
    T_WE = _T(so3.exp([0.0, 0.0, 0.7]), [0.3, -0.2, 0.1])
    rig = Rig(ros, arm, "world", np.linalg.inv(T_WE))
    paths: list[Path] = []
    ros.node("path_listener").create_subscription(Path, topics.PLANNER_PATH, paths.append, 10)
    planner = _start(ros, estimator_frame="", frame_alignment="auto", alignment={"window": 1.0})
    assert ros.wait_for(lambda: bool(rig.trajectories) and bool(paths), 300.0), list(
        planner.warnings
    )
    a = planner.aligner.alignment
    assert a is not None and a.source == "joint_state"
    np.testing.assert_allclose(a.rotation, T_WE[:3, :3], atol=1e-6)
    np.testing.assert_allclose(a.translation, T_WE[:3, 3], atol=1e-6)
    first = rig.trajectories[0][1]
    np.testing.assert_allclose(first.q[0], arm.home, atol=1e-6)
    p0 = paths[0].poses[0].pose.position
    assert paths[0].header.frame_id == "base_link"
    np.testing.assert_allclose([p0.x, p0.y, p0.z], arm.fk(arm.home)[:3, 3], atol=1e-4)


def test_landmarks_in_the_estimators_frame_are_mapped_into_base_link(
    ros: RosHarness, arm: UR5
) -> None:
    """ROVIO's landmarks (``rovio/pcl``, in ``world``) as the map (``map_source: topic``): they
    wait for the alignment, then the planner's map is ``T_WE`` applied to them, and it plans."""
    T_WE = _T(so3.exp([0.0, 0.0, 0.7]), [0.3, -0.2, 0.1])
    rig = Rig(ros, arm, "world", np.linalg.inv(T_WE))
    points_E = np.array([[0.5, 0.2, 0.3], [-0.4, 0.6, 0.1], [0.1, -0.7, 0.5], [0.8, 0.8, 0.0]])
    pub = rig.node.create_publisher(PointCloud2, topics.LANDMARKS, 1)
    rig.node.create_timer(0.2, lambda: pub.publish(msgs.points_to_cloud(points_E, "world")))
    planner = _start(
        ros, estimator_frame="", frame_alignment="auto", alignment={"window": 1.0},
        map_source="topic",
    )  # fmt: skip
    assert ros.wait_for(lambda: planner.landmarks is not None, 300.0), list(planner.warnings)
    assert planner.aligner.alignment is not None  # the map waited for it
    expected = points_E @ T_WE[:3, :3].T + T_WE[:3, 3]
    np.testing.assert_allclose(planner.landmarks, expected, atol=1e-6)  # float32 cloud
    assert ros.wait_for(lambda: bool(rig.trajectories), 300.0), list(planner.warnings)


def test_an_estimator_reset_drops_the_alignment_and_the_new_frame_is_found(
    ros: RosHarness, arm: UR5
) -> None:
    """ROVIO restarts in a new frame (yaw 0.7 -> -0.4 rad, another origin) while the arm runs a
    stretch: the jump, beyond what the estimate's velocity and covariance explain, is taken as a
    reset; the old alignment is dropped (planning from it would put the arm 0.5 m off), the
    planner waits for a new one, finds the new transform once the arm has finished its stretch
    and holds still, and plans again from the joint state."""
    T_WE = _T(so3.exp([0.0, 0.0, 0.7]), [0.3, -0.2, 0.1])
    rig = Rig(ros, arm, "world", np.linalg.inv(T_WE))
    planner = _start(ros, estimator_frame="", frame_alignment="auto", alignment={"window": 1.0})
    assert ros.wait_for(lambda: bool(rig.trajectories), 300.0), list(planner.warnings)
    assert planner.aligner.resets == 0
    T_new = _T(so3.exp([0.0, 0.0, -0.4]), [-0.2, 0.3, 0.0])
    rig.T_EW = np.linalg.inv(T_new)
    assert ros.wait_for(lambda: planner.aligner.resets >= 1, 60.0), list(planner.warnings)
    assert any("the estimator was reset: aligning the frames again" in w for w in planner.warnings)

    def realigned() -> bool:
        a = planner.aligner.alignment
        return a is not None and bool(np.allclose(a.translation, T_new[:3, 3], atol=1e-6))

    n = len(rig.trajectories)
    assert ros.wait_for(realigned, 300.0), list(planner.warnings)
    a = planner.aligner.alignment
    assert a is not None
    np.testing.assert_allclose(a.rotation, T_new[:3, :3], atol=1e-6)
    assert ros.wait_for(lambda: len(rig.trajectories) > n, 300.0), list(planner.warnings)
    # from where the arm came to rest at the end of the stretch it ran before the reset
    np.testing.assert_allclose(
        rig.trajectories[n][1].q[0], rig.trajectories[n - 1][1].q[-1], atol=1e-6
    )


def test_a_wrong_static_transform_is_refused_with_the_disagreement(
    ros: RosHarness, arm: UR5
) -> None:
    """A static alignment 0.2 m off the true one: no trajectory, and a warning naming both poses
    and the disagreement (a wrong mount or transform would otherwise be executed silently)."""
    T_WE = _T(so3.exp([0.0, 0.0, 0.7]), [0.3, -0.2, 0.1])
    rig = Rig(ros, arm, "world", np.linalg.inv(T_WE))
    planner = _start(
        ros, estimator_frame="world", frame_alignment="static",
        alignment={"translation": [0.5, -0.2, 0.1], "rpy": [0.0, 0.0, 0.7]},
    )  # fmt: skip
    pattern = r"disagrees with FK at the joint state by 0\.200 m and 0\.000 rad.*estimate at"
    assert ros.wait_for(lambda: any(re.search(pattern, w) for w in planner.warnings), 300.0), list(
        planner.warnings
    )
    # refused at every tick: it is the reason the planner gives, and it never starts a plan
    assert not ros.wait_for(lambda: planner.busy or bool(rig.trajectories), 2.0)
    assert ros.wait_for(lambda: "disagrees with FK" in (planner.status.reason or ""), 60.0)


def test_stop_during_a_stretch_decelerates_to_rest_within_the_limits_and_nothing_follows(
    ros: RosHarness, arm: UR5
) -> None:
    """~/stop while the arm moves: the next trajectory starts where the committed motion is when
    the stop is handled, brings every joint to rest within its acceleration limit (the planner's
    independent safety check passes) in about |v|/a_max, and no trajectory follows until ~/resume,
    though the stop motion has ended and a running planner would plan again (as after ~/resume)."""
    rig = Rig(ros, arm)
    planner = _start(ros)

    def moving() -> bool:
        if rig.motion is None:
            return False
        return float(np.max(np.abs(rig.joints(rig.now())[1]))) > 0.05

    assert ros.wait_for(moving, 300.0), list(planner.warnings)
    n = len(rig.trajectories)
    stopped_at = rig.now()
    res = ros.trigger("/planner_node/stop")
    assert res.success, res.message
    assert ros.wait_for(lambda: len(rig.trajectories) > n, 60.0)
    received_at, stop = rig.trajectories[n]
    committed = rig.trajectories[n - 1][1]
    q, qd, qdd0 = committed.evaluate([stop.t[0]])
    np.testing.assert_allclose(stop.q[0], q[0], atol=1e-6)
    np.testing.assert_allclose(stop.qd[0], qd[0], atol=1e-6)
    np.testing.assert_allclose(stop.qd[-1], 0.0, atol=1e-12)
    assert (
        check_motion(stop, LIMITS.lower, LIMITS.upper, LIMITS.velocity, LIMITS.acceleration) is None
    )
    _, _, qdd = stop.evaluate(np.linspace(stop.t[0], stop.t[-1], 500))
    assert np.all(np.abs(qdd) <= LIMITS.acceleration + 1e-9)
    # No stop is faster than bang-bang at the limit, |v|/a_max; this one ramps its acceleration
    # over r = 40 ms at both ends and brakes at 98 % of the limit (core/arm/braking.py).
    duration, r, a_max = stop.t[-1] - stop.t[0], 0.04, LIMITS.acceleration
    assert duration >= float(np.max(np.abs(qd[0]) / a_max))
    v_ramped = np.abs(qd[0] + qdd0[0] * r / 2)
    assert duration <= max(float(np.max(v_ramped / (0.98 * a_max))), 2 * r) + r + 1e-9
    assert stopped_at <= stop.t[0] <= received_at  # braking from where the arm was at the stop
    # The stop motion executed and lead_time (1 s) past its end: a running planner is due again.
    assert ros.wait_for(lambda: rig.now() > stop.t[-1] + 1.5, 60.0)
    assert ros.wait_for(lambda: (planner.status.reason or "").startswith("stopped"), 60.0)
    assert len(rig.trajectories) == n + 1 and not planner.busy
    assert ros.trigger("/planner_node/resume").success
    assert ros.wait_for(lambda: len(rig.trajectories) > n + 1, 300.0)
    np.testing.assert_allclose(rig.trajectories[-1][1].q[0], stop.q[-1], atol=0.05)


def test_pause_cancels_a_plan_in_progress(ros: RosHarness, arm: UR5) -> None:
    """~/pause while a stretch is being planned: that plan is dropped when it is done (before, it
    was published 26 s later); nothing is published until ~/resume."""
    rig = Rig(ros, arm)
    planner = _start(ros, rrt_star={"max_nodes": 30})
    assert ros.wait_for(lambda: planner.busy, 300.0), list(planner.warnings)
    assert ros.trigger("/planner_node/pause").success
    assert not planner.busy
    # The planning thread runs one job at a time: this one ends after the cancelled plan has.
    planner._worker.submit(lambda: None).result(timeout=300.0)
    assert not ros.wait_for(lambda: bool(rig.trajectories) or bool(planner.published), 2.0)
    assert not planner.busy and planner.status.reason is not None
    assert planner.status.reason.startswith("paused")


def test_clock_going_back_resets_the_receding_state(ros: RosHarness, arm: UR5) -> None:
    """With use_sim_time, /clock jumping back 500 s drops the plan in progress and the committed
    motion, with a warning; every trajectory published after it is stamped on the new clock."""
    rig = Rig(ros, arm)
    rig.clock_offset, rig.publish_clock = time.time() - 1000.0, True
    planner = _start(ros, use_sim_time=True)
    assert ros.wait_for(lambda: bool(rig.trajectories), 300.0), list(planner.warnings)
    rig.clock_offset += 500.0
    jumped = rig.now()
    assert ros.wait_for(
        lambda: any(re.search(r"the clock went back by 4\d\d\.\d+ s", w) for w in planner.warnings),
        60.0,
    ), list(planner.warnings)
    assert planner.receding is not None and not planner.receding.executing(planner.now())
    assert ros.wait_for(lambda: rig.trajectories[-1][0] > jumped, 300.0)
    for received, motion in rig.trajectories:
        if received > jumped:  # on the new clock: the old one is 500 s ahead
            assert jumped - 1.0 <= motion.t[0] <= received + 1.0, (motion.t[0], received)


def test_sim_time_without_clock_says_it_waits(ros: RosHarness, arm: UR5) -> None:
    """use_sim_time and no /clock: /diagnostics says "waiting for /clock" (before: silence)."""
    statuses: list[Any] = []
    ros.node("diag").create_subscription(
        DiagnosticArray, topics.DIAGNOSTICS, lambda m: statuses.extend(m.status), 10
    )
    Feeder(ros, arm)
    _start(ros, use_sim_time=True)
    assert ros.wait_for(
        lambda: any(s.message == "waiting for /clock (use_sim_time is true)" for s in statuses),
        60.0,
    )


def test_a_second_commander_makes_the_planner_refuse(ros: RosHarness, arm: UR5) -> None:
    """Another publisher on the trajectory topic (a second planner, a teleop node): the planner
    publishes nothing, warns naming it, and /diagnostics reports an error."""
    statuses: list[Any] = []
    ros.node("diag").create_subscription(
        DiagnosticArray, topics.DIAGNOSTICS, lambda m: statuses.extend(m.status), 10
    )
    ros.node("rogue_commander").create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, 10)
    rig = Rig(ros, arm)
    planner = _start(ros)
    assert ros.wait_for(
        lambda: any(
            "another node commands the arm: /rogue_commander" in w for w in planner.warnings
        ),
        60.0,
    )
    assert ros.wait_for(lambda: any(s.message.startswith("another node") for s in statuses), 60)
    bad = [s for s in statuses if s.message.startswith("another node")]
    assert bad[-1].level == DiagnosticStatus.ERROR
    # everything else is ready (joints, estimate, alignment): only the other commander blocks it
    assert planner.status.reason is not None and planner.status.reason.startswith("another node")
    assert not ros.wait_for(lambda: planner.busy or bool(rig.trajectories), 2.0)


def test_two_planner_nodes_side_by_side_both_refuse(ros: RosHarness, arm: UR5) -> None:
    """``ros2 run imu_ipp_ros planner_node`` twice: two nodes of the same name, each of which used
    to take the other's publisher for its own, so both commanded the arm 0.4 s apart. Now each
    sees a second publisher under its name and refuses. Both exist before the rig feeds them (side
    by side: neither can plan before the other is there), so nothing may ever be published."""
    planners = [_start(ros), _start(ros)]
    assert planners[0].get_name() == planners[1].get_name()
    rig = Rig(ros, arm)

    def refused(p: PlannerNode) -> bool:
        return (p.status.reason or "").startswith(
            "another node commands the arm: /planner_node (another node of this name)"
        )

    assert ros.wait_for(lambda: all(refused(p) for p in planners), 60.0), [
        list(p.warnings) for p in planners
    ]
    assert not ros.wait_for(lambda: any(p.busy for p in planners) or bool(rig.trajectories), 2.0)
    assert [len(p.published) for p in planners] == [0, 0]


def test_a_flood_of_bad_input_is_logged_about_once_a_second_per_cause(
    ros: RosHarness, arm: UR5
) -> None:
    """NaN covariances at 20 Hz: 40 of them rejected, logged at most once a second of the time
    that took (plus the first line), with the count of suppressed repeats (before: 55-128 lines a
    second)."""
    lines: list[str] = []
    planner = _start(ros)

    class Counting:
        def warning(self, text: str) -> None:
            lines.append(text)

    planner.guard._logger = Counting()
    Feeder(ros, arm, nan=True)
    tic = time.monotonic()
    assert ros.wait_for(lambda: planner.guard.rejected.get(topics.ODOMETRY, 0) >= 40, 300.0)
    elapsed = time.monotonic() - tic
    rejected = planner.guard.rejected.get(topics.ODOMETRY, 0)
    nan_lines = [x for x in lines if "contains NaN" in x]
    assert 1 <= len(nan_lines) <= elapsed + 2, (rejected, elapsed, lines)
    assert any("repeats suppressed" in x for x in nan_lines[1:]) or len(nan_lines) == 1


def test_frame_parameters_are_checked_at_start_up(ros: RosHarness) -> None:
    """identity with an estimator frame other than world_frame, and a misspelt required key,
    stop start-up naming them (the latter with the key that was given)."""
    with pytest.raises(ConfigError, match=r"frame_alignment 'identity' needs estimator_frame = "):
        _start(ros, estimator_frame="world", frame_alignment="identity")
    params = [p for p in planner_params(estimator_profile="rovio") if p.name != "estimator_profile"]

    with pytest.raises(
        ConfigError, match=r"required parameter 'estimator_profile' is not set.*'estimator_profle'"
    ):
        ros.add(
            PlannerNode, parameter_overrides=[*params, Parameter("estimator_profle", value="rovio")]
        )
