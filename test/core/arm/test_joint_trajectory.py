"""SE(3) -> joint trajectories: recovery of a known joint motion, limits, retiming, rejections."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from sine_motion import SineMotion

from imu_ipp_ros.core.arm.config import ArmSettings, JointLimits, JointTrajectoryConfig
from imu_ipp_ros.core.arm.joint_rates import condition_numbers
from imu_ipp_ros.core.arm.joint_trajectory import JointTrajectoryError, to_joint_trajectory
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.errors import InputError
from imu_ipp_ros.core.trajectories.trajectory import Trajectory

RETIME = JointTrajectoryConfig(retime=True)


def faster(motion: SineMotion, factor: float) -> SineMotion:
    """The same joint path traversed ``factor`` times faster."""
    return SineMotion(motion.arm, motion.q0, motion.amp, motion.w * factor)


def assert_within_limits(arm: UR5, joint: object) -> None:
    q, qd, qdd = joint.q, joint.qd, joint.qdd  # type: ignore[attr-defined]
    assert np.all(q >= arm.lower) and np.all(q <= arm.upper)
    assert np.all(np.abs(qd) <= arm.velocity_limit)
    assert np.all(np.abs(qdd) <= arm.acceleration_limit)


def test_joint_trajectory_recovers_the_joint_motion_that_made_the_poses(
    arm: UR5, motion: SineMotion
) -> None:
    """Positions, velocities (Jacobian) and accelerations (with Jdot qdot) match the true motion."""
    t = np.linspace(0.0, 2.0, 201)
    joint = to_joint_trajectory(arm, motion.trajectory(t), motion.q0)
    np.testing.assert_allclose(joint.t, t)
    np.testing.assert_allclose(joint.q, motion.q(t), atol=1e-9)
    np.testing.assert_allclose(joint.qd, motion.qd(t), atol=1e-6)
    np.testing.assert_allclose(joint.qdd, motion.qdd(t), atol=5e-3)
    assert joint.q.shape == (len(t), len(arm.joint_names))  # one column per UR joint, in order
    assert joint.t_end - joint.t_start == t[-1] - t[0]  # not retimed


def test_every_sample_of_produced_trajectories_is_within_the_limits(arm: UR5) -> None:
    """For random motions (some retimed), every accepted sample is within q, qdot, qddot limits."""
    rng = np.random.default_rng(11)
    q0 = np.array([0.0, -1.7, 1.5, -1.4, -1.57, 0.0])
    accepted = 0
    for _ in range(12):
        m = SineMotion(arm, q0, rng.uniform(0.05, 0.3, 6), rng.uniform(0.5, 6.0, 6))
        try:
            joint = to_joint_trajectory(arm, m.trajectory(np.linspace(0, 1.0, 41)), q0, RETIME)
        except JointTrajectoryError:
            continue
        accepted += 1
        assert_within_limits(arm, joint)
    assert accepted >= 6


def test_retiming_preserves_the_path_and_meets_the_binding_limit(
    arm: UR5, motion: SineMotion
) -> None:
    """A 5x faster copy is slowed uniformly: same joint path, rates scaled, peak at the limit."""
    n = 81
    slow = to_joint_trajectory(arm, motion.trajectory(np.linspace(0, 2.0, n)), motion.q0)
    fast_motion = faster(motion, 5.0)
    t_fast = np.linspace(0, 0.4, n)
    joint = to_joint_trajectory(arm, fast_motion.trajectory(t_fast), motion.q0, RETIME)
    time_scale = (joint.t_end - joint.t_start) / (t_fast[-1] - t_fast[0])
    assert 1.0 < time_scale <= RETIME.max_time_scale
    np.testing.assert_allclose(joint.q, slow.q, atol=1e-9)
    np.testing.assert_allclose(joint.t, t_fast * time_scale)
    np.testing.assert_allclose(joint.qd, fast_motion.qd(t_fast) / time_scale, atol=1e-5)
    assert_within_limits(arm, joint)
    # Uniform scaling is the smallest slow-down: some limit (incl. between samples) is met exactly.
    peak_v = np.max(np.abs(joint.qd) / arm.velocity_limit)
    peak_a = np.max(np.abs(joint.qdd) / arm.acceleration_limit)
    assert max(peak_v, peak_a) > 0.95


def test_limit_violations_are_rejected_without_retiming(arm: UR5, motion: SineMotion) -> None:
    """Wide pan sweep -> "velocity"; small but jerky -> "acceleration"; too fast to retime."""
    sweep = SineMotion(arm, motion.q0, np.array([2.5, 0, 0, 0, 0, 0]), np.full(6, 1.5))
    with pytest.raises(
        JointTrajectoryError, match=r"velocity at sample 0: peak joint speed 1\.19x"
    ):
        to_joint_trajectory(arm, sweep.trajectory(np.linspace(0, 1.0, 101)), motion.q0)
    t = np.linspace(0, 0.4, 41)
    jerky = SineMotion(arm, motion.q0, np.full(6, 0.01), np.full(6, 30.0))
    with pytest.raises(JointTrajectoryError, match="acceleration") as info:
        to_joint_trajectory(arm, jerky.trajectory(np.linspace(0, 0.4, 161)), motion.q0)
    assert info.value.reason == "acceleration"
    with pytest.raises(JointTrajectoryError, match="more than max_time_scale 3"):
        to_joint_trajectory(arm, faster(motion, 30.0).trajectory(t / 10), motion.q0, RETIME)


def test_unreachable_colliding_and_jumping_trajectories_are_rejected_by_reason(
    arm: UR5, motion: SineMotion
) -> None:
    """Out of reach -> "ik"; pose inside the table -> "collision"; start far away -> "jump"."""
    t = np.linspace(0, 1.0, 11)
    with pytest.raises(
        JointTrajectoryError, match=r"ik at sample 0: .* m outside the UR5 workspace"
    ):
        to_joint_trajectory(arm, Trajectory.stationary(t, [0.0, 0.0, 2.0]), None)
    into_table = np.array([0.0, -0.3, 1.6, -1.87, -1.5708, 0.0])
    T = arm.fk(into_table)
    with pytest.raises(JointTrajectoryError, match=r"collision at sample 0: .*table") as info:
        to_joint_trajectory(arm, Trajectory.stationary(t, T[:3, 3], T[:3, :3]), into_table)
    assert info.value.reason == "collision"
    q_far = motion.q0 + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    with pytest.raises(JointTrajectoryError, match=r"jump at sample 0: joint wrist_3_joint moves"):
        to_joint_trajectory(arm, motion.trajectory(t), q_far)


def test_joint_limit_and_singularity_are_rejected(
    settings: ArmSettings, motion: SineMotion
) -> None:
    """Wrist 3 confined to +-0.1 rad -> "joint_limit"; a wrist singularity -> "singularity"."""
    lower = np.array([-6.28, -6.28, -3.14, -6.28, -6.28, -0.1])
    narrow = UR5.from_config(
        dataclasses.replace(settings.arm, limits=JointLimits(lower=lower, upper=-lower))
    )
    t = np.linspace(0, 2.0, 41)
    with pytest.raises(JointTrajectoryError, match="joint_limit") as info:
        to_joint_trajectory(narrow, motion.trajectory(t), motion.q0)
    assert info.value.reason == "joint_limit"
    q_singular = np.array([0.0, -1.7, 1.5, -1.4, 0.0, 0.0])
    arm = UR5.from_config(settings.arm)
    T = arm.fk(q_singular)
    with pytest.raises(JointTrajectoryError, match="singularity at sample 0: Jacobian condition"):
        to_joint_trajectory(arm, Trajectory.stationary(t, T[:3, 3], T[:3, :3]), q_singular)


def test_bad_q_start_and_configs_are_rejected(arm: UR5, motion: SineMotion) -> None:
    """A q_start of the wrong shape and non-positive config values raise clear errors."""
    from imu_ipp_ros.core.errors import ConfigError

    traj = motion.trajectory(np.linspace(0, 1, 5))
    with pytest.raises(InputError, match="q_start must be 6 finite joint angles"):
        to_joint_trajectory(arm, traj, np.zeros(5))
    with pytest.raises(
        ConfigError,
        match=r"joint_trajectory\.max_jump = -0\.1 is out of range: allowed \(0, inf\) .*\[rad\]",
    ):
        JointTrajectoryConfig(max_jump=-0.1)
    with pytest.raises(
        ConfigError,
        match=r"joint_trajectory\.max_time_scale = 0\.5 is out of range: allowed \[1, inf\)",
    ):
        JointTrajectoryConfig(max_time_scale=0.5)


def test_collision_between_samples_is_caught_on_the_joint_spline(
    arm: UR5, motion: SineMotion
) -> None:
    """Two free samples whose joint spline dips the tool into the table are rejected for collision,
    and only because of the dense checks (a huge collision_step lets the edge through)."""
    dip = SineMotion(arm, motion.q0, np.array([0.0, 2.0, 0.0, 0.0, 0.0, 0.0]), np.full(6, 1.0))
    t = np.array([0.0, np.pi])
    assert not arm.in_collision_many(dip.q(t)).any()
    traj = dip.trajectory(t)
    with pytest.raises(JointTrajectoryError, match=r"collision at sample 0: .*table"):
        to_joint_trajectory(arm, traj, motion.q0)
    sparse = JointTrajectoryConfig(collision_step=100.0)
    assert len(to_joint_trajectory(arm, traj, motion.q0, sparse)) == 2


def test_condition_test_decides_like_the_svd_around_the_limit() -> None:
    """cond < limit from the Frobenius-bound shortcut equals the SVD's answer, singular J included."""
    rng = np.random.default_rng(3)
    limit = 1e6
    U = np.linalg.qr(rng.normal(size=(200, 6, 6)))[0]
    V = np.linalg.qr(rng.normal(size=(200, 6, 6)))[0]
    target = 10.0 ** rng.uniform(0.0, 9.0, 200)  # condition numbers on both sides of the limit
    s = np.geomspace(np.ones(200), 1.0 / target, 6, axis=1)
    J = np.einsum("nij,nj,nkj->nik", U, s, V)
    J[7] = 0.0  # exactly singular: inv fails for the batch, the SVD decides
    sv = np.linalg.svd(J, compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        truth = sv[:, 0] / sv[:, -1] < limit
    got = condition_numbers(J, limit) < limit
    np.testing.assert_array_equal(got, truth)
    assert 50 < truth.sum() < 190  # both verdicts occur
