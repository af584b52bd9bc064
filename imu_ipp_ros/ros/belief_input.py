"""The planner's start belief, a 21×21 covariance, from what each estimator publishes.

Three estimator profiles (``planner_node`` parameter ``estimator_profile``):

* ``imu_ipp``: the package's own estimator publishes the full covariance on
  ``/estimator/covariance`` (std_msgs/Float64MultiArray, 21×21, row-major); it is used as it is.
* ``rovio``: odometry (pose covariance of ``δr, δθ``, twist covariance of the body velocity) plus
  the biases message (ROVIO's convention: the covariance fields are the bias covariances). The blocks
  are placed on the diagonal of the error state; the extrinsics, which ROVIO does not publish on
  these topics, get the configured prior. Cross-covariances between blocks are not published and
  are taken as zero.
* ``openvins``: odometry only. The bias block comes from a configured prior, or from a
  :class:`ShadowBiasFilter`: an ESKF on ``/imu`` whose only updates are the odometry positions
  (an INS aided by position fixes observes both biases once the IMU is excited).

Conventions (as :mod:`.conversions`): the pose covariance's attitude block is the right (body-frame)
perturbation ``R = R̂ Exp(δθ)``, the same as the error state's ``δθ``; the twist's linear velocity is
in the child (IMU) frame, so its covariance is rotated into W: ``Σ_v,W = R Σ_v,I Rᵀ``.

Everything here is plain numpy on the converted messages: no node, no ROS types.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.checks import Array
from ..core.errors import ConfigError, CovarianceError, InputError
from ..core.estimation.eskf import ESKF, NominalState
from ..core.estimation.imu import ImuNoise
from ..core.estimation.sensors import Measurement
from ..core.estimation.state import (
    ACCEL_BIAS,
    ATTITUDE,
    BIAS,
    EXTRINSIC_POSITION,
    EXTRINSIC_ROTATION,
    GYRO_BIAS,
    POSITION,
    STATE_DIM,
    VELOCITY,
)
from .conversions import OdometryEstimate, message_covariance

__all__ = [
    "BeliefPrior",
    "BeliefTracker",
    "PositionFix",
    "ShadowBiasFilter",
    "assemble_openvins",
    "assemble_rovio",
    "full_covariance",
]


@dataclass(frozen=True)
class BeliefPrior:
    """Standard deviations for the blocks an estimator does not publish.

    Attributes:
        velocity_std: Used when the odometry's twist covariance is all zero ("unknown") [m/s].
        accel_bias_std: Accelerometer bias prior (openvins without the shadow filter) [m/s^2].
        gyro_bias_std: Gyroscope bias prior (openvins without the shadow filter) [rad/s].
        extrinsic_position_std: Extrinsic lever arm ``δc`` [m].
        extrinsic_rotation_std: Extrinsic rotation ``δz`` [rad].
        variance_floor: Added to every diagonal entry, so that blocks published as exactly zero
            keep the matrix positive definite [unit^2].
    """

    velocity_std: float = 0.01
    accel_bias_std: float = 0.1
    gyro_bias_std: float = 0.01
    extrinsic_position_std: float = 1e-3
    extrinsic_rotation_std: float = 1e-3
    variance_floor: float = 1e-12

    def __post_init__(self) -> None:
        for name in (
            "velocity_std",
            "accel_bias_std",
            "gyro_bias_std",
            "extrinsic_position_std",
            "extrinsic_rotation_std",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"prior.{name} must be a finite std > 0, got {value!r}")
        if not (np.isfinite(self.variance_floor) and self.variance_floor >= 0):
            raise ConfigError(f"prior.variance_floor must be >= 0, got {self.variance_floor!r}")


def full_covariance(P: ArrayLike) -> Array:
    """The ``imu_ipp`` profile: a checked (21, 21) covariance (finite, symmetric, PSD).

    Raises:
        InputError, NonFiniteError, CovarianceError: as ``conversions.message_covariance``.
    """
    return _positive_definite(message_covariance("estimator covariance", P, STATE_DIM))


def _positive_definite(P: Array) -> Array:
    try:
        np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        lam = float(np.linalg.eigvalsh(P)[0])
        raise CovarianceError(
            f"assembled 21x21 covariance is not positive definite (smallest eigenvalue {lam:.3g}): "
            "a published block is singular; raise prior.variance_floor"
        ) from None
    return P


def _odometry_blocks(odom: OdometryEstimate, prior: BeliefPrior) -> Array:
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


def assemble_rovio(
    odom: OdometryEstimate, P_bf: ArrayLike, P_bw: ArrayLike, prior: BeliefPrior
) -> Array:
    """The ``rovio`` profile: odometry and bias covariances as a block covariance (module doc).

    Args:
        odom: The converted odometry (pose covariance ``δr, δθ``; twist in the IMU frame).
        P_bf: Accelerometer bias covariance, (3, 3) [(m/s^2)^2].
        P_bw: Gyroscope bias covariance, (3, 3) [(rad/s)^2].
        prior: Stds of the unpublished blocks.

    Raises:
        CovarianceError: the assembled matrix is not positive definite.
    """
    P = _odometry_blocks(odom, prior)
    P[ACCEL_BIAS, ACCEL_BIAS] = message_covariance("accelerometer bias covariance", P_bf, 3)
    P[GYRO_BIAS, GYRO_BIAS] = message_covariance("gyroscope bias covariance", P_bw, 3)
    P += np.eye(STATE_DIM) * prior.variance_floor
    return _positive_definite(P)


def assemble_openvins(
    odom: OdometryEstimate, prior: BeliefPrior, P_bias: ArrayLike | None = None
) -> Array:
    """The ``openvins`` profile: odometry plus a bias block from the prior or a shadow filter.

    Args:
        odom: The converted odometry.
        prior: Stds of the unpublished blocks (the bias prior when ``P_bias`` is ``None``).
        P_bias: Bias covariance ``(δb_f, δb_w)``, (6, 6), e.g. :attr:`ShadowBiasFilter.P_bias`.

    Raises:
        CovarianceError: the assembled matrix is not positive definite.
    """
    P = _odometry_blocks(odom, prior)
    if P_bias is None:
        P[ACCEL_BIAS, ACCEL_BIAS] = np.eye(3) * prior.accel_bias_std**2
        P[GYRO_BIAS, GYRO_BIAS] = np.eye(3) * prior.gyro_bias_std**2
    else:
        P[BIAS, BIAS] = message_covariance("shadow filter bias covariance", P_bias, 6)
    P += np.eye(STATE_DIM) * prior.variance_floor
    return _positive_definite(P)


@dataclass(frozen=True)
class PositionFix:
    """A position measurement of the IMU origin in W: ``z = r`` (a :class:`~core.estimation.sensors.Sensor`).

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
    """An ESKF on the raw IMU with the estimator's odometry positions as updates (openvins).

    OpenVINS publishes no bias covariance; this filter follows the same IMU and pins position to the
    odometry, so its bias covariance evolves with the excitation the arm gives, the quantity the
    planner needs. It is initialised at the first odometry message (position, velocity, attitude from
    the odometry; biases zero with the prior's stds).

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

    def add_odometry(self, odom: OdometryEstimate) -> None:
        """Start the filter at the first odometry, then update with each odometry position."""
        if self.filter is None:
            P = _odometry_blocks(odom, self.prior)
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


class BeliefTracker:
    """Keeps the latest good start belief ``(stamp [s], P (21, 21))`` for an estimator profile.

    Feed it the converted messages; each ``on_*`` raises an :class:`~core.errors.ImuIppError`
    for bad input and then leaves the last good belief untouched.

    Args:
        profile: ``imu_ipp``, ``rovio`` or ``openvins`` (module docstring).
        prior: Stds of the unpublished blocks.
        shadow: The openvins shadow filter, or ``None`` to use the bias prior.
    """

    def __init__(self, profile: str, prior: BeliefPrior, shadow: ShadowBiasFilter | None) -> None:
        if profile not in ("imu_ipp", "rovio", "openvins"):
            raise ConfigError(f"estimator_profile {profile!r} is not imu_ipp, rovio or openvins")
        self.profile, self.prior, self.shadow = profile, prior, shadow
        self.belief: tuple[float, Array] | None = None
        self._odom: OdometryEstimate | None = None
        self._biases: tuple[Array, Array] | None = None

    def on_odometry(self, odom: OdometryEstimate) -> None:
        """An odometry message (every profile needs it: its stamp dates the belief)."""
        self._odom = odom
        if self.profile == "openvins":
            if self.shadow is not None:
                self.shadow.add_odometry(odom)
            P_bias = None if self.shadow is None else self.shadow.P_bias
            self.belief = (odom.t, assemble_openvins(odom, self.prior, P_bias))
        elif self.profile == "rovio" and self._biases is not None:
            self.belief = (odom.t, assemble_rovio(odom, *self._biases, self.prior))

    def on_biases(self, P_bf: ArrayLike, P_bw: ArrayLike) -> None:
        """The bias covariances of a ROVIO-convention bias message."""
        self._biases = (np.asarray(P_bf), np.asarray(P_bw))

    def on_covariance(self, P: ArrayLike) -> None:
        """A full 21×21 covariance (profile imu_ipp; dated by the latest odometry)."""
        if self.profile != "imu_ipp":
            return
        checked = full_covariance(P)
        if self._odom is not None:
            self.belief = (self._odom.t, checked)

    def on_imu(self, t: float, accel: ArrayLike, gyro: ArrayLike) -> None:
        """A raw IMU sample for the shadow filter (openvins)."""
        if self.shadow is not None:
            self.shadow.add_imu(t, accel, gyro)
