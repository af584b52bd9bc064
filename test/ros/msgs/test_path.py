"""ros.msgs.path: paths and point clouds, on hand-built and on arbitrary messages."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import PointCloud2, PointField

from imu_ipp_ros.core.errors import InputError
from imu_ipp_ros.ros import msgs

from .support import SMALL, converts_or_raises_ours, rotation, wire


def test_path_round_trip() -> None:
    """A path of poses survives the wire (positions exact, rotations to 1e-12), with its frame."""
    rng = np.random.default_rng(6)
    t = np.linspace(0.0, 1.0, 5)
    p = rng.standard_normal((5, 3))
    R = np.stack([rotation(rng) for _ in range(5)])
    path = msgs.path_from_msg(wire(msgs.path_to_msg(t, p, R, "base_link")))  # type: ignore[arg-type]
    np.testing.assert_allclose(path.t, t, atol=1e-9)
    np.testing.assert_array_equal(path.p, p)
    np.testing.assert_allclose(path.R, R, atol=1e-12)
    assert path.frame_id == "base_link"


def test_point_cloud_float32_and_float64_layouts() -> None:
    """A float32 cloud round trips; a hand-built float64 cloud with padding and a NaN point is
    read field by field (NaN point dropped); a cloud without z is rejected."""
    rng = np.random.default_rng(7)
    pts = rng.standard_normal((10, 3))
    got = msgs.cloud_to_points(wire(msgs.points_to_cloud(pts, "world")))  # type: ignore[arg-type]
    np.testing.assert_allclose(got, pts, rtol=1e-6, atol=1e-6)
    rec = np.zeros(3, dtype=[("x", "<f8"), ("y", "<f8"), ("pad", "<f4"), ("z", "<f8")])
    rec["x"], rec["y"], rec["z"] = [1.0, 2.0, math.nan], [3.0, 4.0, 0.0], [5.0, 6.0, 0.0]
    fields = [
        PointField(name="x", offset=0, datatype=PointField.FLOAT64, count=1),
        PointField(name="y", offset=8, datatype=PointField.FLOAT64, count=1),
        PointField(name="z", offset=20, datatype=PointField.FLOAT64, count=1),
    ]
    cloud = PointCloud2(
        height=1,
        width=3,
        fields=fields,
        point_step=28,
        row_step=84,
        data=rec.tobytes(),
        is_dense=False,
    )
    np.testing.assert_array_equal(msgs.cloud_to_points(cloud), [[1.0, 3.0, 5.0], [2.0, 4.0, 6.0]])
    cloud.fields = fields[:2]
    with pytest.raises(InputError, match=r"point cloud lacks fields \['z'\]"):
        msgs.cloud_to_points(cloud)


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
    converts_or_raises_ours(msgs.cloud_to_points, msg)
