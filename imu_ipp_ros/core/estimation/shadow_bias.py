"""A shadow ESKF that learns the IMU bias covariance from the raw IMU and odometry positions.

OpenVINS publishes no bias covariance; :class:`ShadowBiasFilter` follows the same IMU and pins
position to the estimator's odometry (an INS aided by position fixes observes both biases once the
IMU is excited), so its bias covariance evolves with the excitation the arm gives: the quantity the
planner needs. :class:`PositionFix` is the :class:`~.sensors.Sensor` of those updates.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import Array
from ..errors import ConfigError, InputError
from .eskf import ESKF, NominalState
from .imu import ImuNoise
from .odometry_belief import BeliefPrior, OdometryLike, odometry_blocks
from .sensors import Measurement
from .state import ACCEL_BIAS, BIAS, GYRO_BIAS, STATE_DIM

__all__ = ["PositionFix", "ShadowBiasFilter"]


@dataclass(frozen=True)
class PositionFix:
    """A position measurement of the IMU origin in W: ``z = r`` (a :class:`~.sensors.Sensor`).

    Used by :class:`ShadowBiasFilter` to turn odometry positions into updates; the three rows are
    the three axes (ids 0, 1, 2).

    Attributes:
        noise_std: Per-axis measurement noise [m], (3,).
    """

    noise_std: Array
    dim: int = field(default=1, init=False)
    state_columns: tuple[int, ...] = field(default=(0, 1, 2), init=False)

    @property
    def ids(self) -> NDArray[np.int64]:
        return np.arange(3, dtype=np.int64)

    @property
    def noise_var(self) -> Array:
        return np.asarray(self.noise_std, dtype=np.float64) ** 2

    def model(self, r: Array, R: Array, c: Array, R_IS: Array) -> tuple[Array, Array, Array]:
        """``z (B, 3, 1)`` = r, ``H (B, 3, 1, 21)`` = [I 0 ...], all visible."""
        r = np.asarray(r, dtype=np.float64).reshape(-1, 3)
        H = np.zeros((r.shape[0], 3, 1, STATE_DIM))
        H[:, [0, 1, 2], 0, [0, 1, 2]] = 1.0
        return r[:, :, None], H, np.ones((r.shape[0], 3), dtype=bool)

    def linearize(self, r: Array, R: Array, c: Array, R_IS: Array) -> tuple[Array, Array, Array]:
        _, H, visible = self.model(r, R, c, R_IS)
        return H[:, :, 0, :], self.noise_var, visible

    def measure(
        self, r: Array, R: Array, c: Array, R_IS: Array, rng: np.random.Generator
    ) -> Measurement:
        z = np.asarray(r, dtype=np.float64) + rng.standard_normal(3) * self.noise_var**0.5
        return Measurement(self.ids, z[:, None])

    def select(self, ids: NDArray[np.int64]) -> NDArray[np.int64]:
        ids = np.asarray(ids, dtype=np.int64)
        if np.any((ids < 0) | (ids > 2)):
            raise InputError(f"position fix ids must be 0, 1, 2, got {ids.tolist()}")
        return ids


class ShadowBiasFilter:
    """An ESKF on the raw IMU with the estimator's odometry positions as updates (module doc).

    It is initialised at the first odometry (position, velocity, attitude and their covariance from
    the odometry, :func:`~.odometry_belief.odometry_blocks`; biases zero with the prior's stds).

    Args:
        noise: IMU noise (the estimator's).
        prior: Initial stds.
        position_std: Floor of the position update noise [m] (the odometry's own position variance
            is used when larger).
    """

    def __init__(self, noise: ImuNoise, prior: BeliefPrior, position_std: float = 0.005) -> None:
        if not (np.isfinite(position_std) and position_std > 0):
            raise ConfigError(f"shadow_position_std must be > 0 [m], got {position_std!r}")
        self.noise = noise
        self.prior = prior
        self.position_std = float(position_std)
        self.filter: ESKF | None = None
        self._pending: list[tuple[float, Array, Array]] = []

    @property
    def P_bias(self) -> Array | None:
        """The bias covariance ``(δb_f, δb_w)``, (6, 6), or ``None`` before initialisation."""
        return None if self.filter is None else self.filter.P[BIAS, BIAS]

    def add_imu(self, t: float, accel: ArrayLike, gyro: ArrayLike) -> None:
        """Predict to ``t`` [s] with one IMU reading (buffered until the filter starts)."""
        sample = (float(t), np.asarray(accel, dtype=np.float64), np.asarray(gyro, dtype=np.float64))
        if self.filter is None:
            self._pending = [*self._pending[-50:], sample]
            return
        if sample[0] > self.filter.t:
            self.filter.predict_to(*sample)

    def add_odometry(self, odom: OdometryLike) -> None:
        """Start the filter at the first odometry, then update with each odometry position."""
        if self.filter is None:
            P = odometry_blocks(odom, self.prior)
            P[ACCEL_BIAS, ACCEL_BIAS] = np.eye(3) * self.prior.accel_bias_std**2
            P[GYRO_BIAS, GYRO_BIAS] = np.eye(3) * self.prior.gyro_bias_std**2
            P += np.eye(STATE_DIM) * max(self.prior.variance_floor, 1e-12)
            state = NominalState(odom.p, odom.R @ odom.v, odom.R)
            later = [s for s in self._pending if s[0] > odom.t]
            self.filter = ESKF(state, P, self.noise, t0=odom.t)
            self._pending = []
            for sample in later:
                self.filter.predict_to(*sample)
            return
        var = np.maximum(np.diag(odom.P_pose)[:3], self.position_std**2)
        sensor = PositionFix(np.sqrt(var))
        self.filter.update(sensor, Measurement(np.arange(3), odom.p[:, None]))
