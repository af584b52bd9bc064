"""The simulated UR5: execution as the driver does it, flange IMU and ranges, the node's topics."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from sensor_msgs.msg import Imu, JointState, Range
from trajectory_msgs.msg import JointTrajectory

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.arm.config import JOINT_NAMES, load_arm_settings
from imu_ipp_ros.core.arm.flange_sim import FlangeSimulator
from imu_ipp_ros.core.arm.joint_motion import JointMotion, imu_motion
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.config import config_path
from imu_ipp_ros.core.errors import ConfigError, InputError
from imu_ipp_ros.core.estimation.eskf import ESKF, NominalState
from imu_ipp_ros.core.estimation.imu import ImuNoise, integrate_imu
from imu_ipp_ros.core.planning.scenario import load_scenario
from imu_ipp_ros.ros import msgs, topics
from imu_ipp_ros.ros.arm_sim_node import ArmSimNode

BIAS_F, BIAS_W = np.array([0.05, -0.08, 0.06]), np.array([0.004, -0.003, 0.005])


@pytest.fixture(scope="module")
def arm() -> UR5:
    return UR5.from_config(load_arm_settings(config_path("arm.yaml")).arm)


def wander(arm: UR5, seed: int, n: int = 8, t0: float = 1.0) -> JointMotion:
    """Rest at home until ``t0``, then random waypoints 1 s apart, at rest at each."""
    rng = np.random.default_rng(seed)
    q = arm.home + np.vstack([np.zeros(6), rng.normal(0.0, 0.15, (n - 1, 6))])
    z = np.zeros((n, 6))
    return JointMotion(t0 + np.arange(n, dtype=float), q, z, z)


def test_quintic_interpolation_matches_waypoints_and_its_own_derivatives() -> None:
    """At waypoints: the given q, q̇, q̈; in between: q̇, q̈ equal finite differences of q, q̇."""
    rng = np.random.default_rng(0)
    t = np.array([0.0, 0.4, 1.1, 2.0])
    q, qd, qdd = rng.normal(size=(4, 6)), rng.normal(size=(4, 6)), rng.normal(size=(4, 6))
    m = JointMotion(t, q, qd, qdd)
    for a, b in zip(m.evaluate(t), (q, qd, qdd), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)
    ts = np.linspace(0.01, 1.99, 2000)
    h = 1e-6
    qp, qdp, _ = m.evaluate(ts + h)
    qm, qdm, _ = m.evaluate(ts - h)
    _, qd0, qdd0 = m.evaluate(ts)
    np.testing.assert_allclose((qp - qm) / (2 * h), qd0, atol=1e-5)
    np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd0, atol=1e-4)
    q_after, qd_after, _ = m.evaluate([3.0])
    np.testing.assert_array_equal(q_after[0], q[-1])
    np.testing.assert_array_equal(qd_after[0], 0.0)


def test_stitching_keeps_the_current_motion_and_refuses_a_gap() -> None:
    """after(t) starts at the interpolated state; then() needs the same time, q and q̇."""
    a = JointMotion(
        np.array([0.0, 1.0]), np.array([[0.0] * 6, [1.0] * 6]), np.zeros((2, 6)), np.zeros((2, 6))
    )
    rest = a.after(0.5)
    np.testing.assert_allclose(
        rest.evaluate([0.5, 0.75])[0], a.evaluate([0.5, 0.75])[0], atol=1e-12
    )
    b = JointMotion(
        np.array([1.0, 2.0]), np.array([[1.0] * 6, [0.5] * 6]), np.zeros((2, 6)), np.zeros((2, 6))
    )
    assert len(a.then(b)) == 3
    with pytest.raises(InputError, match=r"cannot stitch.*position \[rad\] 0\.5"):
        a.then(JointMotion(b.t, b.q - 0.5, b.qd, b.qdd))


def test_flange_imu_is_the_derivative_of_the_executed_forward_kinematics(arm: UR5) -> None:
    """Independent truth: noise-free IMU samples, dead-reckoned with the strapdown integrator
    from the true start, reproduce the FK positions of the executed motion (< 2 mm in 9 s); the
    velocities of imu_motion equal finite differences of FK positions."""
    sc = load_scenario()
    sim = FlangeSimulator(
        arm, ImuNoise(0.0, 0.0, 0.0, 0.0, 200.0), sc.sensors()[0], sc.extrinsics,
        np.random.default_rng(0), arm.home,
    )  # fmt: skip
    sim.execute(wander(arm, 1))
    t, f, w = [], [], []
    while sim.t < 9.0:
        s = sim.step(sim.t + 0.04)
        if s.imu is not None:
            t += list(s.imu.t)
            f += list(s.imu.accel)
            w += list(s.imu.gyro)
    ts = np.array(t)
    np.testing.assert_allclose(np.diff(ts), 0.005, atol=1e-9)
    T0 = arm.fk(arm.home)
    r, _, _ = integrate_imu(ts, np.array(f), np.array(w), T0[:3, 3], np.zeros(3), T0[:3, :3])
    p_fk = np.array([arm.fk(q)[:3, 3] for q in sim.joints(ts)[0]])
    assert np.max(np.linalg.norm(r - p_fk, axis=1)) < 2e-3
    tr = imu_motion(arm, sim.motion, ts[:400])
    h = 1e-6
    p_plus = np.array([arm.fk(q)[:3, 3] for q in sim.joints(ts[:400] + h)[0]])
    p_minus = np.array([arm.fk(q)[:3, 3] for q in sim.joints(ts[:400] - h)[0]])
    np.testing.assert_allclose((p_plus - p_minus) / (2 * h), tr.v, atol=1e-5)
    R1 = np.array([arm.fk(q)[:3, :3] for q in sim.joints(ts[:400] + h)[0]])
    w_fd = so3.log(np.einsum("nji,njk->nik", tr.R, R1)) / h
    np.testing.assert_allclose(w_fd, tr.omega, atol=1e-4)


def test_an_eskf_on_the_simulated_sensors_is_consistent_and_finds_the_biases(arm: UR5) -> None:
    """NEES of the position stays within the 99.9% χ²(3) bound on average over the run, and the
    accelerometer bias converges to the simulator's true bias (within 3σ)."""
    sc = load_scenario()
    sensor = sc.sensors()[0]
    sim = FlangeSimulator(
        arm, sc.imu, sensor, sc.extrinsics, np.random.default_rng(2), arm.home,
        accel_bias0=BIAS_F, gyro_bias0=BIAS_W,
    )  # fmt: skip
    sim.execute(wander(arm, 3, n=10))
    T0 = arm.fk(arm.home)
    P0 = np.diag([1e-4] * 6 + [4e-4] * 3 + [1e-2] * 3 + [1e-4] * 3 + [1e-6] * 6)
    f: ESKF | None = None
    nees = []
    while sim.t < 10.0:
        s = sim.step(sim.t + 0.04)
        assert s.imu is not None
        events = [(tk, 0, i) for i, tk in enumerate(s.imu.t)] + [(tk, 1, m) for tk, m in s.ranges]
        for tk, kind, x in sorted(events, key=lambda e: (e[0], e[1])):
            if kind == 0:
                a, g = s.imu.accel[x], s.imu.gyro[x]
                if f is None:
                    state = NominalState(T0[:3, 3], np.zeros(3), T0[:3, :3], c=sc.extrinsics[0])
                    f = ESKF(state, P0, sc.imu, imu0=(a, g), t0=tk)
                else:
                    f.predict_to(tk, a, g)
            elif f is not None:
                f.update(sensor, x)
        assert f is not None
        e = f.state.r - s.p
        nees.append(e @ np.linalg.solve(f.P[:3, :3], e))
    assert np.mean(nees) < 16.27  # χ²(3) 99.9 % quantile
    err = np.abs(f.state.b_f - sim.accel_bias)
    assert np.all(err < 3 * np.sqrt(np.diag(f.P)[9:12])), (f.state.b_f, sim.accel_bias)


