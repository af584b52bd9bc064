"""State estimation: the IMU model, the error-state Kalman filter and the planner's covariance forecast.

Here live the error-state layout (``state``), the IMU noise model, simulation and strapdown
integration (``imu``), the exteroceptive sensor models with their Jacobians (``sensors``,
``pose_sensor``), the ESKF (``eskf``) with its prediction model (``transition``) and static
initialisation (``static_init``), the accelerometer/gyroscope stream pairing (``imu_sync``), the
start belief assembled from another estimator's odometry (``odometry_belief``) with a bias-only
shadow filter (``shadow_bias``), and the batched covariance forecast along planned trajectories
(``forecast``; compiled in ``forecast_kernel``, prediction, and ``forecast_update``, measurement
rows and update; launched by ``forecast_threads``). It may import NumPy, SciPy, Numba,
the foundation modules (``so3``, ``errors``, ``checks``) and ``trajectories.trajectory`` (the
trajectory type the forecast runs along); never ``planning``, ``arm``, ``experiments`` or ``ros``.
"""

from . import state
from .eskf import ESKF, EskfConfig, NominalState, UpdateResult
from .forecast import Forecaster, ForecastResult
from .imu import (
    ImuNoise,
    ImuSamples,
    integrate_imu,
    simulate_imu,
    strapdown_step,
    strapdown_translation,
)
from .imu_sync import GyroAccelSync
from .odometry_belief import BeliefPrior, OdometryLike, odometry_blocks
from .pose_sensor import PoseSensor
from .sensors import LandmarkSensor, Measurement, PinholeCamera, RangeSensor, Sensor
from .shadow_bias import PositionFix, ShadowBiasFilter
from .state import STATE_DIM
from .static_init import StaticInit, static_initialization
from .transition import (
    TransitionBlocks,
    noise_covariance,
    noise_jacobian,
    transition_blocks,
    transition_matrix,
)

__all__ = [
    "ESKF",
    "STATE_DIM",
    "BeliefPrior",
    "EskfConfig",
    "ForecastResult",
    "Forecaster",
    "GyroAccelSync",
    "ImuNoise",
    "ImuSamples",
    "LandmarkSensor",
    "Measurement",
    "NominalState",
    "OdometryLike",
    "PinholeCamera",
    "PoseSensor",
    "PositionFix",
    "RangeSensor",
    "Sensor",
    "ShadowBiasFilter",
    "StaticInit",
    "TransitionBlocks",
    "UpdateResult",
    "integrate_imu",
    "noise_covariance",
    "noise_jacobian",
    "odometry_blocks",
    "simulate_imu",
    "state",
    "static_initialization",
    "strapdown_step",
    "strapdown_translation",
    "transition_blocks",
    "transition_matrix",
]
