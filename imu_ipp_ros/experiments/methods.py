"""What each compared method runs, and the set-up every run shares (a leaf of the harness).

A method (:data:`METHOD_SPECS`) is a planner, a cost mode and a connector; :func:`planner_settings`
turns one into the :class:`~imu_ipp_ros.core.planning.settings.PlannerSettings` that the core
builds its connector, edge model and planner from. The run set-up — the prior exploration
trajectory, the filter's IMU noise, range sensor and initial covariance, the pose bounds — is the
same for every method. This module imports the core and :mod:`.config` only; :mod:`.planners`,
:mod:`.simulate` and :mod:`.runner` build on it.
"""

from __future__ import annotations

import dataclasses
import functools
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..core import so3
from ..core.checks import Array
from ..core.errors import ConfigError, ExperimentError
from ..core.estimation.imu import ImuNoise
from ..core.estimation.sensors import RangeSensor
from ..core.planning.sampling import PoseBounds
from ..core.planning.settings import ConnectorKind, PlannerSettings, make_connector
from ..core.trajectories.connectors import BoundaryConnector, ConnectorConfig
from ..core.trajectories.gp import GPConfig
from ..core.trajectories.gp_block import BlockFormGPConnector
from ..core.trajectories.trajectory import KinematicState, Trajectory
from .config import ExperimentConfig, PriorConfig

__all__ = [
    "METHOD_SPECS",
    "MethodSpec",
    "Planner",
    "filter_noise",
    "imu_step_noise_std",
    "initial_covariance",
    "method_spec",
    "planner_settings",
    "pose_bounds",
    "prior_map",
    "prior_trajectory",
    "range_sensor",
    "study_connector",
]


StudyConnectorKind = ConnectorKind | Literal["gp_block"]
"""The planner's connectors and the paper's block-form GP (:func:`study_connector`)."""


@dataclass(frozen=True)
class MethodSpec:
    """How a method chooses its motion.

    Attributes:
        planner: ``"greedy"``, ``"rrt_star"`` or ``"waypoints"`` (a fixed random waypoint sequence,
            the same for every method of the run: the GP-vs-min-snap study).
        cost_mode: the planner's cost (``"adaptive"`` trace or ``"position"`` trace); ``None`` for
            waypoints.
        connector: ``"gp"``, ``"minsnap"`` or ``"gp_block"`` (:func:`study_connector`).
    """

    planner: Literal["greedy", "rrt_star", "waypoints"]
    cost_mode: Literal["adaptive", "position"] | None
    connector: StudyConnectorKind


METHOD_SPECS = {
    "adaptive": MethodSpec("greedy", "adaptive", "gp"),
    "position_trace": MethodSpec("greedy", "position", "gp"),
    "rrt_star": MethodSpec("rrt_star", "adaptive", "gp"),
    "greedy": MethodSpec("greedy", "adaptive", "gp"),
    "gp": MethodSpec("waypoints", None, "gp"),
    "minsnap": MethodSpec("waypoints", None, "minsnap"),
    "gp_block": MethodSpec("waypoints", None, "gp_block"),
}
"""Every method name of :data:`.config.METHODS` and what it runs."""

Planner = Callable[[KinematicState, Array], Trajectory]
"""Plans the next stretch from the executed state and the filter's covariance ``P_k^+`` (21, 21):
returns a trajectory to fly."""


def method_spec(method: str) -> MethodSpec:
    """The spec of ``method``.

    Raises:
        ExperimentError: for an unknown method name (the message lists the valid ones).
    """
    if method not in METHOD_SPECS:
        raise ExperimentError(f"unknown method {method!r}; valid methods: {list(METHOD_SPECS)}")
    return METHOD_SPECS[method]


def planner_settings(config: ExperimentConfig, spec: MethodSpec) -> PlannerSettings:
    """The core planner settings of an informative method: the study's sections, the method's
    planner, connector and cost mode, and the filter's update schedule.

    Raises:
        ExperimentError: for a method that does not plan informatively (waypoints).
    """
    if spec.planner == "waypoints" or spec.cost_mode is None:
        raise ExperimentError(f"an informative planner needs a planner and a cost mode, got {spec}")
    if spec.connector == "gp_block":
        raise ExperimentError(f"an informative planner connects with 'gp' or 'minsnap', got {spec}")
    return PlannerSettings(
        planner=spec.planner,
        connector_kind=spec.connector,
        update_every=config.sensors.range_every,
        cost=dataclasses.replace(config.cost, mode=spec.cost_mode),
        rrt_star=config.rrt_star,
        greedy=config.greedy,
        connector=config.connector,
        gp=config.gp,
    )


def study_connector(kind: StudyConnectorKind, config: ExperimentConfig) -> BoundaryConnector:
    """The ``gp``, ``minsnap`` or ``gp_block`` connector with the study's sampling and limits.

    ``gp_block`` (the paper's block form, flown with its velocity jumps as acceleration pulses) is
    a study method only: the planner node's connectors (:func:`~imu_ipp_ros.core.planning.settings
    .make_connector`) never offer it, since an arm must not be asked to jump in velocity.

    Connectors are stateless apart from their cache of weight matrices, so one instance per
    configuration and thread is shared by all the runs a worker executes (per thread: the cache is
    a plain dict, and a Dask worker may run several threads).
    """
    return _connector(kind, config.connector, config.gp, threading.get_ident())


