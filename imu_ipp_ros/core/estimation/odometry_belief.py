"""The part of a 21×21 error-state covariance that an estimator's odometry gives, and the prior
for the blocks it does not.

An odometry estimate (ROS: nav_msgs/Odometry) carries the pose covariance of ``(δr, δθ)`` and the
twist covariance of the body-frame velocity. Here the pose blocks are placed where the error state
has them (including their cross term), the body-frame velocity covariance is rotated into W
(``Σ_v,W = R Σ_v,I Rᵀ``; the prior's velocity std when it is all zero, ROS for "unknown"), and the
extrinsic blocks get the prior. The attitude block is the right (body-frame) perturbation
``R = R̂ Exp(δθ)``, the same as the error state's ``δθ``. The bias blocks are left to the caller:
they come from a bias message, a prior, or :class:`~.shadow_bias.ShadowBiasFilter`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ..checks import Array
from ..config import check_fields, param_field
from .state import (
    ATTITUDE,
    EXTRINSIC_POSITION,
    EXTRINSIC_ROTATION,
    POSITION,
    STATE_DIM,
    VELOCITY,
)

__all__ = ["BeliefPrior", "OdometryLike", "odometry_blocks"]


class OdometryLike(Protocol):
    """An odometry estimate as arrays (``ros.msgs.OdometryEstimate`` is one).

    Attributes:
        t: Stamp [s].
        p: Position in W [m], (3,).
        R: Orientation ``R_WI``, (3, 3).
        v: Linear velocity in the IMU frame [m/s], (3,).
        P_pose: Covariance of (δr, δθ), (6, 6).
        P_twist: Covariance of (v, ω) in the IMU frame, (6, 6).
    """

    @property
    def t(self) -> float: ...
    @property
    def p(self) -> Array: ...
    @property
    def R(self) -> Array: ...
    @property
    def v(self) -> Array: ...
    @property
    def P_pose(self) -> Array: ...
    @property
    def P_twist(self) -> Array: ...


def _std(default: float, description: str) -> Any:
    return param_field(default, description, low=1e-9, high=10.0)


@dataclass(frozen=True)
class BeliefPrior:
    """Standard deviations for the blocks an estimator does not publish (each field's
    description and range: its ``param_field``)."""

    velocity_std: float = _std(0.01, "Velocity std when the twist covariance is unknown [m/s]")
    accel_bias_std: float = _std(0.1, "Accelerometer bias prior std (openvins prior) [m/s^2]")
    gyro_bias_std: float = _std(0.01, "Gyroscope bias prior std (openvins prior) [rad/s]")
    extrinsic_position_std: float = _std(1e-3, "Extrinsic lever arm std [m]")
    extrinsic_rotation_std: float = _std(1e-3, "Extrinsic rotation std [rad]")
    variance_floor: float = param_field(
        1e-12,
        "Added to the assembled covariance's diagonal, so that blocks published as exactly zero "
        "keep the matrix positive definite [unit^2]",
        low=0.0,
        high=1.0,
    )

    def __post_init__(self) -> None:
        check_fields(self, "prior")


def odometry_blocks(odom: OdometryLike, prior: BeliefPrior) -> Array:
    """The (21, 21) covariance of the odometry's blocks and the extrinsic prior (module doc).

    The bias blocks and the floor are zero: the caller fills them.
    """
    P = np.zeros((STATE_DIM, STATE_DIM))
    pose = odom.P_pose
    P[POSITION, POSITION], P[POSITION, ATTITUDE], P[ATTITUDE, POSITION], P[ATTITUDE, ATTITUDE] = (
        pose[:3, :3],
        pose[:3, 3:],
        pose[3:, :3],
        pose[3:, 3:],
    )
    lin = odom.P_twist[:3, :3]
    if not np.any(lin):
        P[VELOCITY, VELOCITY] = np.eye(3) * prior.velocity_std**2
    else:
        P[VELOCITY, VELOCITY] = odom.R @ lin @ odom.R.T
    P[EXTRINSIC_POSITION, EXTRINSIC_POSITION] = np.eye(3) * prior.extrinsic_position_std**2
    P[EXTRINSIC_ROTATION, EXTRINSIC_ROTATION] = np.eye(3) * prior.extrinsic_rotation_std**2
    return P
