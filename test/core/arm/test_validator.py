"""The UR5 edge validator: verdicts, the configuration handed on, and the tally of rejections."""

from __future__ import annotations

import numpy as np
import pytest
from sine_motion import SineMotion

from imu_ipp_ros.core.arm.config import ArmSettings, JointTrajectoryConfig
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.arm.validator import ArmEdgeValidator
from imu_ipp_ros.core.errors import InputError
from imu_ipp_ros.core.planning.validity import EdgeValidator, EdgeVerdict
from imu_ipp_ros.core.trajectories.trajectory import Trajectory


def test_feasible_edge_is_accepted_with_the_end_configuration(arm: UR5, motion: SineMotion) -> None:
    """An executable edge is ok; q_end is the true configuration at the edge's last pose."""
    validator: EdgeValidator = ArmEdgeValidator(arm)
    t = np.linspace(0.0, 1.0, 21)
    verdict = validator(motion.trajectory(t), motion.q0)
    assert verdict.ok and verdict.reason is None
    assert verdict.q_end is not None
    np.testing.assert_allclose(verdict.q_end, motion.q(t)[-1], atol=1e-9)
    np.testing.assert_allclose(arm.fk(verdict.q_end)[:3, 3], motion.trajectory(t).p[-1], atol=1e-9)


def test_rejections_are_counted_by_reason(arm: UR5, motion: SineMotion) -> None:
    """ik, jump, velocity and collision rejections each land in their own count; ok ones too."""
    validator = ArmEdgeValidator(arm)
    t = np.linspace(0.0, 1.0, 21)
    good = motion.trajectory(t)
    into_table = np.array([0.0, -0.3, 1.6, -1.87, -1.5708, 0.0])
    T = arm.fk(into_table)
    fast = SineMotion(arm, motion.q0, np.array([2.5, 0, 0, 0, 0, 0]), np.full(6, 1.5))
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


def _reference_verdict(
    arm: UR5, traj: Trajectory, q_start: np.ndarray | None, cfg: JointTrajectoryConfig
) -> tuple[str | None, np.ndarray | None]:
    """The checks of joint_trajectory spelt out one sample, one interval, one collision at a time.

    Per-sample IK (the branch nearest the previous configuration), per-sample Jacobian condition
    number and solves, each interval's quintic found by solving its six boundary conditions, and
    ``in_collision`` at every checkpoint (every sample, plus interval points so that consecutive
    checks are at most ``collision_step`` of joint travel apart).
    """
    n = len(traj)
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3], poses[:, :3, 3] = traj.R, traj.p
    prev = arm.home if q_start is None else q_start
    sols = [arm.ik_branches(poses[i], prev[5]) for i in range(n)]
    if any(not s.valid[0].any() for s in sols):
        return "ik", None
    Q = np.zeros((n, 6))
    for i in range(n):
        q, inside = arm.nearest_representation(sols[i].q[0], prev)
        ok = sols[i].valid[0] & inside
        if not ok.any():
            return "joint_limit", None
        dist = [np.linalg.norm(q[b] - prev) if ok[b] else np.inf for b in range(8)]
        Q[i] = prev = q[int(np.argmin(dist))]
    for i in range(n):
        if np.abs(arm.fk(Q[i]) - poses[i]).max() > 5e-6:
            return "ik", None
    path = Q if q_start is None else np.vstack([q_start, Q])
    if np.abs(np.diff(path, axis=0)).max(initial=0.0) > cfg.max_jump:
        return "jump", None
    omega_dot = np.gradient(traj.omega, traj.t, axis=0, edge_order=2)
    qd, qdd = np.zeros((n, 6)), np.zeros((n, 6))
    for i in range(n):
        J = arm.jacobian(Q[i])
        if not np.linalg.cond(J) < cfg.singular_cond:
            return "singularity", None
        qd[i] = np.linalg.solve(J, np.concatenate([traj.v[i], traj.R[i] @ traj.omega[i]]))
        accel = np.concatenate([traj.a[i], traj.R[i] @ omega_dot[i]])
        qdd[i] = np.linalg.solve(J, accel - arm.acceleration_drift(Q[i], qd[i]))
    t = traj.t - traj.t[0]
    s = np.arange(1, cfg.substeps + 1) / (cfg.substeps + 1)
    speeds, accels, checkpoints = [np.abs(qd)], [np.abs(qdd)], []
    for k in range(n - 1):
        h = t[k + 1] - t[k]
        # p(tau) = sum c_j tau^j on [0, h] through (q, qd, qdd) at both ends, solved per interval.
        A = np.array(
            [
                [1, 0, 0, 0, 0, 0],
                [0, 1, 0, 0, 0, 0],
                [0, 0, 2, 0, 0, 0],
                [1, h, h**2, h**3, h**4, h**5],
                [0, 1, 2 * h, 3 * h**2, 4 * h**3, 5 * h**4],
                [0, 0, 2, 6 * h, 12 * h**2, 20 * h**3],
            ]
        )
        c = np.linalg.solve(A, np.stack([Q[k], qd[k], qdd[k], Q[k + 1], qd[k + 1], qdd[k + 1]]))
        poly = [np.polynomial.Polynomial(c[:, j]) for j in range(6)]
        tau = s * h
        x = np.stack([p(tau) for p in poly], axis=1)
        if ((x < arm.lower) | (x > arm.upper)).any():
            return "joint_limit", None
        speeds.append(np.abs(np.stack([p.deriv()(tau) for p in poly], axis=1)))
        accels.append(np.abs(np.stack([p.deriv(2)(tau) for p in poly], axis=1)))
        travel = np.abs(np.diff(np.vstack([Q[k], x, Q[k + 1]]), axis=0)).sum(axis=0).max()
        m = max(int(np.ceil(travel / cfg.collision_step)) - 1, 0)
        extra = (np.arange(1, m + 1) / (m + 1)) * h
        checkpoints.append([Q[k], *(np.array([p(e) for p in poly]) for e in extra)])
    checkpoints.append([Q[-1]])
    ratio_v = max((v / arm.velocity_limit).max() for v in speeds)
    ratio_a = max((a / arm.acceleration_limit).max() for a in accels)
    if ratio_v > 1.0 or ratio_a > 1.0:
        return ("velocity" if ratio_v >= np.sqrt(ratio_a) else "acceleration"), None
    if any(arm.in_collision(q) for group in checkpoints for q in group):
        return "collision", None
    return None, Q[-1]


