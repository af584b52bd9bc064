"""Frozen, validated configuration of the arm: mount, limits, obstacles, trajectories, roadmap.

``config/arm.yaml`` holds the values (with the reason for each); :func:`load_arm_settings` reads it.
Every dataclass validates itself in ``__post_init__`` and raises a ``ConfigError`` naming the
parameter, the bad value and the allowed range; a misspelt key is an error, not a silent default.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from imu_ipp_ros.core.errors import ConfigError, RotationError

from ..checks import Array, check_vector
from ..config import check_fields, check_keys, from_mapping, param_field, read_yaml
from .obstacles import Box, Obstacle, obstacle_from_dict

JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
"""The UR joint names in the order of the UR driver's ``/joint_states`` and joint trajectories."""

_TWO_PI = 2.0 * np.pi
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def check_se3(T: Any, name: str, tol: float = 1e-6) -> Array:
    """A read-only (4, 4) float64 copy of ``T`` after checking it is a rigid transform.

    Raises:
        ConfigError: wrong shape, non-finite entries, or a last row other than ``0 0 0 1``.
        RotationError: the rotation block is not orthonormal with determinant +1.
    """
    try:
        M = np.array(T, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be a 4x4 matrix, got {T!r}") from err
    if M.shape != (4, 4) or not np.all(np.isfinite(M)):
        raise ConfigError(f"{name} must be a finite 4x4 matrix, got shape {M.shape}: {T!r}")
    if np.abs(M[3] - _LAST_ROW).max() > tol:
        raise ConfigError(f"{name} last row must be [0, 0, 0, 1], got {M[3].tolist()}")
    R = M[:3, :3]
    ortho = float(np.abs(R.T @ R - np.eye(3)).max())
    det = float(np.linalg.det(R))
    if ortho > tol or abs(det - 1.0) > tol:
        raise RotationError(
            f"{name} rotation block must be orthonormal with det +1 (tol {tol}), got "
            f"max|R^T R - I| = {ortho:.3g}, det = {det:.6g}: {R.tolist()}"
        )
    M[3] = [0.0, 0.0, 0.0, 1.0]
    M.setflags(write=False)
    return M


@dataclass(frozen=True)
class JointLimits:
    """Joint position, velocity and acceleration limits.

    Attributes:
        lower: Lower position limits, (6,) [rad].
        upper: Upper position limits, (6,) [rad]; ``lower < upper``.
        velocity: Speed limit per joint, (6,) [rad/s].
        acceleration: Acceleration limit per joint, (6,) [rad/s^2].
    """

    lower: Array = field(
        default_factory=lambda: np.array([-_TWO_PI] * 2 + [-np.pi] + [-_TWO_PI] * 3)
    )
    upper: Array = field(default_factory=lambda: np.array([_TWO_PI] * 2 + [np.pi] + [_TWO_PI] * 3))
    velocity: Array = field(default_factory=lambda: np.full(6, np.pi))
    acceleration: Array = field(default_factory=lambda: np.full(6, 5.0))

    def __post_init__(self) -> None:
        for key in ("lower", "upper", "velocity", "acceleration"):
            raw = getattr(self, key)
            value = np.broadcast_to(np.asarray(raw, dtype=np.float64), (6,))
            object.__setattr__(self, key, check_vector(f"limits.{key}", value, 6))
        if np.any(self.lower >= self.upper):
            raise ConfigError(
                f"limits.lower must be < limits.upper per joint, got lower {self.lower.tolist()}, "
                f"upper {self.upper.tolist()}"
            )
        for key in ("velocity", "acceleration"):
            if np.any(getattr(self, key) <= 0.0):
                raise ConfigError(
                    f"limits.{key} must be > 0 per joint, got {getattr(self, key).tolist()}"
                )


@dataclass(frozen=True)
class ArmConfig:
    """The arm model's configuration.

    Attributes:
        T_tool0_imu: Pose of the IMU frame in ``tool0`` (the mount), (4, 4).
        T_imu_camera: Pose of the camera in the IMU frame (the extrinsics ``c``, ``R_IS``), (4, 4).
        payload: Collision box of the sensor and its bracket, in ``tool0`` (``None``: no payload).
        limits: Joint limits.
        collision_margin: Security margin added to every collision pair [m], >= 0.
        home: A collision-free reference configuration (roadmap seed, default IK seed), (6,) [rad].
        obstacles: Environment obstacles in ``base_link``.
    """

    T_tool0_imu: Array = field(default_factory=lambda: np.eye(4))
    T_imu_camera: Array = field(default_factory=lambda: np.eye(4))
    payload: Box | None = None
    limits: JointLimits = field(default_factory=JointLimits)
    collision_margin: float = 0.01
    home: Array = field(default_factory=lambda: np.array([0.0, -1.3, 1.6, -1.87, -1.5708, 0.0]))
    obstacles: tuple[Obstacle, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "T_tool0_imu", check_se3(self.T_tool0_imu, "mount.T_tool0_imu"))
        object.__setattr__(
            self, "T_imu_camera", check_se3(self.T_imu_camera, "camera.T_imu_camera")
        )
        margin = float(self.collision_margin)
        if not np.isfinite(margin) or margin < 0.0:
            raise ConfigError(f"collision_margin must be >= 0 [m], got {self.collision_margin!r}")
        object.__setattr__(self, "collision_margin", margin)
        home = check_vector("home", self.home, 6)
        if np.any(home < self.limits.lower) or np.any(home > self.limits.upper):
            raise ConfigError(f"home must lie inside the joint limits, got {home.tolist()}")
        object.__setattr__(self, "home", home)
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        names = [o.name for o in self.obstacles]
        if len(set(names)) != len(names):
            raise ConfigError(f"obstacle names must be unique, got {names}")


@dataclass(frozen=True)
class JointTrajectoryConfig:
    """How SE(3) trajectories become joint trajectories.

    Attributes:
        max_jump: Largest allowed change of any joint between consecutive samples [rad].
        substeps: Points per interval where the joint spline's limits are checked (>= 1).
        collision_step: Largest joint step between consecutive collision-checked configurations
            along the joint spline [rad] (extra checks only where the arm moves more).
        retime: Slow the trajectory down (uniform time scaling) instead of rejecting it when
            velocity or acceleration limits are exceeded.
        max_time_scale: Largest allowed slow-down factor when retiming (>= 1).
        singular_cond: Jacobian condition number above which a sample counts as singular.
    """

    max_jump: float = param_field(
        0.5, "Largest change of any joint between samples [rad]", low=0.0, low_open=True
    )
    substeps: int = param_field(4, "Points per interval where limits are checked", low=1)
    collision_step: float = param_field(
        0.05, "Largest joint step between collision checks [rad]", low=0.0, low_open=True
    )
    retime: bool = param_field(False, "Slow down instead of rejecting a limit violation")
    max_time_scale: float = param_field(3.0, "Largest slow-down factor when retiming", low=1.0)
    singular_cond: float = param_field(
        1e6, "Jacobian condition number above which a sample is singular", low=1.0, low_open=True
    )

    def __post_init__(self) -> None:
        check_fields(self, "joint_trajectory")


@dataclass(frozen=True)
class RoadmapConfig:
    """The HAP-style roadmap (Sukkar et al. 2022) of sensor poses.

    Attributes:
        n_vertices: Collision-free sampled poses before pruning to the largest component.
        k: Nearest neighbours (in SE(3)) tried per vertex.
        rotation_weight: Length that one radian of rotation counts as in the task distance
            ``d_x = sqrt(|dp|^2 + (w |dtheta|)^2)`` [m/rad].
        scale: Joint-per-task distance scale ``lambda`` [rad/m]; ``None`` fits it as the median
            ratio over the candidate neighbour pairs.
        distortion: Allowed additive distortion ``|d_q - lambda d_x| <= epsilon`` [rad].
        edge_checks: Interpolated configurations collision-checked along each edge (>= 1).
        q_lower: Lower corner of the joint box configurations are drawn from, (6,) [rad].
        q_upper: Upper corner of that box, (6,) [rad].
        workspace_lower: Lower corner of the box the sensor position must lie in, (3,) [m].
        workspace_upper: Upper corner of that box, (3,) [m].
        position_noise: Std of the position perturbation of sampled poses [m], >= 0.
        rotation_noise: Std of the rotation perturbation of sampled poses [rad], >= 0.
        edge_fraction: Share of samples drawn along edges instead of at vertices, in [0, 1].
        seed: Seed of the build's random generator (the cache key includes it).
        cache_dir: Folder of cached roadmaps (``None``: ``$XDG_CACHE_HOME/imu_ipp_ros``).
    """

    n_vertices: int = param_field(2000, "Collision-free sampled poses before pruning", low=2)
    k: int = param_field(10, "Nearest neighbours tried per vertex", low=1)
    rotation_weight: float = param_field(
        0.4, "Length one radian counts as in the task distance [m/rad]", low=0.0, low_open=True
    )
    scale: float | None = param_field(
        None, "Joint-per-task distance scale [rad/m] (None: fitted)", low=0.0, low_open=True
    )
    distortion: float = param_field(
        0.5, "Allowed additive distortion |d_q - lambda d_x| [rad]", low=0.0, low_open=True
    )
    edge_checks: int = param_field(3, "Collision-checked configurations per edge", low=1)
    q_lower: Array = field(
        default_factory=lambda: np.array([-np.pi, -np.pi, -np.pi, -np.pi, -np.pi, -np.pi])
    )
    q_upper: Array = field(
        default_factory=lambda: np.array([np.pi, 0.0, np.pi, np.pi, np.pi, np.pi])
    )
    workspace_lower: Array = field(default_factory=lambda: np.array([-0.8, -0.8, 0.05]))
    workspace_upper: Array = field(default_factory=lambda: np.array([0.8, 0.8, 0.9]))
    position_noise: float = param_field(
        0.01, "Std of the sampled poses' position noise [m]", low=0.0
    )
    rotation_noise: float = param_field(
        0.02, "Std of the sampled poses' rotation noise [rad]", low=0.0
    )
    edge_fraction: float = param_field(0.5, "Share of samples drawn along edges", low=0.0, high=1.0)
    seed: int = param_field(0, "Seed of the build's random generator")
    cache_dir: str | None = param_field(None, "Folder of cached roadmaps (None: the user cache)")

    def __post_init__(self) -> None:
        check_fields(self, "roadmap")
        for lo, hi, size in (("q_lower", "q_upper", 6), ("workspace_lower", "workspace_upper", 3)):
            a = check_vector(f"roadmap.{lo}", getattr(self, lo), size)
            b = check_vector(f"roadmap.{hi}", getattr(self, hi), size)
            if np.any(a >= b):
                raise ConfigError(
                    f"roadmap.{lo} must be < roadmap.{hi} per entry, got {a.tolist()} and "
                    f"{b.tolist()}"
                )
            object.__setattr__(self, lo, a)
            object.__setattr__(self, hi, b)

    def fingerprint(self) -> dict[str, Any]:
        """The fields that change the built roadmap (everything but ``cache_dir``), JSON-ready."""
        out: dict[str, Any] = {}
        for f in fields(self):
            if f.name == "cache_dir":
                continue
            value = getattr(self, f.name)
            out[f.name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out


@dataclass(frozen=True)
class ArmSettings:
    """Everything ``config/arm.yaml`` holds."""

    arm: ArmConfig
    joint_trajectory: JointTrajectoryConfig
    roadmap: RoadmapConfig


def _section(data: Mapping[str, Any], key: str, allowed: set[str]) -> dict[str, Any]:
    section = data.get(key) or {}
    if not isinstance(section, Mapping):
        raise ConfigError(f"{key} must be a mapping, got {section!r}")
    check_keys(section, allowed, key)
    return dict(section)


_SECTIONS = {"mount", "camera", "payload", "limits", "collision_margin", "home", "obstacles",
             "joint_trajectory", "roadmap"}  # fmt: skip


def settings_from_dict(data: Mapping[str, Any]) -> ArmSettings:
    """Build the settings from the parsed YAML mapping (see ``config/arm.yaml``).

    Raises:
        ConfigError: an unknown key (named with its section, the closest valid key and the valid
            ones), or an invalid value.
    """
    check_keys(data, _SECTIONS)
    mount = _section(data, "mount", {"T_tool0_imu"})
    camera = _section(data, "camera", {"T_imu_camera"})
    payload = None
    if data.get("payload") is not None:
        spec = _section(data, "payload", {f.name for f in fields(Box)} - {"name"})
        payload = from_mapping(Box, {**spec, "name": "payload"}, "payload")
    obstacles = data.get("obstacles") or {}
    if not isinstance(obstacles, Mapping):
        raise ConfigError(f"obstacles must be a mapping name -> spec, got {obstacles!r}")
    arm_kwargs: dict[str, Any] = {
        "limits": from_mapping(JointLimits, data.get("limits"), "limits"),
        "payload": payload,
        "obstacles": tuple(obstacle_from_dict(str(k), v) for k, v in obstacles.items()),
        **mount,
        **camera,
    }
    for key in ("collision_margin", "home"):
        if key in data:
            arm_kwargs[key] = data[key]
    return ArmSettings(
        arm=ArmConfig(**arm_kwargs),
        joint_trajectory=from_mapping(
            JointTrajectoryConfig, data.get("joint_trajectory"), "joint_trajectory"
        ),
        roadmap=from_mapping(RoadmapConfig, data.get("roadmap"), "roadmap"),
    )


def load_arm_settings(path: str | Path) -> ArmSettings:
    """Read and validate an arm YAML file (``config/arm.yaml``).

    Raises:
        ConfigError: the file is missing, not YAML, or holds an invalid or unknown value.
    """
    data = read_yaml(path)
    try:
        return settings_from_dict(data)
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from err
