"""The receding-horizon stitcher's final safety gate (nothing that violates a limit, collides, or
jumps is ever published) and its release of a stretch at the current joint state."""

from __future__ import annotations

import typing
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from imu_ipp_ros.core.arm.joint_motion import JointMotion, check_motion
from imu_ipp_ros.core.errors import PlanningError
from imu_ipp_ros.core.planning.receding import RecedingPlanner, SafetyLimits, Stretch, StretchStart
from imu_ipp_ros.core.planning.result import PlanResult
from imu_ipp_ros.core.trajectories.trajectory import KinematicState

J = 6
LOWER, UPPER = -np.full(J, 2.0), np.full(J, 2.0)
VEL, ACC = np.full(J, 3.0), np.full(J, 5.0)


def collides(q: np.ndarray) -> bool:
    """A stand-in obstacle: joints 0 and 1 may not both exceed 1 rad."""
    return bool(q[0] > 1.0 and q[1] > 1.0)


@st.composite
def motions(draw: Any) -> JointMotion:
    """Random waypoint motions, ending at rest, often violating some limit between waypoints."""
    n = draw(st.integers(2, 6))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    dt = rng.uniform(0.05, 1.0, n - 1)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    scale = draw(st.sampled_from([0.3, 1.0, 2.5]))
    q = rng.uniform(-1.0, 1.0, (n, J)) * scale
    qd = rng.uniform(-1.0, 1.0, (n, J)) * scale * 2
    qdd = rng.uniform(-1.0, 1.0, (n, J)) * scale * 4
    qd[-1] = 0.0
    qdd[-1] = 0.0
    return JointMotion(t, q, qd, qdd)


def dense_violation(m: JointMotion) -> bool:
    """Independent check: sample every 0.5 ms and every waypoint; any limit exceeded?"""
    ts = np.arange(m.t_start, m.t_end, 5e-4)
    q, qd, qdd = m.evaluate(ts)
    q, qd, qdd = (np.vstack([a, b]) for a, b in ((q, m.q), (qd, m.qd), (qdd, m.qdd)))
    eps = 1e-7
    return bool(
        np.any(q < LOWER - eps)
        or np.any(q > UPPER + eps)
        or np.any(np.abs(qd) > VEL + eps)
        or np.any(np.abs(qdd) > ACC + eps)
        or any(collides(x) for x in q[::4])
    )


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(motions())
def test_a_motion_the_gate_accepts_never_violates_a_limit_anywhere(m: JointMotion) -> None:
    """check_motion finds the extrema of every quintic segment: if it accepts a motion, a dense
    0.5 ms sampling (independent of the gate's instants) finds no limit exceeded and no collision."""
    if check_motion(m, LOWER, UPPER, VEL, ACC, collides) is None:
        assert not dense_violation(m)


@settings(max_examples=300, deadline=None)
@given(motions())
def test_the_gate_rejects_every_motion_a_dense_check_finds_unsafe(m: JointMotion) -> None:
    """Conversely, every limit violation the dense sampling sees is reported by the gate."""
    ts = np.arange(m.t_start, m.t_end, 5e-4)
    q, qd, qdd = m.evaluate(ts)
    eps = 1e-6
    limits_bad = bool(
        np.any(q < LOWER - eps) or np.any(q > UPPER + eps)
        or np.any(np.abs(qd) > VEL + eps) or np.any(np.abs(qdd) > ACC + eps)
    )  # fmt: skip
    if limits_bad:
        assert check_motion(m, LOWER, UPPER, VEL, ACC) is not None


class _Arm:
    def fk(self, q: Any) -> np.ndarray:
        return np.eye(4)


def _planner() -> RecedingPlanner:
    def never(*_: Any) -> Any:
        raise AssertionError("not used")

    return RecedingPlanner(
        _Arm(), never, never, None, SafetyLimits(LOWER, UPPER, VEL, ACC, collides)
    )


@settings(max_examples=200, deadline=None)
@given(motions(), st.floats(-0.2, 0.2))
def test_the_publish_gate_only_lets_safe_motions_starting_at_the_joint_state_through(
    m: JointMotion, offset: float
) -> None:
    """RecedingPlanner.check (called right before every publish) raises unless the motion is
    within all limits, collision-free, ends at rest and starts at the current joint state."""
    q_now = m.q[0] + offset
    try:
        _planner().check(m, q_now)
    except PlanningError as err:
        assert str(err).startswith("unsafe trajectory")
        return
    assert not dense_violation(m)
    assert np.max(np.abs(m.q[0] - q_now)) <= 0.05


