"""Frozen, validated configuration of the paper's simulation studies.

A study's configuration is ``config/experiments/common.yaml`` deep-merged with the study's own file
(``adaptive_vs_position.yaml``, ``rrt_vs_greedy.yaml``, ``gp_vs_minsnap.yaml``) and, optionally, a
user file given with ``--config``. Every section maps onto one frozen dataclass below (each field's
description and range: its ``param_field``), loaded by the package's one loader
(:mod:`imu_ipp_ros.core.config`); a key that no field matches is a
:class:`~imu_ipp_ros.core.errors.ConfigError` that names the key, the closest valid one and all
valid ones, so a misspelt parameter never silently falls back to a default.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from ..core.config import (
    check_fields,
    config_path,
    deep_merge,
    from_mapping,
    param_field,
    read_yaml,
)
from ..core.errors import ConfigError
from ..core.planning.cost import CostConfig
from ..core.planning.greedy import GreedyConfig
from ..core.planning.rrt_star import RRTStarConfig
from ..core.trajectories.connectors import ConnectorConfig
from ..core.trajectories.gp import GPConfig

__all__ = [
    "METHODS",
    "STUDY_FILES",
    "ExperimentConfig",
    "LandmarkConfig",
    "PlanningConfig",
    "PriorConfig",
    "SensorConfig",
    "StudyConfig",
    "TruthConfig",
    "load_study_config",
]

METHODS = ("adaptive", "position_trace", "rrt_star", "greedy", "gp", "minsnap", "gp_block")
"""Method names a study may compare (the keys of ``summary.json``'s ``methods``)."""

STUDY_FILES = {
    "adaptive-vs-position": "adaptive_vs_position.yaml",
    "rrt-vs-greedy": "rrt_vs_greedy.yaml",
    "gp-vs-minsnap": "gp_vs_minsnap.yaml",
}
"""The study names of ``imu-ipp experiment`` and the YAML file that configures each."""

Vector3 = tuple[float, float, float]


def _positive(default: float, description: str) -> Any:
    """A field that must be a finite number > 0."""
    return param_field(default, description, low=0.0, low_open=True)


@dataclass(frozen=True)
class SensorConfig:
    """Simulated sensors (paper §Results)."""

    imu_rate_hz: float = _positive(20.0, "IMU and filter rate [Hz]; one ESKF prediction per sample")
    accel_noise_std: float = _positive(
        0.0196, "Accelerometer white noise per sample at noise_rate_hz [m/s^2]"
    )
    gyro_noise_std: float = _positive(
        0.0017, "Gyroscope white noise per sample at noise_rate_hz [rad/s]"
    )
    noise_rate_hz: float = _positive(
        200.0,
        "Rate the per-sample noise stds refer to [Hz]: the noise density is std / sqrt(rate); a "
        "reading at imu_rate_hz averages the samples of its interval",
    )
    range_noise_std: float = _positive(0.02, "Range measurement noise [m]")
    range_every: int = param_field(1, "One range update every this many IMU samples", low=1)
    max_range_m: float = _positive(5.0, "Landmarks farther than this are not measured [m]")
    lever_arm_m: Vector3 = param_field(
        (0.0, 0.0, 0.0), "The range sensor's origin in the IMU frame, c [m]"
    )

    def __post_init__(self) -> None:
        check_fields(self, "sensors")


@dataclass(frozen=True)
class TruthConfig:
    """How the true IMU biases of a run are drawn (paper eqs. 11–12: Brownian motion)."""

    accel_bias_std: float = _positive(0.1, "Per-axis std of the initial accelerometer bias [m/s^2]")
    gyro_bias_std: float = _positive(0.01, "Per-axis std of the initial gyroscope bias [rad/s]")
    accel_bias_rw_std: float = param_field(
        1e-4, "Accelerometer bias random-walk density [m/s^2/sqrt(s)]", low=0.0
    )
    gyro_bias_rw_std: float = param_field(
        1e-5, "Gyroscope bias random-walk density [rad/s/sqrt(s)]", low=0.0
    )

    def __post_init__(self) -> None:
        check_fields(self, "truth")


@dataclass(frozen=True)
class LandmarkConfig:
    """The range sensor's landmark map (known: the prior exploration built it)."""

    positions: tuple[Vector3, ...] = param_field(
        (), "Landmark positions in W, one [x, y, z] per landmark [m]"
    )

    def __post_init__(self) -> None:
        check_fields(self, "landmarks")
        if not self.positions:
            raise ConfigError("landmarks.positions must list at least one [x, y, z], got none")
        for i, row in enumerate(self.positions):
            if not all(math.isfinite(x) for x in row):
                raise ConfigError(
                    f"landmarks.positions[{i}] must be three finite numbers [x, y, z], got {row!r}"
                )


@dataclass(frozen=True)
class PriorConfig:
    """The identical prior exploration trajectory and the filter's initial belief.

    The prior is a slow closed-form Lissajous loop around ``center`` (position) with a small
    sinusoidal attitude wobble; the ESKF runs along it from the initial belief below, and its final
    state and covariance are where planning starts.
    """

    duration_s: float = _positive(20.0, "Length of the prior trajectory [s]; a study lasts longer")
    center: Vector3 = param_field((0.0, 0.0, 1.5), "Centre of the loop in W [m]")
    amplitude_m: Vector3 = param_field((1.0, 1.0, 0.2), "Per-axis amplitude of the loop [m]")
    period_s: Vector3 = param_field(
        (20.0, 10.0, 10.0), "Per-axis period of the loop [s]", low=0.0, low_open=True
    )
    attitude_amplitude_rad: Vector3 = param_field(
        (0.05, 0.05, 0.1), "Per-axis amplitude of the attitude wobble [rad]"
    )
    position_std: float = _positive(0.05, "Initial position std [m]")
    velocity_std: float = _positive(0.05, "Initial velocity std [m/s]")
    attitude_std: float = _positive(0.02, "Initial attitude std [rad]")
    extrinsic_position_std: float = _positive(1e-3, "Initial std of the sensor lever arm c [m]")
    extrinsic_rotation_std: float = _positive(1e-3, "Initial std of the sensor rotation z [rad]")

    def __post_init__(self) -> None:
        check_fields(self, "prior")


@dataclass(frozen=True)
class PlanningConfig:
    """Where the planners may go, and the waypoints of the GP-vs-min-snap study.

    The planners' own settings are the ``greedy`` and ``rrt_star`` sections (``GreedyConfig``,
    ``RRTStarConfig`` of :mod:`imu_ipp_ros.core.planning`); ``greedy.duration`` is the closed-loop
    horizon (plan that long, fly it with the filter, replan); RRT* plans its next tree from the end
    of its extracted branch (``study.rrt_star_path``).
    """

    bounds_min: Vector3 = param_field(
        (-10.0, -10.0, 0.5), "Lower corner of the sampling box in W [m]"
    )
    bounds_max: Vector3 = param_field(
        (10.0, 10.0, 5.0), "Upper corner of the sampling box in W [m]"
    )
    max_angle_rad: float = param_field(
        math.pi,
        "Sampled orientations stay within this angle of level (R = I) [rad]",
        low=0.0,
        high=math.pi + 1e-12,
        low_open=True,
    )
    step_radius_m: float = _positive(
        2.0, "GP vs min snap: each waypoint lies 0.5-1 times this far from the last [m]"
    )
    rotation_step_rad: float = _positive(1.0, "and within this angle of its orientation [rad]")
    waypoint_segments: int = param_field(
        5, "Waypoints connected per stretch (the filter then catches up)", low=1
    )
    waypoint_timing: Literal["trapezoid", "peak_acceleration"] = param_field(
        "trapezoid",
        "Waypoint segment durations: trapezoid (the same for every connector, from v_max and "
        "a_max) or peak_acceleration (per connector, the shortest whose peak |a| is a_max)",
    )

    def __post_init__(self) -> None:
        check_fields(self, "planning")
        lo, hi = self.bounds_min, self.bounds_max
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            raise ConfigError(
                f"planning.bounds_min must lie below planning.bounds_max on every axis, "
                f"got {lo} and {hi}"
            )


@dataclass(frozen=True)
class StudyConfig:
    """What a study compares and for how long."""

    methods: tuple[str, ...] = param_field(
        (), f"The compared methods, names from {list(METHODS)}; run i of each is paired"
    )
    runs: int = param_field(50, "Monte Carlo runs per method (--runs; paper: 50)", low=1)
    duration_s: float = _positive(
        600.0, "Total simulated time per run, prior exploration included (--duration) [s]"
    )
    record_rate_hz: float = _positive(
        2.0, "Rate of the recorded error series [Hz]; the filter runs faster"
    )
    rrt_star_path: Literal["shared", "per_run"] = param_field(
        "shared",
        "shared: one chain of RRT* plans, grown from the forecast covariance at the end of the "
        "identical prior and flown unchanged in every run (the paper's optimal RRT* path); "
        "per_run: each run replans from its own filter when a branch ends",
    )

    def __post_init__(self) -> None:
        check_fields(self, "study")
        check_methods(self.methods, METHODS)


def check_methods(methods: Sequence[str], valid: Sequence[str]) -> None:
    """``study.methods``: at least one, each one of ``valid``, none twice.

    Raises:
        ConfigError: naming the offending entry and the valid names.
    """
    if not methods:
        raise ConfigError(f"study.methods must name at least one of {list(valid)}, got none")
    for name in methods:
        if name not in valid:
            raise ConfigError(
                f"study.methods: unknown method {name!r}; valid methods: {list(valid)}"
            )
    if len(set(methods)) != len(methods):
        raise ConfigError(f"study.methods lists a method twice: {list(methods)}")


@dataclass(frozen=True)
class ExperimentConfig:
    """One study's full configuration (see the module docstring for where it comes from)."""

    study: StudyConfig = field(default_factory=lambda: StudyConfig(methods=("adaptive",)))
    sensors: SensorConfig = field(default_factory=SensorConfig)
    truth: TruthConfig = field(default_factory=TruthConfig)
    landmarks: LandmarkConfig = field(
        default_factory=lambda: LandmarkConfig(positions=((0.0, 0.0, 0.0),))
    )
    prior: PriorConfig = field(default_factory=PriorConfig)
    connector: ConnectorConfig = field(default_factory=ConnectorConfig)
    gp: GPConfig = field(default_factory=GPConfig)
    cost: CostConfig = field(default_factory=CostConfig)
    planning: PlanningConfig = field(default_factory=PlanningConfig)
    greedy: GreedyConfig = field(default_factory=GreedyConfig)
    rrt_star: RRTStarConfig = field(default_factory=RRTStarConfig)

    def __post_init__(self) -> None:
        if self.study.duration_s <= self.prior.duration_s:
            raise ConfigError(
                f"study.duration_s (--duration) = {self.study.duration_s} s must exceed the prior "
                f"exploration trajectory, prior.duration_s = {self.prior.duration_s} s"
            )

    def to_dict(self) -> dict[str, Any]:
        """A plain, JSON-serialisable dict that :func:`from_mapping` turns back into this config."""
        return _plain(dataclasses.asdict(self))

    def with_study(self, **changes: Any) -> ExperimentConfig:
        """A copy with study fields replaced (e.g. ``runs``, ``duration_s``), validated again."""
        return dataclasses.replace(self, study=dataclasses.replace(self.study, **changes))


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def load_study_config(
    study: str,
    *,
    override_file: str | Path | None = None,
    runs: int | None = None,
    duration_s: float | None = None,
    directory: Path | None = None,
) -> ExperimentConfig:
    """Load and validate one study's configuration.

    Args:
        study: a key of :data:`STUDY_FILES`.
        override_file: optional user YAML deep-merged over the defaults (``--config``).
        runs: overrides ``study.runs`` (``--runs``) when given.
        duration_s: overrides ``study.duration_s`` (``--duration``) when given [s].
        directory: folder of the YAML files (default: where :func:`~imu_ipp_ros.core.config
            .config_path` finds ``experiments/common.yaml``).

    Raises:
        ConfigError: unknown study, unknown key, or an invalid value (named in the message).
    """
    if study not in STUDY_FILES:
        raise ConfigError(f"unknown experiment {study!r}; valid experiments: {list(STUDY_FILES)}")
    folder = config_path("experiments/common.yaml").parent if directory is None else directory
    data = deep_merge(read_yaml(folder / "common.yaml"), read_yaml(folder / STUDY_FILES[study]))
    if override_file is not None:
        data = deep_merge(data, read_yaml(Path(override_file)))
    study_section = dict(data.get("study") or {})
    if runs is not None:
        study_section["runs"] = runs
    if duration_s is not None:
        study_section["duration_s"] = duration_s
    data["study"] = study_section
    return from_mapping(ExperimentConfig, data)
