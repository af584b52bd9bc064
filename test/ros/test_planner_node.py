"""planner_node in-process: a valid trajectory from ROVIO-style input, bad input, parameters."""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.arm.config import JOINT_NAMES, load_arm_settings
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.config import config_path, deep_merge, read_yaml
from imu_ipp_ros.core.errors import ConfigError
from imu_ipp_ros.core.estimation.imu import ImuNoise
from imu_ipp_ros.core.estimation.odometry_belief import BeliefPrior
from imu_ipp_ros.core.estimation.shadow_bias import ShadowBiasFilter
from imu_ipp_ros.core.planning.receding import RecedingPlanner, Stretch
from imu_ipp_ros.ros import msgs, topics
from imu_ipp_ros.ros.belief_input import BeliefTracker, assemble_openvins, assemble_rovio
from imu_ipp_ros.ros.params import dotted_parameters, parameter_overrides
from imu_ipp_ros.ros.planner_node import PlannerNode

# A small tree so that one plan takes about a second; the Feeder publishes its estimates in
# base_link, the planning frame (a ROVIO-frame estimate is test_planner_frames.py's).
FAST = {
    "rrt_star": {"max_nodes": 4, "k": 3, "budget": 6.0, "min_duration": 1.0},
    "lead_time": 1.0,
    "estimator_frame": "base_link",
    "frame_alignment": "identity",
    "warm_up": False,  # planner_compiled has paid for the kernels; test_warm_up_* checks it
}


def planner_params(**overrides: Any) -> list[Parameter]:
    """config/planner.yaml's parameters with ``FAST`` and ``overrides`` on top."""
    values = read_yaml(config_path("planner.yaml"))["planner_node"]["ros__parameters"]
    return parameter_overrides(deep_merge(deep_merge(values, FAST), overrides))


@pytest.fixture(scope="module")
def arm() -> UR5:
    return UR5.from_config(load_arm_settings(config_path("arm.yaml")).arm)


@pytest.fixture(scope="module", autouse=True)
def planner_compiled(arm: UR5) -> None:
    """One plan of a planner_node of its own before a module's tests (modules that import this
    fixture too): the first plan in a process compiles the forecast, GP and arm kernels, a minute
    or more on a cold numba cache and longer on a loaded machine. With that paid here, a test's
    wait covers a 4-node plan, not the compiler; the waits below are generous all the same."""
    harness = RosHarness()
    try:
        planner = harness.add(
            PlannerNode, parameter_overrides=planner_params(estimator_profile="rovio")
        )
        feeder = Feeder(harness, arm)
        assert harness.wait_for(lambda: bool(feeder.trajectories), 1800.0), list(planner.warnings)
    finally:
        harness.close()


class Feeder:
    """Publishes ROVIO-style odometry + biases and joint states at 20 Hz (wall-clock stamps)."""

    def __init__(self, ros: RosHarness, arm: UR5, **bad: Any) -> None:
        self.node = ros.node("feeder")
        self.arm, self.bad = arm, bad
        self.q = np.array(arm.home)
        pub = self.node.create_publisher
        self.pub_odom = pub(Odometry, topics.ODOMETRY, 10)
        self.pub_bias = pub(Imu, topics.IMU_BIASES, 10)
        self.pub_joints = pub(JointState, topics.JOINT_STATES, 10)
        self.trajectories: list[JointTrajectory] = []
        self.node.create_subscription(
            JointTrajectory, topics.JOINT_TRAJECTORY, self.trajectories.append, 10
        )
        self.node.create_timer(0.05, self.tick)

    def tick(self) -> None:
        now = time.time() - self.bad.get("age", 0.0)
        T = self.arm.fk(self.q)
        P_pose = np.diag([1e-4] * 3 + [4e-4] * 3)
        msg = msgs.odometry_to_msg(
            now, T[:3, 3], T[:3, :3], np.zeros(3), np.zeros(3), P_pose,
            self.bad.get("frame", "base_link"), "imu", np.eye(6) * 1e-4,
        )  # fmt: skip
        if "nan" in self.bad:
            msg.pose.covariance[0] = float("nan")
        self.pub_odom.publish(msg)
        self.pub_bias.publish(
            msgs.biases_to_msg(
                now, np.zeros(3), np.zeros(3), np.eye(3) * 1e-2, np.eye(3) * 1e-4, "imu"
            )
        )
        names = JOINT_NAMES[:-1] if "missing_joint" in self.bad else JOINT_NAMES
        q = self.q[: len(names)]
        self.pub_joints.publish(msgs.joint_state_to_msg(now, names, q, np.zeros(len(names))))


