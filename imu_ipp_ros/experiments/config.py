"""Frozen, validated configuration of the paper's simulation studies.

A study's configuration is ``config/experiments/common.yaml`` deep-merged with the study's own file
(``adaptive_vs_position.yaml``, ``rrt_vs_greedy.yaml``, ``gp_vs_minsnap.yaml``) and, optionally, a
user file given with ``--config``. Every section maps onto one frozen dataclass below; a key that no
dataclass field matches is a :class:`~imu_ipp_ros.core.errors.ConfigError` that names the key and
lists the valid ones, so a misspelt parameter never silently falls back to a default.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from ..core.errors import ConfigError
from ..core.planning.cost import CostConfig
from ..core.planning.greedy import GreedyConfig
from ..core.planning.rrt_star import RRTStarConfig
from ..core.planning.scenario import deep_merge, read_yaml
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
    "config_dir",
    "from_mapping",
    "load_study_config",
]

METHODS = ("adaptive", "position_trace", "rrt_star", "greedy", "gp", "minsnap")
"""Method names a study may compare (the keys of ``summary.json``'s ``methods``)."""

STUDY_FILES = {
    "adaptive-vs-position": "adaptive_vs_position.yaml",
    "rrt-vs-greedy": "rrt_vs_greedy.yaml",
    "gp-vs-minsnap": "gp_vs_minsnap.yaml",
}
"""The study names of ``imu-ipp experiment`` and the YAML file that configures each."""

T = TypeVar("T")


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")


def _non_negative(name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0):
        raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")


@dataclass(frozen=True)
class SensorConfig:
    """Simulated sensors (paper §Results).

    Attributes:
        imu_rate_hz: IMU and filter rate [Hz]; one ESKF prediction per sample.
        accel_noise_std: accelerometer white noise per sample [m/s^2].
        gyro_noise_std: gyroscope white noise per sample [rad/s].
        range_noise_std: range measurement noise [m].
        range_every: one range update every this many IMU samples.
        max_range_m: landmarks farther than this are not measured [m].
        lever_arm_m: the range sensor's origin in the IMU frame, ``c`` (3,) [m].
    """

    imu_rate_hz: float = 20.0
    accel_noise_std: float = 0.0196
    gyro_noise_std: float = 0.0017
    range_noise_std: float = 0.02
    range_every: int = 1
    max_range_m: float = 5.0
    lever_arm_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        lever = tuple(float(x) for x in self.lever_arm_m)
        if len(lever) != 3 or not all(math.isfinite(x) for x in lever):
            raise ConfigError(f"sensors.lever_arm_m must be three finite numbers, got {lever!r}")
        object.__setattr__(self, "lever_arm_m", lever)
        for name in ("imu_rate_hz", "accel_noise_std", "gyro_noise_std", "range_noise_std"):
            _positive(f"sensors.{name}", getattr(self, name))
        _positive("sensors.max_range_m", self.max_range_m)
        if self.range_every < 1:
            raise ConfigError(
                f"sensors.range_every must be an integer >= 1, got {self.range_every}"
            )


@dataclass(frozen=True)
class TruthConfig:
    """How the true IMU biases of a run are drawn (paper eqs. 11–12: Brownian motion).

    Attributes:
        accel_bias_std: per-axis std of the initial accelerometer bias [m/s^2].
        gyro_bias_std: per-axis std of the initial gyroscope bias [rad/s].
        accel_bias_rw_std: accelerometer bias random-walk density [m/s^2/sqrt(s)].
        gyro_bias_rw_std: gyroscope bias random-walk density [rad/s/sqrt(s)].
    """

    accel_bias_std: float = 0.1
    gyro_bias_std: float = 0.01
    accel_bias_rw_std: float = 1e-4
    gyro_bias_rw_std: float = 1e-5

    def __post_init__(self) -> None:
        for name in ("accel_bias_std", "gyro_bias_std"):
            _positive(f"truth.{name}", getattr(self, name))
        for name in ("accel_bias_rw_std", "gyro_bias_rw_std"):
            _non_negative(f"truth.{name}", getattr(self, name))


@dataclass(frozen=True)
class LandmarkConfig:
    """The range sensor's landmark map (known: the prior exploration built it).

    Attributes:
        positions: landmark positions in W, one ``[x, y, z]`` per landmark [m].
    """

    positions: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self) -> None:
        if len(self.positions) < 1:
            raise ConfigError("landmarks.positions must list at least one [x, y, z], got none")
        rows = []
        for i, row in enumerate(self.positions):
            values = tuple(float(x) for x in row)
            if len(values) != 3 or not all(math.isfinite(x) for x in values):
                raise ConfigError(
                    f"landmarks.positions[{i}] must be three finite numbers [x, y, z], got {row!r}"
                )
            rows.append(values)
        object.__setattr__(self, "positions", tuple(rows))


