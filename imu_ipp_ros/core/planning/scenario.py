"""A planning problem from configuration: the simulation scenario and the planner's parameters.

``config/scenario.yaml`` holds the default simulation scenario (landmark map, sampled bounds, sensor
noise, prior belief, start pose); ``config/planner.yaml`` the planner's parameters as a ROS parameter
file (``planner_node: ros__parameters: {...}``). Both load into frozen, validated dataclasses; an
unknown key is a :class:`ConfigError` that lists the valid ones. :func:`config_path` finds a config
file in the source tree (development install) or in the installed package's ``share`` folder.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np
import yaml

from .. import so3
from ..checks import Array
from ..errors import ConfigError, ImuIppError
from ..estimation.forecast import Forecaster
from ..estimation.imu import ImuNoise
from ..estimation.sensors import RangeSensor
from ..trajectories.connectors import ConnectorConfig
from ..trajectories.gp import GPConfig, GPConnector
from ..trajectories.trajectory import KinematicState
from .belief import BeliefEdgeModel, NodeData
from .cost import CostConfig
from .greedy import GreedyConfig
from .rrt_star import RRTStarConfig
from .sampling import PoseBounds
from .validity import EdgeValidator

T = TypeVar("T")
PACKAGE = "imu_ipp_ros"


def config_path(name: str) -> Path:
    """The path of ``config/<name>``: the source tree's first, else the installed share folder.

    Looks in ``<repo>/config`` (a development or editable install), then in
    ``share/imu_ipp_ros/config`` of the ament index (an installed ROS package), then of
    ``sys.prefix`` (a pip install).

    Raises:
        ConfigError: when no candidate exists (the message lists where it looked).
    """
    candidates = [Path(__file__).resolve().parents[3] / "config" / name]
    if not candidates[0].is_file():
        try:
            from ament_index_python.packages import get_package_share_directory

            candidates.append(Path(get_package_share_directory(PACKAGE)) / "config" / name)
        except (ImportError, LookupError, OSError):
            # No ament index (plain pip install) or the package is not in it.
            pass
        candidates.append(Path(sys.prefix) / "share" / PACKAGE / "config" / name)
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise ConfigError(f"config file {name!r} not found; looked in {[str(c) for c in candidates]}")


def read_yaml(path: str | Path) -> dict[str, Any]:
    """A YAML file's top-level mapping.

    Raises:
        ConfigError: when the file cannot be read, is not YAML, or is not a mapping.
    """
    try:
        with Path(path).open() as stream:
            data = yaml.safe_load(stream)
    except OSError as err:
        raise ConfigError(f"cannot read config file {str(path)!r}: {err}") from err
    except yaml.YAMLError as err:
        raise ConfigError(f"config file {str(path)!r} is not valid YAML: {err}") from err
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(
            f"config file {str(path)!r} must hold a mapping, got {type(data).__name__}"
        )
    return data


def deep_merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``override`` laid over it; nested mappings are merged key by key."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def from_mapping(cls: type[T], data: Any, where: str) -> T:
    """Build the frozen dataclass ``cls`` from a mapping; unknown keys are errors.

    Raises:
        ConfigError: on a non-mapping, an unknown key (listing the valid ones), or a value the
            dataclass's own validation rejects (re-raised with ``where`` as context).
    """
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where} must be a mapping, got {type(data).__name__}")
    valid = {f.name for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    unknown = sorted(set(data) - valid)
    if unknown:
        raise ConfigError(f"unknown key(s) {unknown} in {where}; valid keys: {sorted(valid)}")
    try:
        return cls(**data)
    except ImuIppError as err:
        raise ConfigError(f"{where}: {err}") from err
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{where}: invalid value: {err}") from err


def _vector(value: Any, n: int, name: str) -> Array:
    try:
        arr = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be {n} numbers, got {value!r}") from err
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be {n} finite numbers, got {value!r}")
    arr.setflags(write=False)
    return arr


def _rotation(rpy: Any, name: str) -> Array:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` from ``[roll, pitch, yaw]`` [rad]."""
    return so3.matrix_from_rpy(_vector(rpy, 3, name))