def test_planner_publishes_a_valid_trajectory_from_rovio_style_input(
    ros: RosHarness, arm: UR5
) -> None:
    """Six UR joint names, strictly increasing times, positions/velocities/accelerations within
    the UR5 limits, first point at the joint state, header stamp near now; path and tree too."""
    planner = ros.add(PlannerNode, parameter_overrides=planner_params(estimator_profile="rovio"))
    feeder = Feeder(ros, arm)
    assert ros.wait_for(lambda: len(feeder.trajectories) > 0, 300.0), list(planner.warnings)
    msg = feeder.trajectories[0]
    traj = msgs.joint_trajectory_from_msg(msg)
    t, q, qd, qdd = traj.t, traj.q, traj.qd, traj.qdd
    assert traj.names == tuple(JOINT_NAMES)
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    limits = load_arm_settings(config_path("arm.yaml")).arm.limits
    assert np.all((q >= limits.lower) & (q <= limits.upper))
    assert np.all(np.abs(qd) <= limits.velocity + 1e-9)
    assert np.all(np.abs(qdd) <= limits.acceleration + 1e-9)
    np.testing.assert_allclose(q[0], arm.home, atol=1e-6)
    np.testing.assert_allclose(qd[0], 0.0, atol=1e-9)
    assert abs(msgs.time_to_sec(msg.header.stamp) - time.time()) < 30.0
    assert t[-1] >= 1.0  # at least the planner's min_duration
    assert planner.stretches and planner.stretches[0].plan.tree is not None


@pytest.mark.parametrize(
    ("bad", "expected"),
    [
        ({"nan": True}, r"odometry pose covariance contains NaN"),
        ({"frame": "map"}, r"'map' is an unknown frame"),
        ({"age": 30.0}, r"estimate is stale: age 3\d\.\d+ s > max_estimate_age"),
        ({"missing_joint": True}, r"joint_states is missing joints \['wrist_3_joint'\]"),
    ],
    ids=["nan_covariance", "unknown_frame", "stale_estimate", "missing_joint"],
)
def test_bad_input_is_warned_about_and_never_planned_from(
    ros: RosHarness, arm: UR5, bad: dict[str, Any], expected: str
) -> None:
    """A warning naming the problem, no trajectory from the invalid data, the node keeps serving."""
    import re

    planner = ros.add(PlannerNode, parameter_overrides=planner_params(estimator_profile="rovio"))
    feeder = Feeder(ros, arm, **bad)
    assert ros.wait_for(lambda: any(re.search(expected, w) for w in planner.warnings), 10.0), list(
        planner.warnings
    )
    time.sleep(0.5)
    assert feeder.trajectories == []
    assert not planner.stretches
    assert ros.trigger("/planner_node/pause").success
    assert ros.trigger("/planner_node/resume").success


