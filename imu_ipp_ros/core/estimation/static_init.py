"""Static initialisation: gravity alignment and the initial gyro bias from a still period."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import so3
from ..checks import Array
from ..errors import EstimationError, InputError, NonFiniteError


@dataclass(frozen=True)
class StaticInit:
    """Result of :func:`static_initialization`.

    Attributes:
        R: orientation ``R_WI`` with the measured roll and pitch and zero yaw, (3, 3).
        gyro_bias: mean gyroscope reading over the still period, (3,) [rad/s].
        roll: rotation about the IMU x axis [rad].
        pitch: rotation about the IMU y axis [rad].
        accel_mean: mean accelerometer reading, (3,) [m/s^2].
    """

    R: Array
    gyro_bias: Array
    roll: float
    pitch: float
    accel_mean: Array


def static_initialization(
    accel: ArrayLike, gyro: ArrayLike, *, gravity: float = 9.81, tol: float = 1.0
) -> StaticInit:
    """Gravity alignment and initial gyro bias from a still period.

    At rest the accelerometer measures ``Rᵀ (0, 0, g)`` (eq. 3 with ``a = 0``), which fixes roll
    ``atan2(f_y, f_z)`` and pitch ``atan2(-f_x, √(f_y² + f_z²))``; yaw is unobservable and set to
    zero, ``R = R_y(pitch) R_x(roll)``. The gyro bias is the mean gyro reading (eq. 4 with ω = 0).
    The accelerometer bias is confounded with tilt and left to the filter.

    Args:
        accel: accelerometer readings, (N, 3) [m/s^2].
        gyro: gyroscope readings, (N, 3) [rad/s].
        gravity: gravity magnitude [m/s^2].
        tol: allowed difference between ``|mean accel|`` and ``gravity`` [m/s^2].

    Raises:
        NonFiniteError: for a NaN or inf sample.
        InputError: for mismatched shapes or fewer than 2 samples.
        EstimationError: when the mean specific force is not close to gravity (not still, or not
            in m/s^2).
    """
    f = np.asarray(accel, dtype=np.float64)
    w = np.asarray(gyro, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != 3 or f.shape != w.shape or f.shape[0] < 2:
        raise InputError(
            f"accel and gyro must both have shape (N >= 2, 3), got {f.shape} and {w.shape}"
        )
    for name, arr in (("accel", f), ("gyro", w)):
        if not np.all(np.isfinite(arr)):
            k = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
            raise NonFiniteError(f"{name} sample {k} is {arr[k].tolist()} (expected finite)")
    mean = f.mean(axis=0)
    norm = float(np.linalg.norm(mean))
    if abs(norm - gravity) > tol:
        raise EstimationError(
            f"mean specific force |f| = {norm:.4g} m/s^2 differs from gravity {gravity:g} m/s^2 by "
            f"more than {tol:g}: the IMU was not still (or accel is not in m/s^2)"
        )
    roll = float(np.arctan2(mean[1], mean[2]))
    pitch = float(np.arctan2(-mean[0], np.hypot(mean[1], mean[2])))
    R = so3.matrix_from_rpy([roll, pitch, 0.0])
    return StaticInit(R, w.mean(axis=0), roll, pitch, mean)