def test_a_violation_message_names_the_quantity_joint_time_and_limit() -> None:
    """The gate's message says what is violated, where and by how much."""
    m = JointMotion(
        np.array([0.0, 1.0]),
        np.array([[0.0] * J, [1.9] + [0.0] * 5]),
        np.zeros((2, J)),
        np.zeros((2, J)),
    )
    with pytest.raises(
        PlanningError,
        match=r"unsafe trajectory: velocity limit of joint 0 violated at t = 0\.5\d* s: 3\.5\d* rad/s beyond 3 rad/s",
    ):
        _planner().check(m, np.zeros(J))
    with pytest.raises(PlanningError, match=r"starts 0\.1 rad away from the current joint state"):
        _planner().check(JointMotion.at_rest(0.0, np.zeros(J)), np.full(J, 0.1))


def _release_setup() -> tuple[RecedingPlanner, Stretch]:
    """A RecedingPlanner over a fake 6-joint arm (identity FK) with wide limits, and a stretch
    planned at t0 = 10 s that moves joint 0 from 0 to 0.3 rad in 2 s."""

    class Arm:
        def fk(self, q: Any) -> np.ndarray:
            return np.eye(4)

    def unused(*_: Any) -> Any:
        raise AssertionError("not used")

    big = np.full(6, 10.0)
    receding = RecedingPlanner(Arm(), unused, unused, None, SafetyLimits(-big, big, big, big))
    q = np.zeros((2, 6))
    q[1, 0] = 0.3
    motion = JointMotion(np.array([10.0, 12.0]), q, np.zeros((2, 6)), np.zeros((2, 6)))
    state = KinematicState.at_rest(np.zeros(3), np.eye(3), 10.0)
    start = StretchStart(10.0, q[0], state, np.eye(21), generation=0, idle=True)
    return receding, Stretch(motion, typing.cast(PlanResult, None), start, 0.0)


def test_a_late_stretch_is_released_shifted_to_start_now_at_the_waiting_pose() -> None:
    """Published 1.5 s after its planned start with the arm idle, the stretch starts now at its
    start configuration and keeps its 2 s duration and end configuration."""
    receding, stretch = _release_setup()
    m = receding.release(stretch, 11.5, np.zeros(6))
    assert m.t_start == pytest.approx(11.5) and m.t_end == pytest.approx(13.5)
    np.testing.assert_allclose(m.q[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(m.q[-1], stretch.motion.q[-1], atol=1e-12)


def test_a_stretch_released_while_the_arm_moves_continues_from_the_current_state() -> None:
    """With the committed motion still running, the released motion starts now at the motion's
    interpolated state there; a joint state elsewhere fails the final gate."""
    receding, stretch = _release_setup()
    receding.commit(stretch.motion)  # the same motion is now executing
    q_mid = stretch.motion.evaluate([11.0])[0][0]
    m = receding.release(stretch, 11.0, q_mid)
    assert m.t_start == pytest.approx(11.0) and m.t_end == pytest.approx(12.0)
    np.testing.assert_allclose(m.q[0], q_mid, atol=1e-12)
    assert 0.0 < q_mid[0] < 0.3
    with pytest.raises(PlanningError, match=r"starts 0\.\d+ rad away from the current joint state"):
        receding.release(stretch, 11.0, np.zeros(6))


def test_the_gate_compares_a_late_joint_state_with_the_committed_motion_at_its_stamp() -> None:
    """A joint state 0.2 s old lags the moving arm by more than the tolerance: with its stamp it
    is checked against where the committed motion was then and passes; off the motion, or older
    than 0.25 s (a stalled joint-state stream), it fails."""
    receding, stretch = _release_setup()
    receding.commit(stretch.motion)
    q_then = stretch.motion.evaluate([10.8])[0][0]
    with pytest.raises(PlanningError, match=r"starts 0\.0[5-9]\d* rad away"):
        receding.release(stretch, 11.0, q_then)  # no stamp: compared with the motion now
    m = receding.release(stretch, 11.0, q_then, 10.8)
    assert m.t_start == pytest.approx(11.0)
    with pytest.raises(PlanningError, match=r"starts 0\.\d+ rad away"):
        receding.release(stretch, 11.0, q_then + 0.06, 10.8)
    q_stalled = stretch.motion.evaluate([10.5])[0][0]  # 0.5 s old: the stream has stalled
    with pytest.raises(PlanningError, match=r"starts 0\.\d+ rad away"):
        receding.release(stretch, 11.0, q_stalled, 10.5)
