"""What the message tests share: the UR joint names, random SPD matrices and rotations, the wire,
and the check for arbitrary messages."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import Any

import numpy as np
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.arm.config import JOINT_NAMES
from imu_ipp_ros.core.errors import ImuIppError

UR = list(JOINT_NAMES)


def spd(rng: np.random.Generator, n: int) -> np.ndarray:
    """A random symmetric positive definite (n, n) matrix."""
    A = rng.standard_normal((n, n))
    return A @ A.T + n * np.eye(n)


def rotation(rng: np.random.Generator) -> np.ndarray:
    """A random rotation matrix."""
    return so3.exp(rng.standard_normal(3))


def wire(msg: object) -> object:
    """Serialize and deserialize, so round trips go through the CDR encoding."""
    return deserialize_message(serialize_message(msg), type(msg))


# Arbitrary contents of the variable-length fields (names, positions, point data, layouts,
# trajectory points): what a foreign publisher can get wrong. The fixed-size fields (covariances, K,
# quaternions) are enforced by the message types themselves.
FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
SMALL = st.integers(0, 24)


def converts_or_raises_ours(convert: Callable[[Any], Any], msg: Any) -> None:
    """Call ``convert(msg)``: it returns, or raises one of the package's errors (which the nodes
    log and drop), never anything else."""
    with contextlib.suppress(ImuIppError):  # anything else fails the test
        convert(msg)