def test_a_new_trajectory_replaces_the_current_one_from_its_start(arm: UR5) -> None:
    """The driver's behaviour: the old motion runs until the new one's start, the new one after."""
    sc = load_scenario()
    sim = FlangeSimulator(
        arm, sc.imu, sc.sensors()[0], sc.extrinsics, np.random.default_rng(0), arm.home
    )
    first = wander(arm, 4, t0=0.0)
    sim.execute(first)
    sim.step(0.5)
    sim.execute(JointMotion.at_rest(2.0, first.evaluate([2.0])[0][0]))
    np.testing.assert_allclose(sim.joints([1.0])[0], first.evaluate([1.0])[0], atol=1e-12)
    np.testing.assert_allclose(sim.joints([3.0])[0], first.evaluate([2.0])[0], atol=1e-12)


def _sim_params(**kw: object) -> list[Parameter]:
    base = {"stepping": "external", "publish_clock": True, "seed": 1}
    base.update(kw)
    return [Parameter(k, value=v) for k, v in base.items()]


def test_the_node_executes_a_joint_trajectory_and_publishes_its_sensors(
    ros: RosHarness, arm: UR5
) -> None:
    """/joint_states at 125 Hz follows the trajectory; /imu at 200 Hz; /ranges name landmarks."""
    node = ros.add(ArmSimNode, parameter_overrides=_sim_params())
    listener = ros.node("listener")
    got: dict[str, list] = {"joints": [], "imu": [], "ranges": []}
    listener.create_subscription(JointState, "/joint_states", got["joints"].append, 1000)
    listener.create_subscription(Imu, "/imu", got["imu"].append, 1000)
    listener.create_subscription(Range, "/ranges", got["ranges"].append, 1000)
    pub = listener.create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, 10)
    assert ros.wait_for(lambda: pub.get_subscription_count() > 0, 5.0)
    motion = wander(arm, 5, n=3, t0=0.0)
    pub.publish(
        msgs.joint_trajectory_to_msg(
            JOINT_NAMES, motion.t, motion.q, motion.qd, motion.qdd, stamp=0.0
        )
    )
    assert ros.wait_for(lambda: node.trajectories == 1, 5.0)
    for _ in range(25):
        node.advance(0.04)
    assert ros.wait_for(lambda: len(got["joints"]) >= 125 and len(got["imu"]) >= 200, 10.0)
    names = [list(m.name) for m in got["joints"]]
    assert names[0] == list(JOINT_NAMES)
    stamps = np.array([msgs.time_to_sec(m.header.stamp) for m in got["joints"]])
    np.testing.assert_allclose(np.diff(stamps), 1 / 125, atol=1e-6)
    q = np.array([m.position for m in got["joints"]])
    np.testing.assert_allclose(q, node.sim.joints(stamps)[0], atol=1e-12)
    assert float(np.max(np.abs(q[-1] - arm.home))) > 1e-3  # it moved
    imu_t = np.array([msgs.time_to_sec(m.header.stamp) for m in got["imu"]])
    np.testing.assert_allclose(np.diff(imu_t), 0.005, atol=1e-6)
    assert {m.header.frame_id for m in got["ranges"]} <= {f"landmark_{i}" for i in range(8)}


