"""A plain odometry estimate for the core tests (``ros.msgs.OdometryEstimate`` without ROS)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Odometry:
    """The fields :func:`odometry_blocks` and :class:`ShadowBiasFilter` read.

    Attributes:
        t: Stamp [s].
        p: Position in W [m], (3,).
        R: Orientation ``R_WI``, (3, 3).
        v: Velocity in the IMU frame [m/s], (3,).
        P_pose: Covariance of (δr, δθ), (6, 6).
        P_twist: Covariance of (v, ω), (6, 6).
    """

    t: float
    p: np.ndarray
    R: np.ndarray
    v: np.ndarray
    P_pose: np.ndarray
    P_twist: np.ndarray
