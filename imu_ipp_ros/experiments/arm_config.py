"""Frozen, validated configuration of the arm study (``imu-ipp experiment arm``).

The study's own parameters are ``config/experiments/arm.yaml`` (deep-merged with an optional
``--config`` file): the compared methods and their counts (``study``), the camera (``camera``) and
the feature map on the board (``features``). What the study shares with the online system is
*read*, not copied, when the configuration is loaded: the planner's settings from
``config/planner.yaml`` (the online tree size among them; the ``planner`` section of arm.yaml holds
only the overrides, each with its reason, and ``--nodes`` replaces ``rrt_star.max_nodes``), and the
IMU noise and start belief from ``config/scenario.yaml``. The loaded values are part of the
configuration, so ``study.json`` records them and ``--resume`` refuses a study whose planner.yaml
or scenario.yaml changed since. The arm itself (mount, camera extrinsics, feature board, limits,
obstacles, roadmap) is ``config/arm.yaml`` (``arm_file``), loaded where the runs start.
"""

from __future__ import annotations

import dataclasses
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
from ..core.estimation.imu import ImuNoise
from ..core.planning.cost import Mode
from ..core.planning.scenario import PriorBelief
from ..core.planning.settings import ConnectorKind, PlannerSettings, load_planner_settings
from .config import ExperimentConfig, _plain, check_methods

__all__ = [
    "ARM_METHODS",
    "ARM_STUDY",
    "AnyStudyConfig",
    "ArmMethod",
    "ArmStudyConfig",
    "ArmStudySection",
    "CameraConfig",
    "FeatureMapConfig",
    "load_arm_study_config",
]

ARM_STUDY = "arm"
"""The ``imu-ipp experiment`` name of the study."""


@dataclass(frozen=True)
class ArmMethod:
    """What a method of the arm study plans with: the cost mode and the connector."""

    cost_mode: Mode
    connector: ConnectorKind


ARM_METHODS = {
    "adaptive_gp": ArmMethod("adaptive", "gp"),
    "position_minsnap": ArmMethod("position", "minsnap"),
    "adaptive_minsnap": ArmMethod("adaptive", "minsnap"),
    "position_gp": ArmMethod("position", "gp"),
}
"""The paper's two configurations and the two that separate the cost from the connector."""


@dataclass(frozen=True)
class ArmStudySection:
    """What the arm study compares and for how long."""

    methods: tuple[str, ...] = param_field(
        ("adaptive_gp", "position_minsnap"),
        f"The compared methods, names from {list(ARM_METHODS)}; run i of each is paired",
    )
    runs: int = param_field(20, "Monte Carlo runs per method (--runs)", low=1)
    segments: int = param_field(
        58, "Executed trajectory segments (planned edges) per run (--segments; paper: 58)", low=1
    )
    step_s: float = param_field(
        0.05,
        "Simulation step [s]: the arm sim is advanced this much at a time (one camera frame)",
        low=0.0,
        low_open=True,
    )
    arm_file: str = param_field("", "The arm's YAML; empty: config/arm.yaml")
    start: Literal["facing_board", "home"] = param_field(
        "facing_board",
        "Start pose: the centre of the planning box looking at the board's centre, or arm.yaml's "
        "home configuration",
    )

    def __post_init__(self) -> None:
        check_fields(self, "study")
        check_methods(self.methods, tuple(ARM_METHODS))


@dataclass(frozen=True)
class CameraConfig:
    """The pinhole camera on the flange (:class:`~imu_ipp_ros.core.estimation.sensors.PinholeCamera`)."""

    fx: float = param_field(390.0, "Focal length x [px]", low=1.0)
    fy: float = param_field(390.0, "Focal length y [px]", low=1.0)
    cx: float = param_field(320.0, "Principal point x [px]", low=0.0)
    cy: float = param_field(240.0, "Principal point y [px]", low=0.0)
    width: int = param_field(640, "Image width [px]", low=1)
    height: int = param_field(480, "Image height [px]", low=1)
    rate_hz: float = param_field(20.0, "Frame rate [Hz]", low=0.0, low_open=True)
    noise_std: float = param_field(1.0, "Pixel noise of a tracked feature [px]", low=1e-6)
    min_depth: float = param_field(0.1, "Nearest depth a feature is seen at [m]", low=1e-3)
    max_depth: float = param_field(5.0, "Farthest depth a feature is seen at [m]", low=1e-3)

    def __post_init__(self) -> None:
        check_fields(self, "camera")
        if not self.max_depth > self.min_depth:
            raise ConfigError(
                f"camera.max_depth must exceed camera.min_depth = {self.min_depth} m, got "
                f"{self.max_depth}"
            )


