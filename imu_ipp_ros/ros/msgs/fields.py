"""The fields every message family shares: frame ids, 3-vectors, quaternions and poses.

Orientation is ``R = R_WI`` (child frame -> parent frame); quaternions are ``(x, y, z, w)``. Frame
ids compare without a leading slash (bags hold both ``/imu`` and ``imu``).
"""

from __future__ import annotations

from collections.abc import Collection

import numpy as np
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from numpy.typing import ArrayLike

from ...core import so3
from ...core.checks import Array, check_array
from ...core.errors import InputError

__all__ = ["check_frame", "pose_msg", "rotation_from_msg", "vector3_msg", "vector_from_msg"]


def check_frame(name: str, frame_id: str, expected: Collection[str] | None) -> str:
    """Check ``frame_id`` against the allowed frames (leading slashes ignored).

    Args:
        name: What the frame belongs to, for the message (e.g. ``"imu header.frame_id"``).
        frame_id: The frame id received.
        expected: Allowed frame ids; ``None`` accepts any.

    Returns:
        The frame id without a leading slash.

    Raises:
        InputError: The frame is not one of ``expected``.
    """
    frame = frame_id.lstrip("/")
    if expected is not None and frame not in {e.lstrip("/") for e in expected}:
        raise InputError(
            f"{name} '{frame_id}' is an unknown frame (expected one of {sorted(expected)})"
        )
    return frame


def vector_from_msg(v: Vector3 | Point) -> Array:
    """``geometry_msgs/Vector3`` or ``Point`` -> (3,) float64 (not yet checked for NaN)."""
    return np.array([v.x, v.y, v.z], dtype=np.float64)


def vector3_msg(v: Array) -> Vector3:
    """(3,) array -> ``geometry_msgs/Vector3``."""
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def rotation_from_msg(name: str, q: Quaternion) -> Array:
    """``geometry_msgs/Quaternion`` -> rotation matrix (3, 3).

    Raises:
        InputError: NaN or a norm far from 1, prefixed with ``name``.
    """
    try:
        return so3.matrix_from_quaternion([q.x, q.y, q.z, q.w])
    except InputError as err:
        raise InputError(f"{name}: {err}") from err


def _quaternion_msg(R: ArrayLike) -> Quaternion:
    x, y, z, w = so3.quaternion_from_matrix(so3.check_rotation(R))
    return Quaternion(x=float(x), y=float(y), z=float(z), w=float(w))


def pose_msg(p: ArrayLike, R: ArrayLike) -> Pose:
    """Position [m] (3,) and rotation (3, 3) -> ``geometry_msgs/Pose``."""
    p = check_array("position", p, (3,))
    return Pose(
        position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])), orientation=_quaternion_msg(R)
    )
