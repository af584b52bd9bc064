"""ros.msgs.joints: joint states and joint trajectories, on hand-built and on arbitrary messages."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from imu_ipp_ros.core.arm.config import JOINT_NAMES
from imu_ipp_ros.core.errors import InputError, NonFiniteError, TimestampError
from imu_ipp_ros.ros import msgs

from .support import FLOATS, UR, converts_or_raises_ours, wire

NAMES = st.lists(st.sampled_from([*JOINT_NAMES, "gripper", ""]), max_size=8)


def test_joint_state_reorders_and_reports_missing_joints() -> None:
    """JointState in any order is returned in the requested order; a missing joint is named."""
    q = np.arange(6) * 0.1
    msg = msgs.joint_state_to_msg(1.0, UR, q, qd=-q)
    shuffled = JointState(
        header=msg.header, name=UR[::-1], position=q[::-1].tolist(), velocity=(-q[::-1]).tolist()
    )
    s = msgs.joint_state_from_msg(wire(shuffled), UR)  # type: ignore[arg-type]
    np.testing.assert_array_equal(s.q, q)
    np.testing.assert_array_equal(s.qd, -q)  # type: ignore[arg-type]
    partial = JointState(name=UR[:5], position=q[:5].tolist())
    with pytest.raises(InputError, match=r"joint_states is missing joints \['wrist_3_joint'\]"):
        msgs.joint_state_from_msg(partial, UR)


def test_joint_trajectory_round_trip_and_time_checks() -> None:
    """Times, positions, velocities, accelerations and the stamp survive the wire to 1 ns;
    non-increasing times and NaN are rejected."""
    rng = np.random.default_rng(5)
    t = np.array([0.0, 0.008, 0.5, 1.25])
    q, qd, qdd = (rng.standard_normal((4, 6)) for _ in range(3))
    traj = msgs.joint_trajectory_from_msg(
        wire(msgs.joint_trajectory_to_msg(UR, t, q, qd, qdd, stamp=7.5))  # type: ignore[arg-type]
    )
    assert traj.names == tuple(UR) and traj.stamp == pytest.approx(7.5, abs=1e-9)
    np.testing.assert_allclose(traj.t, t, atol=1e-9)
    for a, b in ((traj.q, q), (traj.qd, qd), (traj.qdd, qdd)):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(TimestampError, match="strictly increasing"):
        msgs.joint_trajectory_to_msg(UR, [0.0, 0.5, 0.5, 1.0], q, qd, qdd)
    q[2, 3] = math.nan
    with pytest.raises(NonFiniteError, match="positions contains NaN"):
        msgs.joint_trajectory_to_msg(UR, t, q, qd, qdd)
    with pytest.raises(InputError, match=r"velocities must have shape \(4, 6\)"):
        msgs.joint_trajectory_to_msg(UR, t, qd, qd[:, :5], qdd)


def test_joint_trajectory_without_velocities_gets_zeros_and_a_partial_set_is_refused() -> None:
    """No point with velocities or accelerations: zeros; velocities in only some points: an error
    naming the field."""
    msg = JointTrajectory(joint_names=UR[:2])
    for k in range(2):
        point = JointTrajectoryPoint(positions=[0.1 * k, 0.2])
        point.time_from_start.sec = k
        msg.points.append(point)
    traj = msgs.joint_trajectory_from_msg(msg)
    np.testing.assert_array_equal(traj.qd, np.zeros((2, 2)))
    np.testing.assert_array_equal(traj.qdd, np.zeros((2, 2)))
    msg.points[1].velocities = [0.0, 0.0]
    with pytest.raises(InputError, match="joint trajectory velocities must have 2 values"):
        msgs.joint_trajectory_from_msg(msg)


@settings(max_examples=200, deadline=None)
@given(NAMES, st.lists(FLOATS, max_size=8), st.lists(FLOATS, max_size=8))
def test_joint_states(names: list[str], position: list[float], velocity: list[float]) -> None:
    msg = JointState(name=names, position=position, velocity=velocity)
    converts_or_raises_ours(lambda m: msgs.joint_state_from_msg(m, JOINT_NAMES), msg)


@settings(max_examples=200, deadline=None)
@given(
    NAMES,
    st.lists(
        st.tuples(
            st.integers(0, 5),
            st.integers(0, 999_999_999),
            st.lists(FLOATS, max_size=7),
            st.lists(FLOATS, max_size=7),
        ),
        max_size=5,
    ),
)
def test_joint_trajectories(
    names: list[str], points: list[tuple[int, int, list[float], list[float]]]
) -> None:
    msg = JointTrajectory(joint_names=names)
    for sec, nanosec, q, qd in points:
        point = JointTrajectoryPoint(positions=q, velocities=qd)
        point.time_from_start.sec, point.time_from_start.nanosec = sec, nanosec
        msg.points.append(point)
    converts_or_raises_ours(msgs.joint_trajectory_from_msg, msg)