@dataclass(frozen=True)
class FeatureMapConfig:
    """The features on the board's face and how well their map positions are known."""

    rows: int = param_field(5, "Feature rows on the board (along its height)", low=1)
    cols: int = param_field(5, "Feature columns on the board (along its width)", low=1)
    margin_m: float = param_field(0.05, "Distance of the outer features from the edge [m]", low=0.0)
    map_std_m: float = param_field(
        0.005, "Per-axis std of a feature's map position error [m]", low=0.0
    )

    def __post_init__(self) -> None:
        check_fields(self, "features")


@dataclass(frozen=True)
class ArmStudyConfig:
    """The arm study's full configuration (module docstring)."""

    study: ArmStudySection = field(default_factory=ArmStudySection)
    camera: CameraConfig = field(default_factory=CameraConfig)
    features: FeatureMapConfig = field(default_factory=FeatureMapConfig)
    imu: ImuNoise = field(default_factory=ImuNoise)
    prior: PriorBelief = field(default_factory=PriorBelief)
    planner: PlannerSettings = field(default_factory=PlannerSettings)

    def __post_init__(self) -> None:
        frame_rate = self.planner.connector.rate_hz / self.planner.update_every
        if abs(frame_rate - self.camera.rate_hz) > 1e-9:
            raise ConfigError(
                f"camera.rate_hz = {self.camera.rate_hz} Hz must equal the forecast's update rate "
                f"planner.connector.rate_hz / planner.update_every = {frame_rate:g} Hz: the "
                "forecast must update on the filter's schedule"
            )
        if self.planner.planner != "rrt_star":
            raise ConfigError(
                f"planner.planner must be 'rrt_star' for the arm study (the paper's), got "
                f"{self.planner.planner!r}"
            )

    def to_dict(self) -> dict[str, Any]:
        """A plain, JSON-serialisable dict that :func:`from_mapping` turns back into this config."""
        return _plain(dataclasses.asdict(self))


AnyStudyConfig = ExperimentConfig | ArmStudyConfig
"""The configuration of any study the runner runs: the free-flying studies' or the arm study's."""


def load_arm_study_config(
    *,
    override_file: str | Path | None = None,
    runs: int | None = None,
    segments: int | None = None,
    nodes: int | None = None,
    directory: Path | None = None,
) -> ArmStudyConfig:
    """Load and validate the arm study's configuration (module docstring).

    Args:
        override_file: optional user YAML deep-merged over ``arm.yaml`` (``--config``).
        runs: overrides ``study.runs`` (``--runs``) when given.
        segments: overrides ``study.segments`` (``--segments``) when given.
        nodes: overrides planner.yaml's ``rrt_star.max_nodes`` (``--nodes``) when given.
        directory: folder of ``arm.yaml`` (default: where ``config_path`` finds
            ``experiments/arm.yaml``).

    Raises:
        ConfigError: unknown key, invalid value (named in the message), or a bad planner.yaml or
            scenario.yaml.
    """
    folder = config_path("experiments/arm.yaml").parent if directory is None else directory
    data = read_yaml(folder / "arm.yaml")
    if override_file is not None:
        data = deep_merge(data, read_yaml(Path(override_file)))
    study = dict(data.get("study") or {})
    if runs is not None:
        study["runs"] = runs
    if segments is not None:
        study["segments"] = segments
    data["study"] = study
    online = dataclasses.asdict(load_planner_settings())
    planner = deep_merge(online, data.get("planner") or {})
    if nodes is not None:
        planner = deep_merge(planner, {"rrt_star": {"max_nodes": nodes}})
    data["planner"] = planner
    scenario = read_yaml(config_path("scenario.yaml"))
    for key in ("imu", "prior"):
        if key in data:
            raise ConfigError(
                f"arm study: '{key}' comes from config/scenario.yaml (the online scenario); "
                "remove it from the study's YAML"
            )
        data[key] = scenario.get(key) or {}
    return from_mapping(ArmStudyConfig, _plain(data))