@dataclass(frozen=True)
class PriorBelief:
    """Standard deviations of the start belief per error-state block (a diagonal covariance).

    Attributes:
        position, velocity, attitude: [m], [m/s], [rad].
        accel_bias, gyro_bias: [m/s^2], [rad/s].
        extrinsic_position, extrinsic_rotation: [m], [rad].
    """

    position: float = 0.01
    velocity: float = 0.01
    attitude: float = 0.02
    accel_bias: float = 0.1
    gyro_bias: float = 0.01
    extrinsic_position: float = 1e-3
    extrinsic_rotation: float = 1e-3

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
                raise ConfigError(f"prior.{f.name} must be a finite std > 0, got {value!r}")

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


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Load ``config/scenario.yaml`` (or ``path``) into a validated :class:`Scenario`.

    Raises:
        ConfigError: for a missing file, an unknown key, or a value out of range.
    """
    where = str(path) if path is not None else "config/scenario.yaml"
    data = read_yaml(config_path("scenario.yaml") if path is None else path)
    sections = {"landmarks", "range_sensor", "imu", "extrinsics", "bounds", "start", "prior"}
    unknown = sorted(set(data) - sections)
    if unknown:
        raise ConfigError(f"unknown section(s) {unknown} in {where}; valid: {sorted(sections)}")
    positions = np.array(data.get("landmarks", {}).get("positions", []), dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] != 3 or positions.shape[0] < 1:
        raise ConfigError(
            f"landmarks.positions in {where} must list at least one [x, y, z], got {positions.shape}"
        )
    rs = data.get("range_sensor", {}) or {}
    extra = sorted(set(rs) - {"noise_std", "max_range"})
    if extra:
        raise ConfigError(
            f"unknown key(s) {extra} in range_sensor; valid: ['max_range', 'noise_std']"
        )
    ext = data.get("extrinsics", {}) or {}
    bounds = data.get("bounds", {}) or {}
    extra = sorted(set(bounds) - {"lower", "upper", "reference_rpy", "max_angle"})
    if extra:
        raise ConfigError(
            f"unknown key(s) {extra} in bounds; valid: ['lower', 'max_angle', 'reference_rpy', 'upper']"
        )
    start = data.get("start", {}) or {}
    try:
        scenario = Scenario(
            landmarks=positions,
            range_noise_std=float(rs.get("noise_std", 0.02)),
            max_range=float(rs.get("max_range", 3.0)),
            imu=from_mapping(ImuNoise, data.get("imu"), "imu"),
            extrinsics_position=_vector(ext.get("c", [0.0, 0.0, 0.0]), 3, "extrinsics.c"),
            extrinsics_rotation=_rotation(ext.get("rpy", [0.0, 0.0, 0.0]), "extrinsics.rpy"),
            bounds=PoseBounds(
                _vector(bounds.get("lower"), 3, "bounds.lower"),
                _vector(bounds.get("upper"), 3, "bounds.upper"),
                _rotation(bounds.get("reference_rpy", [0.0, 0.0, 0.0]), "bounds.reference_rpy"),
                float(bounds.get("max_angle", np.pi)),
            ),
            start_position=_vector(start.get("p"), 3, "start.p"),
            start_rotation=_rotation(start.get("rpy", [0.0, 0.0, 0.0]), "start.rpy"),
            prior=from_mapping(PriorBelief, data.get("prior"), "prior"),
        )
        scenario.sensors()
    except ConfigError:
        raise
    except ImuIppError as err:
        raise ConfigError(f"{where}: {err}") from err
    return scenario


@dataclass(frozen=True)
class PlannerSettings:
    """The planner's parameters (``config/planner.yaml``, ``planner_node.ros__parameters``).

    Attributes:
        planner: ``"rrt_star"`` or ``"greedy"``.
        connector_kind: ``"gp"`` (the paper's Connect) or ``"minsnap"`` (the baseline).
        update_every: exteroceptive update every this many forecast steps (≥ 1).
        forecast_threads: threads the covariance forecast runs on: 0 = every core, n > 0 = n
            (at most the cores), n < 0 = every core but |n| (−1 leaves one core to the ROS
            executor); the plan does not depend on it.
        cost, rrt_star, greedy, connector, gp: the component configs.
    """

    planner: Literal["rrt_star", "greedy"] = "rrt_star"
    connector_kind: Literal["gp", "minsnap"] = "gp"
    update_every: int = 1
    forecast_threads: int = 0
    cost: CostConfig = field(default_factory=CostConfig)
    rrt_star: RRTStarConfig = field(default_factory=RRTStarConfig)
    greedy: GreedyConfig = field(default_factory=GreedyConfig)
    connector: ConnectorConfig = field(default_factory=ConnectorConfig)
    gp: GPConfig = field(default_factory=GPConfig)

    def __post_init__(self) -> None:
        if self.planner not in ("rrt_star", "greedy"):
            raise ConfigError(f"planner must be 'rrt_star' or 'greedy', got {self.planner!r}")
        if self.connector_kind not in ("gp", "minsnap"):
            raise ConfigError(
                f"connector_kind must be 'gp' or 'minsnap', got {self.connector_kind!r}"
            )
        if not (isinstance(self.update_every, int) and self.update_every >= 1):
            raise ConfigError(f"update_every must be an integer >= 1, got {self.update_every!r}")
        if isinstance(self.forecast_threads, bool) or not isinstance(self.forecast_threads, int):
            raise ConfigError(
                f"forecast_threads must be an integer (0 = every core), got {self.forecast_threads!r}"
            )


_SECTIONS: dict[str, type] = {
    "cost": CostConfig,
    "rrt_star": RRTStarConfig,
    "greedy": GreedyConfig,
    "connector": ConnectorConfig,
    "gp": GPConfig,
}
_SCALARS = ("planner", "connector_kind", "update_every", "forecast_threads")


def planner_settings_from_parameters(params: Mapping[str, Any], where: str) -> PlannerSettings:
    """Build :class:`PlannerSettings` from a ``ros__parameters`` mapping.

    Only the keys this function knows are read (the ROS node adds its own node-only keys next to
    them); inside a known section an unknown key is an error.
    """
    kwargs: dict[str, Any] = {k: params[k] for k in _SCALARS if k in params}
    for name, cls in _SECTIONS.items():
        kwargs[name] = from_mapping(cls, params.get(name), f"{where}: {name}")
    try:
        return PlannerSettings(**kwargs)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from err


def load_planner_settings(path: str | Path | None = None) -> PlannerSettings:
    """Load ``config/planner.yaml`` (or ``path``) into :class:`PlannerSettings`.

    Raises:
        ConfigError: for a missing file, a missing ``planner_node.ros__parameters`` mapping, an
            unknown key inside a section, or a value out of range.
    """
    file = config_path("planner.yaml") if path is None else Path(path)
    data = read_yaml(file)
    params = (data.get("planner_node") or {}).get("ros__parameters")
    if not isinstance(params, Mapping):
        raise ConfigError(f"{str(file)!r} must hold planner_node: ros__parameters: {{...}}")
    return planner_settings_from_parameters(params, str(file))


def build_edge_model(
    scenario: Scenario, settings: PlannerSettings, validator: EdgeValidator | None = None
) -> BeliefEdgeModel:
    """The planner's edge model for a scenario: connector + forecaster + cost (+ validity hook)."""
    connector: Any
    if settings.connector_kind == "gp":
        connector = GPConnector(settings.connector, settings.gp)
    else:
        from ..trajectories.minsnap import MinSnapConnector

        connector = MinSnapConnector(settings.connector)
    forecaster = Forecaster(scenario.imu, scenario.sensors(), threads=settings.forecast_threads)
    return BeliefEdgeModel(
        connector,
        forecaster,
        settings.cost,
        validator=validator,
        extrinsics=scenario.extrinsics,
        update_every=settings.update_every,
    )