def test_an_unexpected_error_in_planning_is_logged_and_the_node_keeps_serving(
    ros: RosHarness, arm: UR5, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A bug in the planning pipeline (here: a RuntimeError) publishes nothing and is reported;
    the node stays up, answers its services and plans again at the next tick."""

    def broken(*_: Any, **__: Any) -> Stretch:
        raise RuntimeError("injected failure")

    monkeypatch.setattr(RecedingPlanner, "next_stretch", broken)
    planner = ros.add(PlannerNode, parameter_overrides=planner_params(estimator_profile="rovio"))
    feeder = Feeder(ros, arm)
    pattern = "no trajectory published after an unexpected RuntimeError: injected failure"
    assert ros.wait_for(lambda: sum(pattern in w for w in planner.warnings) >= 2, 15.0), list(
        planner.warnings
    )
    assert feeder.trajectories == []
    assert ros.trigger("/planner_node/pause").success


def test_non_positive_definite_full_covariance_is_rejected(ros: RosHarness, arm: UR5) -> None:
    """Profile imu_ipp: an indefinite 21x21 covariance is warned about and not planned from."""
    planner = ros.add(PlannerNode, parameter_overrides=planner_params(estimator_profile="imu_ipp"))
    feeder = Feeder(ros, arm)
    pub = feeder.node.create_publisher(Float64MultiArray, topics.COVARIANCE, 10)
    P = np.eye(21)
    P[0, 0] = -1.0
    msg = msgs.covariance_to_msg(np.eye(21))
    msg.data = P.ravel().tolist()
    feeder.node.create_timer(0.05, lambda: pub.publish(msg))
    assert ros.wait_for(
        lambda: any("not positive semi-definite" in w for w in planner.warnings), 10.0
    ), list(planner.warnings)
    assert feeder.trajectories == []
    assert ros.trigger("/planner_node/plan_now").success


def test_pause_stops_planning_and_plan_now_answers(ros: RosHarness, arm: UR5) -> None:
    """While paused no stretch is planned even with valid input; plan_now reports the pause."""
    planner = ros.add(PlannerNode, parameter_overrides=planner_params(estimator_profile="rovio"))
    assert ros.trigger("/planner_node/pause").success
    feeder = Feeder(ros, arm)
    assert ros.wait_for(lambda: planner.inputs.belief is not None, 10.0)
    res = ros.trigger("/planner_node/plan_now")
    assert not res.success and res.message == "paused"
    time.sleep(1.0)
    assert feeder.trajectories == [] and not planner.busy


def test_warm_up_runs_before_the_first_plan_and_says_so(ros: RosHarness, arm: UR5) -> None:
    """With ``warm_up`` (the shipped default) the node plans one small stretch in its worker at
    start-up and discards it: until then the status names the warm-up and nothing is planned,
    after it the node plans from its inputs as usual."""
    params = planner_params(estimator_profile="rovio", warm_up=True)
    planner = ros.add(PlannerNode, parameter_overrides=params)
    assert planner.warming_up
    assert str(planner.status.blocker()).startswith("warming up: compiling"), planner.status.reason
    feeder = Feeder(ros, arm)
    assert ros.wait_for(lambda: not planner.warming_up, 600.0), list(planner.warnings)
    assert ros.wait_for(lambda: len(feeder.trajectories) > 0, 300.0), list(planner.warnings)
    assert ros.trigger("/planner_node/pause").success  # nothing published from here on
    # The warm-up's plan is neither a stretch nor published: every stretch is a real plan.
    assert len(planner.stretches) == len(planner.published)


def test_missing_required_parameter_stops_start_up(ros: RosHarness) -> None:
    """Without estimator_profile the node refuses to start and names the parameter."""
    params = [p for p in planner_params(estimator_profile="rovio") if p.name != "estimator_profile"]
    with pytest.raises(ConfigError, match=r"required parameter 'estimator_profile' is not set"):
        ros.add(PlannerNode, parameter_overrides=params)


def test_misspelt_and_out_of_range_parameters_stop_start_up(ros: RosHarness) -> None:
    """A misspelt key names the closest parameter; a value outside its range names the range."""
    params = [*planner_params(estimator_profile="rovio"), Parameter("lead_tme", value=2.0)]
    with pytest.raises(
        ConfigError, match=r"unknown parameter 'lead_tme'.*did you mean 'lead_time'"
    ):
        ros.add(PlannerNode, parameter_overrides=params)
    params = planner_params(estimator_profile="rovio", rrt_star={"k": 0})
    with pytest.raises(
        ConfigError, match=r"'rrt_star.k' = 0 is out of range: allowed \[1, 10000\]"
    ):
        ros.add(PlannerNode, parameter_overrides=params)
    params = planner_params(estimator_profile="ekf")
    with pytest.raises(
        ConfigError, match=r"'estimator_profile' = 'ekf'.*one of 'imu_ipp', 'rovio'"
    ):
        ros.add(PlannerNode, parameter_overrides=params)


def test_every_parameter_has_a_descriptor_and_the_yaml_ships_them_all(ros: RosHarness) -> None:
    """Each declared parameter has a description, and config/planner.yaml sets every one of them."""
    planner = ros.add(PlannerNode, parameter_overrides=planner_params(estimator_profile="rovio"))
    shipped = set(
        dotted_parameters(read_yaml(config_path("planner.yaml"))["planner_node"]["ros__parameters"])
    )
    rclpy_own = {"use_sim_time", "start_type_description_service"}
    declared = set(planner._parameters) - rclpy_own
    # gp.length_scale (unset: derived from the duration) and gp.constraint_noise keep defaults.
    missing = declared - shipped - {"gp.length_scale", "gp.constraint_noise"}
    assert not missing, f"parameters not in config/planner.yaml: {sorted(missing)}"
    for d in planner.describe_parameters(sorted(declared)):
        assert d.description, d.name


def _odometry(rng: np.random.Generator) -> msgs.OdometryEstimate:
    A = rng.normal(size=(6, 6))
    B = rng.normal(size=(6, 6))
    R = so3.exp(rng.normal(size=3))
    return msgs.OdometryEstimate(
        1.0, rng.normal(size=3), R, rng.normal(size=3), np.zeros(3), A @ A.T + np.eye(6) * 1e-3,
        B @ B.T + np.eye(6) * 1e-3, "base_link", "imu",
    )  # fmt: skip


def test_rovio_blocks_land_where_the_error_state_has_them() -> None:
    """Pose covariance -> (δr, δθ) blocks incl. their cross term; the body-frame velocity
    covariance rotated into W; bias covariances; extrinsics from the prior; result SPD."""
    rng = np.random.default_rng(4)
    odom = _odometry(rng)
    P_bf, P_bw = np.diag([1e-2, 2e-2, 3e-2]), np.diag([1e-4, 2e-4, 3e-4])
    prior = BeliefPrior(extrinsic_position_std=2e-3, variance_floor=0.0)
    P = assemble_rovio(odom, P_bf, P_bw, prior)
    idx = np.r_[0:3, 6:9]
    np.testing.assert_allclose(P[np.ix_(idx, idx)], odom.P_pose)
    np.testing.assert_allclose(P[3:6, 3:6], odom.R @ odom.P_twist[:3, :3] @ odom.R.T)
    np.testing.assert_allclose(P[9:12, 9:12], P_bf)
    np.testing.assert_allclose(P[12:15, 12:15], P_bw)
    np.testing.assert_allclose(P[15:18, 15:18], np.eye(3) * 4e-6)
    assert np.all(P[3:6, 9:15] == 0.0)
    np.linalg.cholesky(P)


def test_openvins_without_biases_uses_the_prior_and_a_singular_block_is_refused() -> None:
    """Profile openvins with the prior: bias blocks = prior²; a zero pose covariance without a
    floor gives a clear CovarianceError."""
    from imu_ipp_ros.core.errors import CovarianceError

    rng = np.random.default_rng(5)
    odom = _odometry(rng)
    P = assemble_openvins(
        odom, BeliefPrior(accel_bias_std=0.2, gyro_bias_std=0.03, variance_floor=0.0)
    )
    np.testing.assert_allclose(np.diag(P)[9:15], [0.04] * 3 + [9e-4] * 3, rtol=1e-9)
    zero = dataclasses.replace(odom, P_pose=np.zeros((6, 6)))
    with pytest.raises(CovarianceError, match=r"not positive definite.*variance_floor"):
        assemble_openvins(zero, BeliefPrior(variance_floor=0.0))


def test_the_openvins_tracker_takes_the_bias_block_from_the_shadow_filter() -> None:
    """Profile openvins with the shadow filter: IMU samples reach the filter, and after every
    odometry the belief's (δb_f, δb_w) block is the filter's bias covariance plus the floor."""
    rng = np.random.default_rng(9)
    prior = BeliefPrior()
    shadow = ShadowBiasFilter(ImuNoise(), prior)
    tracker = BeliefTracker("openvins", prior, shadow)
    for k in range(1, 6):
        tracker.on_imu(1.0 + 0.01 * k, [0.0, 0.0, 9.81], [0.0, 0.0, 0.0])
    tracker.on_odometry(_odometry(rng))
    assert shadow.filter is not None and shadow.filter.t == pytest.approx(1.05)
    for odom in (None, dataclasses.replace(_odometry(rng), t=1.05)):
        if odom is not None:
            tracker.on_odometry(odom)
        assert tracker.belief is not None and shadow.P_bias is not None
        expected = shadow.P_bias + np.eye(6) * prior.variance_floor
        np.testing.assert_allclose(tracker.belief[1][9:15, 9:15], expected, rtol=1e-12)


def test_the_tracker_needs_every_input_of_its_profile() -> None:
    """rovio: no belief before a biases message; imu_ipp: a covariance before any odometry is
    not dated, so no belief either."""
    rng = np.random.default_rng(8)
    rovio = BeliefTracker("rovio", BeliefPrior(), None)
    rovio.on_odometry(_odometry(rng))
    assert rovio.belief is None
    rovio.on_biases(np.eye(3) * 1e-2, np.eye(3) * 1e-4)
    rovio.on_odometry(_odometry(rng))
    assert rovio.belief is not None and rovio.belief[1].shape == (21, 21)
    full = BeliefTracker("imu_ipp", BeliefPrior(), None)
    full.on_covariance(np.eye(21))
    assert full.belief is None
    full.on_odometry(_odometry(rng))
    full.on_covariance(np.eye(21))
    assert full.belief is not None
