"""nav_msgs/Path (timed poses) and sensor_msgs/PointCloud2 (points, e.g. landmarks)."""

from __future__ import annotations

import array
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from nav_msgs.msg import Path
from numpy.typing import ArrayLike
from sensor_msgs.msg import PointCloud2, PointField

from ...core import so3
from ...core.checks import Array, check_array
from ...core.errors import InputError
from .fields import check_frame, vector_from_msg
from .time import header, time_to_sec

__all__ = ["PathPoses", "cloud_to_points", "path_from_msg", "path_to_msg", "points_to_cloud"]

_DTYPES = {PointField.FLOAT32: "f4", PointField.FLOAT64: "f8"}


@dataclass(frozen=True)
class PathPoses:
    """A nav_msgs/Path as arrays.

    Attributes:
        t: Stamp of each pose [s], (N,).
        p: Positions [m], (N, 3).
        R: Orientations, (N, 3, 3).
        frame_id: Frame of the path (``header.frame_id``).
    """

    t: Array
    p: Array
    R: Array
    frame_id: str


def path_to_msg(t: ArrayLike, p: ArrayLike, R: ArrayLike, frame_id: str) -> Path:
    """Poses ``p (N,3)``, ``R (N,3,3)`` at times ``t (N,)`` [s] -> nav_msgs/Path."""
    t = check_array("path times", t)
    n = t.shape[0]
    P = check_array("path positions", p, (n, 3))
    Rs = np.asarray(R, dtype=np.float64).reshape(n, 3, 3)
    # One batched conversion for the whole path rather than one per pose.
    q = so3.quaternion_from_matrix(so3.check_rotation(Rs, "path orientations"))
    msg = Path(header=header(float(t[0]) if n else 0.0, frame_id))
    msg.poses = [
        PoseStamped(
            header=header(float(t[i]), frame_id),
            pose=Pose(
                position=Point(x=float(P[i, 0]), y=float(P[i, 1]), z=float(P[i, 2])),
                orientation=Quaternion(
                    x=float(q[i, 0]), y=float(q[i, 1]), z=float(q[i, 2]), w=float(q[i, 3])
                ),
            ),
        )
        for i in range(n)
    ]
    return msg


def path_from_msg(msg: Path) -> PathPoses:
    """nav_msgs/Path -> :class:`PathPoses`.

    Raises:
        NonFiniteError: NaN/inf in a position.
        InputError: A quaternion is NaN or far from unit norm.
    """
    t = np.array([time_to_sec(ps.header.stamp) for ps in msg.poses], dtype=np.float64)
    p = check_array(
        "path positions",
        np.array([vector_from_msg(ps.pose.position) for ps in msg.poses]).reshape(-1, 3),
    )
    q = np.array([[o.x, o.y, o.z, o.w] for o in (ps.pose.orientation for ps in msg.poses)]).reshape(
        -1, 4
    )
    return PathPoses(t, p, so3.matrix_from_quaternion(q), msg.header.frame_id.lstrip("/"))


def points_to_cloud(points: ArrayLike, frame_id: str, t: float = 0.0) -> PointCloud2:
    """Points ``(N, 3)`` [m] -> sensor_msgs/PointCloud2 with float32 fields x, y, z (dense)."""
    pts = check_array("points", points)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InputError(f"points must have shape (N, 3), got {pts.shape}")
    data = pts.astype("<f4").tobytes()
    fields = [
        PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
        for i, n in enumerate("xyz")
    ]
    return PointCloud2(
        header=header(t, frame_id),
        height=1,
        width=pts.shape[0],
        fields=fields,
        is_bigendian=False,
        point_step=12,
        row_step=12 * pts.shape[0],
        data=array.array("B", data),
        is_dense=True,
    )


def cloud_to_points(msg: PointCloud2, frames: Collection[str] | None = None) -> Array:
    """sensor_msgs/PointCloud2 (x, y, z as float32 or float64) -> points ``(N, 3)`` float64 [m].

    Points holding NaN/inf (how non-dense clouds mark invalid points) are dropped.

    Raises:
        InputError: Missing x/y/z field, unsupported field type, or data size not matching
            ``height * row_step``; ``header.frame_id`` not in ``frames``.
    """
    check_frame("cloud header.frame_id", msg.header.frame_id, frames)
    by_name = {f.name: f for f in msg.fields}
    missing = [n for n in "xyz" if n not in by_name]
    if missing:
        raise InputError(f"point cloud lacks fields {missing} (has {sorted(by_name)})")
    n = msg.width * msg.height
    if len(msg.data) != msg.row_step * msg.height or msg.row_step < msg.point_step * msg.width:
        raise InputError(
            f"point cloud data has {len(msg.data)} bytes, expected height*row_step = "
            f"{msg.height}*{msg.row_step} with row_step >= point_step*width"
        )
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.row_step)
    raw = raw[:, : msg.point_step * msg.width].reshape(n, msg.point_step)
    out = np.empty((n, 3), dtype=np.float64)
    endian = ">" if msg.is_bigendian else "<"
    for k, name in enumerate("xyz"):
        f = by_name[name]
        if f.datatype not in _DTYPES:
            raise InputError(
                f"point cloud field '{name}' has datatype {f.datatype}; need FLOAT32/FLOAT64"
            )
        dt = np.dtype(endian + _DTYPES[f.datatype])
        if f.offset + dt.itemsize > msg.point_step:
            raise InputError(f"point cloud field '{name}' offset {f.offset} exceeds point_step")
        out[:, k] = raw[:, f.offset : f.offset + dt.itemsize].copy().view(dt).ravel()
    return out[np.all(np.isfinite(out), axis=1)]