@functools.lru_cache(maxsize=16)
def _connector(
    kind: StudyConnectorKind, connector: ConnectorConfig, gp: GPConfig, thread: int
) -> BoundaryConnector:
    if kind == "gp_block":
        return BlockFormGPConnector(connector, gp)
    return make_connector(kind, connector, gp)


def prior_trajectory(cfg: PriorConfig, rate_hz: float) -> Trajectory:
    """The prior exploration: a Lissajous loop with a sinusoidal attitude wobble, in closed form.

    ``p(t) = c + A ⊙ sin(w t)``, ``v``, ``a`` its derivatives; ``R(t) = Exp(φ(t))`` with
    ``φ(t) = B ⊙ sin(w t)`` and body rate ``ω = J_r(φ) φ̇`` (Solà et al. 2018, eq. 143); ``w`` =
    2π / period per axis. Sampled at ``rate_hz`` over ``duration_s`` rounded to the grid.
    """
    n = round(cfg.duration_s * rate_hz)
    t = np.arange(n + 1) / rate_hz
    w = 2 * np.pi / np.asarray(cfg.period_s)
    amp = np.asarray(cfg.amplitude_m)
    att = np.asarray(cfg.attitude_amplitude_rad)
    s, c = np.sin(t[:, None] * w), np.cos(t[:, None] * w)
    p = np.asarray(cfg.center) + amp * s
    v = amp * w * c
    a = -amp * w**2 * s
    phi = att * s
    dphi = att * w * c
    omega = np.einsum("nij,nj->ni", so3.right_jacobian(phi), dphi)
    return Trajectory(t, p, v, a, so3.exp(phi), omega)


def filter_noise(config: ExperimentConfig) -> ImuNoise:
    """The filter's (and the forecast's) IMU noise model: the true one (a consistent filter).

    The per-sample stds refer to ``sensors.noise_rate_hz``; the filter's step at
    ``sensors.imu_rate_hz`` integrates the same density (:mod:`~imu_ipp_ros.core.estimation
    .transition`), as the simulated readings do (:func:`imu_step_noise_std`).
    """
    return ImuNoise(
        accel_noise_std=config.sensors.accel_noise_std,
        gyro_noise_std=config.sensors.gyro_noise_std,
        accel_bias_rw_std=config.truth.accel_bias_rw_std,
        gyro_bias_rw_std=config.truth.gyro_bias_rw_std,
        rate_hz=config.sensors.noise_rate_hz,
    )


def imu_step_noise_std(config: ExperimentConfig) -> tuple[float, float]:
    """The white-noise stds of one simulated reading at ``imu_rate_hz`` [m/s^2], [rad/s].

    A reading at the filter rate is the mean of the sensor's samples over its interval, so its
    std is the per-sample std times ``sqrt(imu_rate_hz / noise_rate_hz)`` (same noise density).
    """
    scale = float(np.sqrt(config.sensors.imu_rate_hz / config.sensors.noise_rate_hz))
    return config.sensors.accel_noise_std * scale, config.sensors.gyro_noise_std * scale


def prior_map(config: ExperimentConfig) -> Array:
    """The map the prior exploration built: the configured landmarks it could range to, (M, 3).

    A landmark is in the map when it was within ``sensors.max_range_m`` of the range sensor
    (``r + R c``) at one of the prior's range epochs (every ``range_every``-th IMU sample); one
    that the prior never saw could not have been mapped by it (paper: "an identical prior
    trajectory is used to explore the environment first to generate a map").

    Raises:
        ConfigError: when the prior could observe none of the landmarks.
    """
    prior = prior_trajectory(config.prior, config.sensors.imu_rate_hz)
    every = config.sensors.range_every
    lever = np.asarray(config.sensors.lever_arm_m)
    origins = prior.p[::every] + np.einsum("nij,j->ni", prior.R[::every], lever)
    positions = np.asarray(config.landmarks.positions, dtype=np.float64).reshape(-1, 3)
    nearest = np.linalg.norm(origins[:, None] - positions[None], axis=2).min(axis=0)
    seen = nearest <= config.sensors.max_range_m
    if not seen.any():
        raise ConfigError(
            f"the prior exploration observes none of the {len(positions)} landmarks: the nearest "
            f"is {nearest.min():.2f} m from it, beyond sensors.max_range_m = "
            f"{config.sensors.max_range_m} m"
        )
    return positions[seen]


def range_sensor(config: ExperimentConfig) -> RangeSensor:
    """The range sensor over the prior's map (:func:`prior_map`)."""
    return RangeSensor(
        prior_map(config),
        noise_std=config.sensors.range_noise_std,
        max_range=config.sensors.max_range_m,
    )


def initial_covariance(config: ExperimentConfig) -> Array:
    """The filter's initial covariance (21, 21): diagonal, matching how the truth is drawn."""
    pc, tc = config.prior, config.truth
    std = np.repeat(
        [
            pc.position_std,
            pc.velocity_std,
            pc.attitude_std,
            tc.accel_bias_std,
            tc.gyro_bias_std,
            pc.extrinsic_position_std,
            pc.extrinsic_rotation_std,
        ],
        3,
    )
    return np.diag(std**2)


def pose_bounds(config: ExperimentConfig) -> PoseBounds:
    """The planners' sampling region: the study's box, orientations within ``max_angle_rad``."""
    return PoseBounds(
        np.asarray(config.planning.bounds_min),
        np.asarray(config.planning.bounds_max),
        max_angle=config.planning.max_angle_rad,
    )