def test_the_node_rejects_foreign_joints_and_far_away_starts(ros: RosHarness, arm: UR5) -> None:
    """A trajectory for other joints, or starting 1 rad away, is refused with a warning."""
    node = ros.add(ArmSimNode, parameter_overrides=_sim_params())
    pub = ros.node("pub").create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, 10)
    assert ros.wait_for(lambda: pub.get_subscription_count() > 0, 5.0)
    z = np.zeros((2, 6))
    t = np.array([0.0, 1.0])
    pub.publish(
        msgs.joint_trajectory_to_msg(
            [f"j{i}" for i in range(6)], t, np.vstack([arm.home] * 2), z, z
        )
    )
    pub.publish(msgs.joint_trajectory_to_msg(JOINT_NAMES, t, np.vstack([arm.home + 1.0] * 2), z, z))
    assert ros.wait_for(lambda: len(node.warnings) == 2, 5.0), node.warnings
    assert "are not the six UR joints" in node.warnings[0]
    assert "starts 1 rad from the current joints" in node.warnings[1]
    assert node.trajectories == 0


def test_bad_parameters_stop_start_up(ros: RosHarness) -> None:
    """A bias with two values and an unknown stepping mode are refused by name."""
    with pytest.raises(ConfigError, match=r"'accel_bias' = \[0\.1, 0\.2\] must have 3 values"):
        ros.add(ArmSimNode, parameter_overrides=_sim_params(accel_bias=[0.1, 0.2]))
    with pytest.raises(ConfigError, match=r"'stepping' = 'fast'.*one of 'timer', 'external'"):
        ros.add(ArmSimNode, parameter_overrides=_sim_params(stepping="fast"))
