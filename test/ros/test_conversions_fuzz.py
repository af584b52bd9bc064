"""Messages with arbitrary variable-length contents: a conversion returns, or raises one of the
package's errors (which the nodes log and drop), never anything else.

Fixed-size fields (covariances, K, quaternions) are enforced by the message types themselves; the
variable-length ones (names, positions, point data, layouts, trajectory points) are what a foreign
publisher can get wrong, so those are drawn here.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import JointState, PointCloud2, PointField
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from imu_ipp_ros.core.arm.config import JOINT_NAMES
from imu_ipp_ros.core.errors import ImuIppError
from imu_ipp_ros.ros import conversions as conv

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
NAMES = st.lists(st.sampled_from([*JOINT_NAMES, "gripper", ""]), max_size=8)
SMALL = st.integers(0, 24)


def _converts_or_raises_ours(convert: Callable[[Any], Any], msg: Any) -> None:
    with contextlib.suppress(ImuIppError):  # anything else fails the test
        convert(msg)


@settings(max_examples=200, deadline=None)
@given(NAMES, st.lists(FLOATS, max_size=8), st.lists(FLOATS, max_size=8))
def test_joint_states(names: list[str], position: list[float], velocity: list[float]) -> None:
    msg = JointState(name=names, position=position, velocity=velocity)
    _converts_or_raises_ours(lambda m: conv.joint_state_from_msg(m, JOINT_NAMES), msg)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.sampled_from("xyzi"), st.integers(0, 16), st.integers(0, 9)), max_size=4),
    SMALL,
    st.integers(0, 3),
    st.integers(0, 40),
    st.integers(0, 40),
    st.binary(max_size=200),
    st.booleans(),
)
def test_point_clouds(
    fields: list[tuple[str, int, int]],
    width: int,
    height: int,
    point_step: int,
    row_step: int,
    data: bytes,
    big_endian: bool,
) -> None:
    msg = PointCloud2(
        fields=[PointField(name=n, offset=o, datatype=d, count=1) for n, o, d in fields],
        width=width,
        height=height,
        point_step=point_step,
        row_step=row_step,
        data=data,
        is_bigendian=big_endian,
    )
    _converts_or_raises_ours(conv.cloud_to_points, msg)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.sampled_from(["rows", "cols", "x"]), SMALL, st.integers(0, 500))),
    st.integers(0, 5),
    st.lists(FLOATS, max_size=450),
)
def test_full_covariances(dims: list[tuple[str, int, int]], offset: int, data: list[float]) -> None:
    msg = Float64MultiArray(data=data)
    msg.layout.dim = [MultiArrayDimension(label=a, size=b, stride=c) for a, b, c in dims]
    msg.layout.data_offset = offset
    _converts_or_raises_ours(conv.covariance_from_msg, msg)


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
    _converts_or_raises_ours(conv.joint_trajectory_from_msg, msg)
