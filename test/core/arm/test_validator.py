"""The UR5 edge validator: verdicts, the configuration handed on, and the tally of rejections."""

from __future__ import annotations

import numpy as np
from joint_motion import JointMotion

from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.arm.validator import ArmEdgeValidator
from imu_ipp_ros.core.planning.validity import EdgeValidator, EdgeVerdict
from imu_ipp_ros.core.trajectory import Trajectory


def test_feasible_edge_is_accepted_with_the_end_configuration(
    arm: UR5, motion: JointMotion
) -> None:
    """An executable edge is ok; q_end is the true configuration at the edge's last pose."""
    validator: EdgeValidator = ArmEdgeValidator(arm)
    t = np.linspace(0.0, 1.0, 21)
    verdict = validator(motion.trajectory(t), motion.q0)
    assert verdict.ok and verdict.reason is None
    assert verdict.q_end is not None
    np.testing.assert_allclose(verdict.q_end, motion.q(t)[-1], atol=1e-9)
    np.testing.assert_allclose(arm.fk(verdict.q_end)[:3, 3], motion.trajectory(t).p[-1], atol=1e-9)


def test_rejections_are_counted_by_reason(arm: UR5, motion: JointMotion) -> None:
    """ik, jump, velocity and collision rejections each land in their own count; ok ones too."""
    validator = ArmEdgeValidator(arm)
    t = np.linspace(0.0, 1.0, 21)
    good = motion.trajectory(t)
    into_table = np.array([0.0, -0.3, 1.6, -1.87, -1.5708, 0.0])
    T = arm.fk(into_table)
    fast = JointMotion(arm, motion.q0, np.array([2.5, 0, 0, 0, 0, 0]), np.full(6, 1.5))
    verdicts = [
        validator(good, motion.q0),
        validator(good, None),
        validator(Trajectory.stationary(t, [0.0, 0.0, 2.0]), None),
        validator(good, motion.q0 + np.array([0, 0, 0, 0, 0, 1.0])),
        validator(fast.trajectory(np.linspace(0, 1.0, 101)), motion.q0),
        validator(Trajectory.stationary(t, T[:3, 3], T[:3, :3]), into_table),
    ]
    assert [v.reason for v in verdicts] == [None, None, "ik", "jump", "velocity", "collision"]
    assert all(v.q_end is None for v in verdicts[2:])
    summary = validator.summary()
    assert summary["ok"] == 2 and summary["ik"] == 1 and summary["jump"] == 1
    assert summary["velocity"] == 1 and summary["collision"] == 1 and summary["acceleration"] == 0
    assert validator.checked == 6 and validator.rejected == 4
    validator.reset()
    assert validator.checked == 0


def test_edge_verdict_ok_follows_the_reason() -> None:
    """EdgeVerdict.ok is True exactly when no reason is given."""
    assert EdgeVerdict(None).ok
    assert not EdgeVerdict("collision").ok