def test_batched_verdicts_equal_a_per_sample_reference(
    arm: UR5, settings: ArmSettings, motion: SineMotion
) -> None:
    """validate_many and the per-edge call give exactly the reference's verdicts on random edges."""
    rng = np.random.default_rng(7)
    cfg = settings.joint_trajectory
    t = np.linspace(0.0, 1.0, 21)
    trajs, starts = [], []
    for _ in range(36):
        q0 = motion.q0 + rng.normal(0.0, 0.4, 6)
        m = SineMotion(arm, q0, rng.uniform(0.0, 0.6, 6), rng.uniform(0.5, 3.2, 6))
        trajs.append(m.trajectory(t))
        kick = rng.random() < 0.15
        starts.append(q0 + (np.array([0, 0, 0, 0, 0, 0.8]) if kick else 0.0))
    trajs.append(Trajectory.stationary(t, [0.0, 0.0, 2.0]))
    starts.append(None)
    expected = [_reference_verdict(arm, tr, q, cfg) for tr, q in zip(trajs, starts, strict=True)]
    batched = ArmEdgeValidator(arm, cfg).validate_many(trajs, starts)
    single = [ArmEdgeValidator(arm, cfg)(tr, q) for tr, q in zip(trajs, starts, strict=True)]
    reasons = [r for r, _ in expected]
    assert len(set(reasons)) >= 4, reasons  # ok and several rejection kinds are exercised
    assert [v.reason for v in batched] == reasons
    assert [v.reason for v in single] == reasons
    for (reason, q_end), got in zip(expected, batched, strict=True):
        if reason is None:
            assert got.q_end is not None
            np.testing.assert_allclose(got.q_end, q_end, atol=1e-9)


def test_validate_many_needs_one_start_per_edge(arm: UR5, motion: SineMotion) -> None:
    """A batch with more trajectories than starts is refused with a message naming q_starts."""
    traj = motion.trajectory(np.linspace(0.0, 1.0, 21))
    with pytest.raises(InputError, match="q_starts must give one start per trajectory: 1 for 2"):
        ArmEdgeValidator(arm).validate_many([traj, traj], [motion.q0])
