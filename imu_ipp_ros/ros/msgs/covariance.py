"""Covariances on the wire: the fixed-size fields of Imu/Odometry/Pose, and the full error-state
covariance as ``std_msgs/Float64MultiArray``.

Full covariance layout: row-major, ``layout.dim = [rows (size n, stride n*n), cols (size n,
stride n)]``, ``n = 21`` for the error state ``δr, δv, δθ, δb_f, δb_w, δc, δz``.
"""

from __future__ import annotations

import array

import numpy as np
from numpy.typing import ArrayLike
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ...core.checks import Array, check_covariance
from ...core.errors import InputError

__all__ = [
    "covariance_field",
    "covariance_from_field",
    "covariance_from_msg",
    "covariance_to_msg",
    "message_covariance",
]

# Relative asymmetry / negative eigenvalue of a published covariance tolerated as rounding.
_COV_RTOL = 1e-6


def message_covariance(name: str, P: ArrayLike, n: int) -> Array:
    """A published covariance: semi-definite, with float32-grade rounding tolerated."""
    return check_covariance(name, P, n, definite=False, rtol=_COV_RTOL)


def covariance_field(name: str, P: ArrayLike | None, n: int) -> Array:
    """Covariance for a message field, flattened; ``None`` -> zeros (ROS: "unknown")."""
    if P is None:
        return np.zeros(n * n)
    return message_covariance(name, P, n).ravel()


def covariance_from_field(name: str, field: ArrayLike, n: int) -> Array:
    """A message's flat ``n * n`` covariance field -> checked covariance ``(n, n)``."""
    return message_covariance(name, np.reshape(field, (n, n)), n)


def covariance_to_msg(P: ArrayLike, n: int = 21) -> Float64MultiArray:
    """Covariance ``(n, n)`` -> std_msgs/Float64MultiArray, row-major, dims ``rows``, ``cols``."""
    P = message_covariance("covariance", P, n)
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label="rows", size=n, stride=n * n),
        MultiArrayDimension(label="cols", size=n, stride=n),
    ]
    msg.layout.data_offset = 0
    msg.data = array.array("d", P.ravel().tobytes())
    return msg


def covariance_from_msg(msg: Float64MultiArray, n: int = 21) -> Array:
    """std_msgs/Float64MultiArray (layout of :func:`covariance_to_msg`) -> covariance ``(n, n)``.

    Raises:
        InputError: Layout labels/sizes/strides or data length differ from an n×n row-major array.
        NonFiniteError, CovarianceError: NaN, asymmetric or indefinite matrix.
    """
    dims = [(d.label, d.size, d.stride) for d in msg.layout.dim]
    if dims != [("rows", n, n * n), ("cols", n, n)]:
        raise InputError(
            f"covariance layout.dim {dims} is not [('rows', {n}, {n * n}), ('cols', {n}, {n})]"
        )
    data = np.asarray(msg.data, dtype=np.float64)
    off = msg.layout.data_offset
    if data.size != off + n * n:
        raise InputError(f"covariance has {data.size} values after offset {off}, expected {n * n}")
    return message_covariance("covariance", data[off:].reshape(n, n), n)
