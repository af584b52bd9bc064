"""The default simulation scenario of the planner, from ``config/scenario.yaml``.

The file holds the landmark map, the range sensor, the IMU noise, the extrinsics, the sampled pose
bounds, the start pose and the prior belief; it loads (:func:`load_scenario`, through the one
loader of :mod:`imu_ipp_ros.core.config`) into the frozen, validated :class:`Scenario`. An unknown
key is a :class:`ConfigError` naming it and the valid ones. The planner's own parameters are
:mod:`.settings`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from .. import so3
from ..checks import Array, check_array
from ..config import check_fields, config_path, load_config, param_field
from ..errors import ConfigError, ImuIppError, InputError
from ..estimation.forecast import Forecaster
from ..estimation.imu import ImuNoise
from ..estimation.sensors import RangeSensor
from ..trajectories.trajectory import KinematicState
from .belief import BeliefEdgeModel, NodeData
from .sampling import PoseBounds
from .settings import PlannerSettings, make_edge_model
from .validity import EdgeValidator

Vector3 = tuple[float, float, float]


def _read_only(name: str, value: ArrayLike) -> Array:
    """``value`` as a read-only finite float64 array (NaN or inf is a ConfigError naming it)."""
    try:
        arr = check_array(name, value)
    except InputError as err:
        raise ConfigError(str(err)) from err
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class PriorBelief:
    """Standard deviations of the start belief per error-state block (a diagonal covariance)."""

    position: float = param_field(0.01, "Position std [m]", low=0.0, low_open=True)
    velocity: float = param_field(0.01, "Velocity std [m/s]", low=0.0, low_open=True)
    attitude: float = param_field(0.02, "Attitude std [rad]", low=0.0, low_open=True)
    accel_bias: float = param_field(0.1, "Accelerometer bias std [m/s^2]", low=0.0, low_open=True)
    gyro_bias: float = param_field(0.01, "Gyroscope bias std [rad/s]", low=0.0, low_open=True)
    extrinsic_position: float = param_field(
        1e-3, "Extrinsic lever arm std [m]", low=0.0, low_open=True
    )
    extrinsic_rotation: float = param_field(
        1e-3, "Extrinsic rotation std [rad]", low=0.0, low_open=True
    )

    def __post_init__(self) -> None:
        check_fields(self, "prior")

    def covariance(self) -> Array:
        """The diagonal (21, 21) covariance in the order ``δr, δv, δθ, δb_f, δb_w, δc, δz``."""
        stds = np.repeat(
            [
                self.position,
                self.velocity,
                self.attitude,
                self.accel_bias,
                self.gyro_bias,
                self.extrinsic_position,
                self.extrinsic_rotation,
            ],
            3,
        )
        return np.diag(stds**2)


@dataclass(frozen=True)
class Scenario:
    """The default simulation scenario (``config/scenario.yaml``); see that file for the reasons.

    Attributes:
        landmarks: range-beacon positions in W, (L, 3) [m].
        range_noise_std: range noise [m]; max_range: range limit [m].
        imu: IMU noise.
        extrinsics_position: range sensor origin in I, (3,) [m]; extrinsics_rotation: its rotation, (3, 3).
        bounds: the sampled pose region.
        start_position: start position (3,) [m]; start_rotation: start orientation ``R_WI`` (3, 3).
        prior: start belief standard deviations.
    """

    landmarks: Array
    range_noise_std: float
    max_range: float
    imu: ImuNoise
    extrinsics_position: Array
    extrinsics_rotation: Array
    bounds: PoseBounds
    start_position: Array
    start_rotation: Array
    prior: PriorBelief = field(default_factory=PriorBelief)

    def sensors(self) -> list[RangeSensor]:
        """The exteroceptive sensors: one range sensor over the landmark map."""
        return [
            RangeSensor(self.landmarks, noise_std=self.range_noise_std, max_range=self.max_range)
        ]

    @property
    def extrinsics(self) -> tuple[Array, Array]:
        """``(c, R_IS)`` for the forecast."""
        return self.extrinsics_position, self.extrinsics_rotation

    def start_node(self, q: Array | None = None) -> NodeData:
        """The start node: at rest at the start pose, with the prior covariance."""
        return NodeData(
            KinematicState.at_rest(self.start_position, self.start_rotation),
            self.prior.covariance(),
            q,
        )


@dataclass(frozen=True)
class _Landmarks:
    positions: tuple[Vector3, ...] = ()

    def __post_init__(self) -> None:
        if not self.positions:
            raise ConfigError("landmarks.positions must list at least one [x, y, z], got none")


@dataclass(frozen=True)
class _RangeSensor:
    noise_std: float = 0.02
    max_range: float = 3.0


@dataclass(frozen=True)
class _Extrinsics:
    c: Vector3 = (0.0, 0.0, 0.0)
    rpy: Vector3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class _Bounds:
    lower: Vector3
    upper: Vector3
    reference_rpy: Vector3 = (0.0, 0.0, 0.0)
    max_angle: float = math.pi


@dataclass(frozen=True)
class _Start:
    p: Vector3
    rpy: Vector3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class _ScenarioFile:
    """The sections of ``config/scenario.yaml`` as written (rotations as roll-pitch-yaw)."""

    landmarks: _Landmarks
    bounds: _Bounds
    start: _Start
    range_sensor: _RangeSensor = field(default_factory=_RangeSensor)
    imu: ImuNoise = field(default_factory=ImuNoise)
    extrinsics: _Extrinsics = field(default_factory=_Extrinsics)
    prior: PriorBelief = field(default_factory=PriorBelief)


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Load ``config/scenario.yaml`` (or ``path``) into a validated :class:`Scenario`.

    Raises:
        ConfigError: for a missing file, an unknown or missing key, or a value out of range.
    """
    file = config_path("scenario.yaml") if path is None else Path(path)
    f = load_config(_ScenarioFile, file)
    try:
        scenario = Scenario(
            landmarks=_read_only("landmarks.positions", f.landmarks.positions),
            range_noise_std=f.range_sensor.noise_std,
            max_range=f.range_sensor.max_range,
            imu=f.imu,
            extrinsics_position=_read_only("extrinsics.c", f.extrinsics.c),
            extrinsics_rotation=so3.matrix_from_rpy(f.extrinsics.rpy),
            bounds=PoseBounds(
                _read_only("bounds.lower", f.bounds.lower),
                _read_only("bounds.upper", f.bounds.upper),
                so3.matrix_from_rpy(f.bounds.reference_rpy),
                f.bounds.max_angle,
            ),
            start_position=_read_only("start.p", f.start.p),
            start_rotation=so3.matrix_from_rpy(f.start.rpy),
            prior=f.prior,
        )
        scenario.sensors()
    except ImuIppError as err:
        raise ConfigError(f"{file}: {err}") from err
    return scenario


def build_edge_model(
    scenario: Scenario, settings: PlannerSettings, validator: EdgeValidator | None = None
) -> BeliefEdgeModel:
    """The planner's edge model on the scenario's IMU noise, range sensor and extrinsics."""
    forecaster = Forecaster(scenario.imu, scenario.sensors(), threads=settings.forecast_threads)
    return make_edge_model(settings, forecaster, scenario.extrinsics, validator)
