"""planner_node's parameters and the planning pipeline they configure.

Two groups of ROS parameters, both in ``config/planner.yaml`` (``planner_node: ros__parameters:``):

* the planner's own settings (:class:`~imu_ipp_ros.core.planning.settings.PlannerSettings`:
  ``planner``, ``cost.*``, ``rrt_star.*``, ``greedy.*``, ``connector.*``, ``gp.*``), declared with the
  descriptions and ranges on their dataclass fields (the dataclasses check the same ranges);
* the node-only keys of :class:`PlannerNodeConfig` (estimator profile, frames, timing, map, camera).

:func:`declare_setup` declares both groups and loads the scenario and the arm
(:class:`PlannerSetup`); the node-side helpers (:func:`initial_map`, :func:`camera_params`,
:func:`make_belief_tracker`) keep planner_node to ROS glue. :func:`build_receding_planner`
assembles the ROS-free pipeline (:func:`~imu_ipp_ros.core.planning.arm_pipeline.arm_receding_planner`,
the one the arm study simulates too) on the scenario's noise, extrinsics and pose bounds and the
node's sensor model and timing.
"""

from __future__ import annotations

import contextlib
import dataclasses
from dataclasses import dataclass

import numpy as np
from rclpy.node import Node

from ..core import so3
from ..core.arm.config import ArmSettings, load_arm_settings
from ..core.arm.ur5 import UR5
from ..core.checks import Array
from ..core.config import check_fields, config_path, param_field, read_yaml
from ..core.errors import ConfigError, ImuIppError
from ..core.estimation.alignment_estimate import AlignmentConfig
from ..core.estimation.odometry_belief import BeliefPrior
from ..core.estimation.sensors import PinholeCamera, RangeSensor, Sensor
from ..core.estimation.shadow_bias import ShadowBiasFilter
from ..core.planning.arm_pipeline import arm_receding_planner
from ..core.planning.receding import RecedingConfig, RecedingPlanner
from ..core.planning.sampling import PoseBounds
from ..core.planning.scenario import Scenario, load_scenario
from ..core.planning.settings import PlannerSettings
from .belief_input import BeliefTracker
from .frame_aligner import ALIGNMENT_MODES
from .msgs import CameraIntrinsics
from .params import check_no_unknown_overrides, declare_config

__all__ = [
    "CameraParams",
    "PlannerNodeConfig",
    "PlannerSetup",
    "PoseTolerance",
    "build_receding_planner",
    "camera_params",
    "declare_planner_settings",
    "declare_setup",
    "initial_map",
    "load_inputs",
    "load_landmarks",
    "make_belief_tracker",
    "make_sensor",
    "uses_shadow_filter",
]


@dataclass(frozen=True)
class CameraParams:
    """Pinhole intrinsics used when ``camera_info_source = "parameters"``."""

    fx: float = param_field(390.0, "Focal length x [px]", low=1.0, high=1e5)
    fy: float = param_field(390.0, "Focal length y [px]", low=1.0, high=1e5)
    cx: float = param_field(320.0, "Principal point x [px]", low=0.0, high=1e5)
    cy: float = param_field(240.0, "Principal point y [px]", low=0.0, high=1e5)
    width: int = param_field(640, "Image width [px]", low=1, high=100000)
    height: int = param_field(480, "Image height [px]", low=1, high=100000)
    noise_std: float = param_field(1.0, "Feature pixel noise std [px]", low=1e-6, high=100.0)

    def __post_init__(self) -> None:
        check_fields(self, "camera")


@dataclass(frozen=True)
class PoseTolerance:
    """How far the aligned estimate of the IMU pose may be from FK's before the planner refuses
    to plan (``max_pose_disagreement.*``): a wrong mount, a wrong static transform, drift."""

    position: float = param_field(
        0.05, "Largest distance between the estimated and the FK IMU position [m]", low=1e-4,
        high=10.0,
    )  # fmt: skip
    rotation: float = param_field(
        0.1, "Largest angle between the estimated and the FK IMU orientation [rad]", low=1e-4,
        high=3.2,
    )  # fmt: skip

    def __post_init__(self) -> None:
        check_fields(self, "max_pose_disagreement")


