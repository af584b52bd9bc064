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
from ..core.errors import ExperimentError
from ..core.estimation.imu import ImuNoise
from ..core.estimation.sensors import RangeSensor
from ..core.planning.sampling import PoseBounds
from ..core.planning.settings import ConnectorKind, PlannerSettings, make_connector
from ..core.trajectories.connectors import BoundaryConnector, ConnectorConfig
from ..core.trajectories.gp import GPConfig
from ..core.trajectories.trajectory import KinematicState, Trajectory
from .config import ExperimentConfig, PriorConfig

__all__ = [
    "METHOD_SPECS",
    "MethodSpec",
    "Planner",
    "filter_noise",
    "initial_covariance",
    "method_spec",
    "planner_settings",
    "pose_bounds",
    "prior_trajectory",
    "range_sensor",
    "study_connector",
]


@dataclass(frozen=True)
class MethodSpec:
    """How a method chooses its motion.

    Attributes:
        planner: ``"greedy"``, ``"rrt_star"`` or ``"waypoints"`` (a fixed random waypoint sequence,
            the same for every method of the run: the GP-vs-min-snap study).
        cost_mode: the planner's cost (``"adaptive"`` trace or ``"position"`` trace); ``None`` for
            waypoints.
        connector: ``"gp"`` or ``"minsnap"``.
    """

    planner: Literal["greedy", "rrt_star", "waypoints"]
    cost_mode: Literal["adaptive", "position"] | None
    connector: ConnectorKind


METHOD_SPECS = {
    "adaptive": MethodSpec("greedy", "adaptive", "gp"),
    "position_trace": MethodSpec("greedy", "position", "gp"),
    "rrt_star": MethodSpec("rrt_star", "adaptive", "gp"),
    "greedy": MethodSpec("greedy", "adaptive", "gp"),
    "gp": MethodSpec("waypoints", None, "gp"),
    "minsnap": MethodSpec("waypoints", None, "minsnap"),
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


def study_connector(kind: ConnectorKind, config: ExperimentConfig) -> BoundaryConnector:
    """The ``gp`` or ``minsnap`` connector with the study's sampling and limits.

    Connectors are stateless apart from their cache of weight matrices, so one instance per
    configuration and thread is shared by all the runs a worker executes (per thread: the cache is
    a plain dict, and a Dask worker may run several threads).
    """
    return _connector(kind, config.connector, config.gp, threading.get_ident())


@functools.lru_cache(maxsize=16)
def _connector(
    kind: ConnectorKind, connector: ConnectorConfig, gp: GPConfig, thread: int
) -> BoundaryConnector:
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
    """The filter's (and the forecast's) IMU noise model: the true one (a consistent filter)."""
    return ImuNoise(
        accel_noise_std=config.sensors.accel_noise_std,
        gyro_noise_std=config.sensors.gyro_noise_std,
        accel_bias_rw_std=config.truth.accel_bias_rw_std,
        gyro_bias_rw_std=config.truth.gyro_bias_rw_std,
        rate_hz=config.sensors.imu_rate_hz,
    )


def range_sensor(config: ExperimentConfig) -> RangeSensor:
    """The range sensor over the configured landmark map."""
    return RangeSensor(
        np.asarray(config.landmarks.positions),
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