@dataclass(frozen=True)
class PriorConfig:
    """The identical prior exploration trajectory and the filter's initial belief.

    The prior is a slow closed-form Lissajous loop around ``center`` (position) with a small sinusoidal
    attitude wobble; the ESKF runs along it from the initial belief below, and its final state and
    covariance are where planning starts.

    Attributes:
        duration_s: length of the prior trajectory [s]; a study must last longer.
        center: centre of the loop in W [m].
        amplitude_m: per-axis amplitude of the loop [m].
        period_s: per-axis period of the loop [s].
        attitude_amplitude_rad: per-axis amplitude of the attitude wobble [rad].
        position_std: initial position std [m].
        velocity_std: initial velocity std [m/s].
        attitude_std: initial attitude std [rad].
        extrinsic_position_std: initial std of the sensor lever arm ``c`` [m].
        extrinsic_rotation_std: initial std of the sensor rotation ``z`` [rad].
    """

    duration_s: float = 20.0
    center: tuple[float, float, float] = (0.0, 0.0, 1.5)
    amplitude_m: tuple[float, float, float] = (1.0, 1.0, 0.2)
    period_s: tuple[float, float, float] = (20.0, 10.0, 10.0)
    attitude_amplitude_rad: tuple[float, float, float] = (0.05, 0.05, 0.1)
    position_std: float = 0.05
    velocity_std: float = 0.05
    attitude_std: float = 0.02
    extrinsic_position_std: float = 1e-3
    extrinsic_rotation_std: float = 1e-3

    def __post_init__(self) -> None:
        _positive("prior.duration_s", self.duration_s)
        for name in ("center", "amplitude_m", "period_s", "attitude_amplitude_rad"):
            values = tuple(float(x) for x in getattr(self, name))
            if len(values) != 3 or not all(math.isfinite(x) for x in values):
                raise ConfigError(f"prior.{name} must be three finite numbers, got {values!r}")
            object.__setattr__(self, name, values)
        for i, period in enumerate(self.period_s):
            _positive(f"prior.period_s[{i}]", period)
        for name in (
            "position_std",
            "velocity_std",
            "attitude_std",
            "extrinsic_position_std",
            "extrinsic_rotation_std",
        ):
            _positive(f"prior.{name}", getattr(self, name))


@dataclass(frozen=True)
class PlanningConfig:
    """Where the planners may go, and the waypoints of the GP-vs-min-snap study.

    The planners' own settings are the ``greedy`` and ``rrt_star`` sections (``GreedyConfig``,
    ``RRTStarConfig`` of :mod:`imu_ipp_ros.core.planning`); ``greedy.duration`` is the closed-loop
    horizon (plan that long, fly it with the filter, replan); RRT* plans its next tree from the end
    of its extracted branch (``study.rrt_star_path``).

    Attributes:
        bounds_min: lower corner of the sampling box in W [m].
        bounds_max: upper corner of the sampling box in W [m].
        max_angle_rad: sampled orientations stay within this angle of level (``R = I``) [rad].
        step_radius_m: GP-vs-min-snap: each waypoint lies 0.5–1 times this far from the last [m].
        rotation_step_rad: and within this angle of its orientation [rad].
        waypoint_segments: waypoints connected per stretch (the filter then catches up) [-].
    """

    bounds_min: tuple[float, float, float] = (-10.0, -10.0, 0.5)
    bounds_max: tuple[float, float, float] = (10.0, 10.0, 5.0)
    max_angle_rad: float = math.pi
    step_radius_m: float = 2.0
    rotation_step_rad: float = 1.0
    waypoint_segments: int = 5

    def __post_init__(self) -> None:
        for name in ("max_angle_rad", "step_radius_m", "rotation_step_rad"):
            _positive(f"planning.{name}", getattr(self, name))
        if self.max_angle_rad > math.pi + 1e-12:
            raise ConfigError(
                f"planning.max_angle_rad must be in (0, pi], got {self.max_angle_rad}"
            )
        if self.waypoint_segments < 1:
            raise ConfigError(
                f"planning.waypoint_segments must be an integer >= 1, got {self.waypoint_segments}"
            )
        lo = tuple(float(x) for x in self.bounds_min)
        hi = tuple(float(x) for x in self.bounds_max)
        if len(lo) != 3 or len(hi) != 3 or not all(a < b for a, b in zip(lo, hi, strict=True)):
            raise ConfigError(
                f"planning.bounds_min must lie below planning.bounds_max on every axis, "
                f"got {lo} and {hi}"
            )
        object.__setattr__(self, "bounds_min", lo)
        object.__setattr__(self, "bounds_max", hi)