@dataclass(frozen=True)
class PlannerNodeConfig:
    """The node-only parameters of planner_node (the planner's own are :class:`PlannerSettings`)."""

    estimator_profile: str = param_field(
        None,
        "Which estimator feeds the belief (required): imu_ipp (full covariance topic), rovio "
        "(odometry + biases), openvins (odometry only)",
        choices=("imu_ipp", "rovio", "openvins"),
    )
    openvins_bias_source: str = param_field(
        "shadow_filter",
        "openvins: bias covariance from the prior, or from a shadow ESKF on /imu updated with the "
        "odometry positions",
        choices=("prior", "shadow_filter"),
    )
    shadow_position_std: float = param_field(
        0.005, "Shadow filter: floor of the position update noise [m]", low=1e-6, high=1.0
    )
    world_frame: str = param_field(
        "base_link", "Planning frame: the UR5 base frame the joint trajectories are meant in"
    )
    estimator_frame: str = param_field(
        "",
        "Frame of the estimator's odometry and landmarks; empty: the profile's (imu_ipp "
        "base_link, rovio world, openvins global)",
    )
    frame_alignment: str = param_field(
        "auto",
        "Pose of estimator_frame in world_frame: identity, static (alignment.translation, "
        "alignment.rpy), joint_state (estimated while the arm is still); auto: the profile's "
        "(imu_ipp identity, rovio and openvins joint_state)",
        choices=ALIGNMENT_MODES,
    )
    alignment: AlignmentConfig = dataclasses.field(default_factory=AlignmentConfig)
    max_pose_disagreement: PoseTolerance = dataclasses.field(default_factory=PoseTolerance)
    max_estimate_age: float = param_field(
        1.0, "An estimate older than this is stale and not planned from [s]", low=1e-3, high=3600.0
    )
    lead_time: float = param_field(
        3.0,
        "Plan the next stretch when the current one has this long left [s]",
        low=0.1,
        high=600.0,
    )
    start_tolerance: float = param_field(
        0.05,
        "Largest offset of a trajectory's first point from the joint state [rad]",
        low=1e-6,
        high=1.0,
    )
    tick_period: float = param_field(
        0.1, "How often the node checks whether to plan [s]", low=1e-3, high=10.0
    )
    warm_up: bool = param_field(
        True,
        "Plan one small stretch at start-up and discard it, so that the first real plan does not "
        "pay for compiling (first run on a machine, about a minute) or loading the kernels",
    )
    scenario_file: str = param_field(
        "", "Scenario YAML: IMU noise, extrinsics, pose bounds, prior (empty: config/scenario.yaml)"
    )
    arm_file: str = param_field("", "Arm YAML: mount, limits, obstacles (empty: config/arm.yaml)")
    map_source: str = param_field(
        "file", "Landmarks from a file or from /estimator/landmarks", choices=("file", "topic")
    )
    landmarks_file: str = param_field(
        "", "YAML with 'positions: [[x, y, z], ...]' in world_frame [m] (empty: the scenario's)"
    )
    sensor_model: str = param_field(
        "range", "Exteroceptive model the forecast simulates", choices=("range", "camera")
    )
    camera_info_source: str = param_field(
        "topic",
        "Camera intrinsics from CameraInfo or from camera.*",
        choices=("topic", "parameters"),
    )
    camera: CameraParams = dataclasses.field(default_factory=CameraParams)
    orientation_reference: str = param_field(
        "start",
        "Centre of the sampled orientations: the IMU orientation at the first plan, or the scenario's",
        choices=("start", "scenario"),
    )
    seed: int = param_field(0, "Seed of the planner's random generator", low=0, high=2**31 - 1)
    prior: BeliefPrior = dataclasses.field(default_factory=BeliefPrior)

    def __post_init__(self) -> None:
        check_fields(self)


def declare_planner_settings(node: Node) -> PlannerSettings:
    """Declare every :class:`PlannerSettings` leaf as a parameter (with a descriptor) and build it.

    ``Literal`` fields become string parameters restricted to their values. Unknown keys are not
    checked here (the node declares its own keys too and checks at the end).

    Raises:
        ConfigError: a wrong type, an out-of-range value or a value the dataclasses reject.
    """
    return declare_config(node, PlannerSettings, check_unknown=False)


