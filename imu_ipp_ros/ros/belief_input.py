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
  :class:`~imu_ipp_ros.core.estimation.shadow_bias.ShadowBiasFilter`: an ESKF on ``/imu`` whose
  only updates are the odometry positions (an INS aided by position fixes observes both biases once
  the IMU is excited).

The odometry's blocks (pose, velocity rotated into W, extrinsic prior) are placed by
:func:`~imu_ipp_ros.core.estimation.odometry_belief.odometry_blocks`, with the conventions of
:mod:`.msgs.odometry`. Everything here is plain numpy on the converted messages: no node, no ROS
types.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..core.checks import Array, check_covariance
from ..core.errors import ConfigError, CovarianceError
from ..core.estimation.odometry_belief import BeliefPrior, odometry_blocks
from ..core.estimation.shadow_bias import ShadowBiasFilter
from ..core.estimation.state import ACCEL_BIAS, BIAS, GYRO_BIAS, STATE_DIM
from .msgs import OdometryEstimate, message_covariance

__all__ = [
    "BeliefTracker",
    "assemble_openvins",
    "assemble_rovio",
    "full_covariance",
]


def full_covariance(P: ArrayLike) -> Array:
    """The ``imu_ipp`` profile: a checked (21, 21) covariance (finite, symmetric, PSD).

    Raises:
        InputError, NonFiniteError, CovarianceError: as :func:`.msgs.message_covariance`.
    """
    return _positive_definite(message_covariance("estimator covariance", P, STATE_DIM))


def _positive_definite(P: Array) -> Array:
    try:
        return check_covariance("assembled 21x21 covariance", P, STATE_DIM)
    except CovarianceError as err:
        raise CovarianceError(
            f"{err}: a published block is singular; raise prior.variance_floor"
        ) from None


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
    P = odometry_blocks(odom, prior)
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
    P = odometry_blocks(odom, prior)
    if P_bias is None:
        P[ACCEL_BIAS, ACCEL_BIAS] = np.eye(3) * prior.accel_bias_std**2
        P[GYRO_BIAS, GYRO_BIAS] = np.eye(3) * prior.gyro_bias_std**2
    else:
        P[BIAS, BIAS] = message_covariance("shadow filter bias covariance", P_bias, 6)
    P += np.eye(STATE_DIM) * prior.variance_floor
    return _positive_definite(P)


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