@dataclass(frozen=True)
class StudyConfig:
    """What a study compares and for how long.

    Attributes:
        methods: the compared methods, names from :data:`METHODS`; run i of each is paired.
        runs: Monte Carlo runs per method (paper: 50).
        duration_s: total simulated time per run, prior exploration included [s].
        record_rate_hz: rate of the recorded error series [Hz]; the filter runs faster.
        rrt_star_path: ``"shared"``: one chain of RRT* plans, grown from the forecast covariance at
            the end of the identical prior and flown unchanged in every run (the paper's "optimal
            RRT* path"); ``"per_run"``: each run replans from its own filter when a branch ends.
    """

    methods: tuple[str, ...] = ()
    runs: int = 50
    duration_s: float = 600.0
    record_rate_hz: float = 2.0
    rrt_star_path: str = "shared"

    def __post_init__(self) -> None:
        methods = tuple(str(m) for m in self.methods)
        if not methods:
            raise ConfigError(f"study.methods must name at least one of {list(METHODS)}, got none")
        for name in methods:
            if name not in METHODS:
                raise ConfigError(
                    f"study.methods: unknown method {name!r}; valid methods: {list(METHODS)}"
                )
        if len(set(methods)) != len(methods):
            raise ConfigError(f"study.methods lists a method twice: {list(methods)}")
        object.__setattr__(self, "methods", methods)
        if self.runs < 1:
            raise ConfigError(f"study.runs (--runs) must be an integer >= 1, got {self.runs}")
        _positive("study.duration_s", self.duration_s)
        _positive("study.record_rate_hz", self.record_rate_hz)
        if self.rrt_star_path not in ("shared", "per_run"):
            raise ConfigError(
                f"study.rrt_star_path must be 'shared' or 'per_run', got {self.rrt_star_path!r}"
            )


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


def _convert(tp: Any, value: Any, path: str) -> Any:
    """Convert a YAML value to the annotated field type ``tp`` (dataclasses, tuples, numbers)."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{path} must be a mapping of its fields, got {value!r}")
        return from_mapping(tp, value, path)
    if origin in (types.UnionType, typing.Union):
        options = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _convert(options[0], value, path)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{path} must be a list, got {value!r}")
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{path}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{path} must be a list of {len(args)} entries, got {value!r}")
        return tuple(
            _convert(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True))
        )
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{path} must be a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{path} must be an integer, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path} must be a string, got {value!r}")
        return value
    return value


def from_mapping(cls: type[T], data: Mapping[str, Any], path: str = "") -> T:
    """Build the frozen dataclass ``cls`` from ``data``, recursing into nested dataclass fields.

    Args:
        cls: a dataclass type.
        data: its fields by name (missing ones keep their defaults).
        path: dotted prefix used in error messages.

    Raises:
        ConfigError: on a key that is not a field of ``cls`` (the message lists the valid keys), a
            value of the wrong type, or any value the dataclass's own validation rejects.
    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    hints = typing.get_type_hints(cls, vars(sys.modules[cls.__module__]))
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in fields:
            raise ConfigError(f"unknown config key {where!r}; valid keys: {sorted(fields)}")
        kwargs[key] = _convert(hints[key], value, where)
    return cls(**kwargs)


def config_dir() -> Path:
    """The folder holding ``common.yaml`` and the studies' files (source tree or installed share)."""
    candidates = [
        Path(__file__).resolve().parents[2] / "config" / "experiments",
        Path(sys.prefix) / "share" / "imu_ipp_ros" / "config" / "experiments",
    ]
    for candidate in candidates:
        if (candidate / "common.yaml").is_file():
            return candidate
    raise ConfigError(
        f"experiment configs not found; looked for common.yaml in {[str(c) for c in candidates]}"
    )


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
        directory: folder of the YAML files (default :func:`config_dir`).

    Raises:
        ConfigError: unknown study, unknown key, or an invalid value (named in the message).
    """
    if study not in STUDY_FILES:
        raise ConfigError(f"unknown experiment {study!r}; valid experiments: {list(STUDY_FILES)}")
    folder = config_dir() if directory is None else directory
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