def load_landmarks(path: str) -> Array:
    """Landmark positions ``(L, 3)`` [m] from a YAML file with ``positions: [[x, y, z], ...]``.

    Raises:
        ConfigError: unreadable file or a malformed list.
    """
    data = read_yaml(path)
    pts = np.array(
        data.get("positions", data.get("landmarks", {}).get("positions", [])), dtype=float
    )
    if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 1 or not np.all(np.isfinite(pts)):
        raise ConfigError(
            f"landmarks_file {path!r} must hold 'positions: [[x, y, z], ...]' (finite), got shape "
            f"{pts.shape}"
        )
    return pts


def load_inputs(cfg: PlannerNodeConfig) -> tuple[Scenario, ArmSettings]:
    """The scenario and arm settings named by the node's parameters (defaults: config/*.yaml)."""
    scenario = load_scenario(cfg.scenario_file or None)
    arm = load_arm_settings(cfg.arm_file or config_path("arm.yaml"))
    return scenario, arm


def initial_map(cfg: PlannerNodeConfig, scenario: Scenario) -> Array | None:
    """The landmarks ``(L, 3)`` [m] known at start-up: ``landmarks_file``'s or the scenario's with
    ``map_source = "file"``; ``None`` (wait for ``/estimator/landmarks``) with ``"topic"``."""
    if cfg.map_source != "file":
        return None
    return load_landmarks(cfg.landmarks_file) if cfg.landmarks_file else scenario.landmarks


def camera_params(cam: CameraIntrinsics, noise_std: float) -> CameraParams:
    """Pinhole parameters from a received CameraInfo (``K``; distortion ignored), with the
    configured pixel noise ``noise_std`` [px]."""
    K = cam.K
    return CameraParams(K[0, 0], K[1, 1], K[0, 2], K[1, 2], cam.width, cam.height, noise_std)


def make_belief_tracker(cfg: PlannerNodeConfig, scenario: Scenario) -> BeliefTracker:
    """The belief assembler of ``estimator_profile`` (with the shadow filter for ``openvins`` +
    ``openvins_bias_source = "shadow_filter"``, on the scenario's IMU noise)."""
    shadow = (
        ShadowBiasFilter(scenario.imu, cfg.prior, cfg.shadow_position_std)
        if uses_shadow_filter(cfg)
        else None
    )
    return BeliefTracker(cfg.estimator_profile, cfg.prior, shadow)


def uses_shadow_filter(cfg: PlannerNodeConfig) -> bool:
    """Whether the node runs the shadow bias filter on ``/imu`` (OpenVINS publishes no biases)."""
    return cfg.estimator_profile == "openvins" and cfg.openvins_bias_source == "shadow_filter"


def make_sensor(
    cfg: PlannerNodeConfig, scenario: Scenario, landmarks: Array, intrinsics: CameraParams | None
) -> Sensor:
    """The forecast's exteroceptive model over ``landmarks``."""
    if cfg.sensor_model == "range":
        return RangeSensor(
            landmarks, noise_std=scenario.range_noise_std, max_range=scenario.max_range
        )
    cam = intrinsics or cfg.camera
    return PinholeCamera(
        landmarks,
        fx=cam.fx,
        fy=cam.fy,
        cx=cam.cx,
        cy=cam.cy,
        width=cam.width,
        height=cam.height,
        noise_std=cam.noise_std,
    )


def build_receding_planner(
    settings: PlannerSettings,
    cfg: PlannerNodeConfig,
    scenario: Scenario,
    arm_settings: ArmSettings,
    sensor: Sensor,
    R_ref: Array | None = None,
    ur5: UR5 | None = None,
) -> tuple[RecedingPlanner, UR5]:
    """The whole ROS-free pipeline (module docstring).

    Args:
        settings: Planner settings.
        cfg: Node-only settings (timing, tolerance).
        scenario: IMU noise, extrinsics, pose bounds.
        arm_settings: The arm (mount, limits, obstacles, joint trajectory checks).
        sensor: The exteroceptive model the forecast simulates.
        R_ref: Centre of the sampled orientations ``R_WI`` (the scenario's when ``None``).
        ur5: An arm model to reuse (built from ``arm_settings`` when ``None``).
    """
    arm = UR5.from_config(arm_settings.arm) if ur5 is None else ur5
    b = scenario.bounds
    bounds = PoseBounds(
        b.lower, b.upper, b.R_ref if R_ref is None else so3.normalize_rotation(R_ref), b.max_angle
    )
    receding = RecedingConfig(lead_time=cfg.lead_time, start_tolerance=cfg.start_tolerance)
    args = (settings, arm_settings, arm, scenario.imu, sensor, scenario.extrinsics, bounds)
    return arm_receding_planner(*args, receding), arm


@dataclass(frozen=True)
class PlannerSetup:
    """Everything planner_node reads at start-up.

    Attributes:
        config: The node-only parameters.
        settings: The planner's parameters.
        scenario: IMU noise, extrinsics, pose bounds, default map (``scenario_file``).
        arm_settings: Mount, limits, obstacles, joint trajectory checks (``arm_file``).
        ur5: The arm model built from ``arm_settings``.
    """

    config: PlannerNodeConfig
    settings: PlannerSettings
    scenario: Scenario
    arm_settings: ArmSettings
    ur5: UR5

    def pipeline(
        self, landmarks: Array, intrinsics: CameraParams | None, q_start: Array
    ) -> RecedingPlanner | None:
        """:func:`build_receding_planner` once the map and the first joint state are known.

        The sampled orientations centre on the IMU orientation ``fk(q_start)`` with
        ``orientation_reference = "start"`` (the scenario's otherwise).

        Args:
            landmarks: The map ``(L, 3)`` [m] in ``world_frame``.
            intrinsics: Camera parameters (``None``: not yet known).
            q_start: The first joint state, (6,) [rad].

        Returns:
            The pipeline, or ``None`` while ``sensor_model = "camera"`` still waits for intrinsics.
        """
        cfg = self.config
        if cfg.sensor_model == "camera" and intrinsics is None:
            return None
        sensor = make_sensor(cfg, self.scenario, landmarks, intrinsics)
        R_ref = self.ur5.fk(q_start)[:3, :3] if cfg.orientation_reference == "start" else None
        args = (self.settings, cfg, self.scenario, self.arm_settings, sensor, R_ref, self.ur5)
        return build_receding_planner(*args)[0]

    def warm_up(self) -> None:
        """Plan one :data:`WARM_UP_NODES`-node stretch from the arm's ``home`` at rest with the
        scenario's prior and map, and discard it: every compiled kernel of a plan (forecast, GP,
        IK, joint rates, collision bounds) is compiled or loaded from numba's cache on the way,
        with the argument types of a real plan. Touches none of the node's state."""
        small = dataclasses.replace(
            self.settings,
            rrt_star=dataclasses.replace(self.settings.rrt_star, max_nodes=WARM_UP_NODES),
            greedy=dataclasses.replace(self.settings.greedy, duration=WARM_UP_GREEDY_S),
        )
        cfg = dataclasses.replace(self.config, sensor_model="range")  # the kernels are the same
        sensor = make_sensor(cfg, self.scenario, self.scenario.landmarks, None)
        R_home = self.ur5.fk(self.ur5.home)[:3, :3]  # sample around home, where the tree starts
        args = (small, cfg, self.scenario, self.arm_settings, sensor, R_home, self.ur5)
        receding = build_receding_planner(*args)[0]
        start = receding.start(0.0, self.ur5.home, 0.0, self.scenario.prior.covariance())
        # A tiny tree may find no stretch: its edges ran every kernel all the same.
        with contextlib.suppress(ImuIppError):
            receding.plan(start, np.random.default_rng(0))


WARM_UP_NODES = 6
"""Nodes of the warm-up tree: enough for accepted edges (forecast, conversion), about a second."""
WARM_UP_GREEDY_S = 2.0
"""[s] The warm-up plan of the greedy planner."""


def declare_setup(node: Node) -> PlannerSetup:
    """Declare all of planner_node's parameters (refusing unknown ones) and load its inputs.

    Raises:
        ConfigError: a missing, misspelt, mistyped or out-of-range parameter, or a bad file.
    """
    cfg = declare_config(node, PlannerNodeConfig, check_unknown=False)
    settings = declare_planner_settings(node)
    check_no_unknown_overrides(node)
    scenario, arm_settings = load_inputs(cfg)
    return PlannerSetup(cfg, settings, scenario, arm_settings, UR5.from_config(arm_settings.arm))
