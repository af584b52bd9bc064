"""The arm study's cell: the UR5, its HAP roadmap, the features on the board, the start, the cameras.

Everything here comes from ``config/arm.yaml`` (mount, camera extrinsics, the ``feature_board``
obstacle, limits, roadmap) and ``config/scenario.yaml`` (the planning box), plus the study's
camera and feature-map sections. :func:`arm_scene` builds the run-independent part once per
process; :func:`cameras` makes a run's two cameras: the *true* one (true feature positions, the
pixel noise) that simulates the images, and the *map* one (the run's feature map, its error folded
into the pixel noise, :func:`map_pixel_std`) that the filter and the forecast use alike.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..core import so3
from ..core.arm.config import ArmSettings, load_arm_settings
from ..core.arm.obstacles import Box
from ..core.arm.roadmap import Roadmap, load_or_build
from ..core.arm.ur5 import UR5
from ..core.checks import Array
from ..core.config import config_path
from ..core.errors import ConfigError, PlanningError
from ..core.estimation.sensors import PinholeCamera
from ..core.planning.sampling import PoseBounds, PoseSampler
from ..core.planning.scenario import load_scenario
from .arm_config import ArmStudyConfig, CameraConfig, FeatureMapConfig

__all__ = [
    "ArmScene",
    "arm_scene",
    "board_features",
    "cameras",
    "facing_rotation",
    "map_pixel_std",
    "roadmap_sampler",
]

BOARD = "feature_board"
"""The obstacle of ``arm.yaml`` whose face carries the features."""


@dataclass(frozen=True)
class ArmScene:
    """The run-independent part of the arm study.

    Attributes:
        arm_settings: ``arm.yaml``.
        ur5: The arm model.
        roadmap: The HAP roadmap (cached on disk).
        features: True feature positions on the board's face in ``base_link``, (F, 3) [m].
        board_centre: Centre of the board's face, (3,) [m].
        extrinsics: ``(c, R_IS)`` of the camera in the IMU frame (``arm.yaml`` ``T_imu_camera``).
        q_start: The start configuration, (6,) [rad].
        bounds: The sampled pose region: scenario.yaml's box, orientations within its
            ``max_angle`` of the start orientation (planner_node's ``orientation_reference: start``).
    """

    arm_settings: ArmSettings
    ur5: UR5
    roadmap: Roadmap
    features: Array
    board_centre: Array
    extrinsics: tuple[Array, Array]
    q_start: Array
    bounds: PoseBounds


def board_features(board: Box, cfg: FeatureMapConfig) -> tuple[Array, Array]:
    """A ``rows × cols`` grid of features on the board face that looks toward the base.

    The board's thinnest axis is its normal; the features lie on the face nearer ``base_link``'s
    origin, ``margin_m`` inside its edges.

    Returns:
        The features (rows · cols, 3) [m] and the face centre (3,) [m], in ``base_link``.

    Raises:
        ConfigError: when the margin leaves no room on the face.
    """
    R = so3.matrix_from_rpy(board.rpy)
    normal_axis = int(np.argmin(board.size))
    u_axis, v_axis = (a for a in range(3) if a != normal_axis)
    normal = R[:, normal_axis]
    side = -1.0 if normal @ board.center > 0 else 1.0  # the face toward the origin
    face = board.center + side * 0.5 * board.size[normal_axis] * normal
    half_u = 0.5 * board.size[u_axis] - cfg.margin_m
    half_v = 0.5 * board.size[v_axis] - cfg.margin_m
    if half_u < 0 or half_v < 0:
        raise ConfigError(
            f"features.margin_m = {cfg.margin_m} m leaves no room on the {BOARD} face of "
            f"{board.size[u_axis]:.3g} x {board.size[v_axis]:.3g} m"
        )
    u = np.linspace(-half_u, half_u, cfg.cols) if cfg.cols > 1 else np.zeros(1)
    v = np.linspace(-half_v, half_v, cfg.rows) if cfg.rows > 1 else np.zeros(1)
    uu, vv = np.meshgrid(u, v)
    points = face + uu.reshape(-1, 1) * R[:, u_axis] + vv.reshape(-1, 1) * R[:, v_axis]
    return points, face


def facing_rotation(p_camera: Array, target: Array, R_IS: Array) -> Array:
    """``R_WI`` whose camera (``R_WS = R_WI R_IS``) looks from ``p_camera`` at ``target`` with the
    image's y axis (down in the image) as close to the world's −z as possible."""
    z = np.asarray(target, dtype=np.float64) - p_camera
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 0.0, -1.0], z)
    x /= np.linalg.norm(x)
    R_WS = np.column_stack([x, np.cross(z, x), z])
    return R_WS @ R_IS.T


def _start_configuration(
    ur5: UR5, start: str, centre: Array, target: Array, extrinsics: tuple[Array, Array]
) -> Array:
    """The study's start (``study.start``): home, or the box centre looking at the board."""
    if start == "home":
        return np.array(ur5.home)
    R = facing_rotation(centre, target, extrinsics[1])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, centre
    q = np.asarray(ur5.ik(T, ur5.home))
    if ur5.in_collision(q):
        raise ConfigError(
            f"the board-facing start at {np.round(centre, 3).tolist()} m is in collision; use "
            "study.start: home"
        )
    return q


@functools.lru_cache(maxsize=2)
def arm_scene(arm_file: str, start: str, features: FeatureMapConfig) -> ArmScene:
    """The cell of ``arm_file`` (empty: ``config/arm.yaml``) with the study's ``start`` (cached per
    process: the UR5 model and the roadmap are shared by the runs a worker executes).

    Raises:
        ConfigError: when ``arm.yaml`` has no ``feature_board`` box, or the start is infeasible.
    """
    settings = load_arm_settings(arm_file or config_path("arm.yaml"))
    boards = [o for o in settings.arm.obstacles if o.name == BOARD and isinstance(o, Box)]
    if not boards:
        raise ConfigError(f"the arm study needs a box obstacle named {BOARD!r} in {arm_file!r}")
    points, face = board_features(boards[0], features)
    ur5 = UR5.from_config(settings.arm)
    T_ic = settings.arm.T_imu_camera
    extrinsics = (T_ic[:3, 3].copy(), T_ic[:3, :3].copy())
    box = load_scenario().bounds
    centre = 0.5 * (box.lower + box.upper)
    q_start = _start_configuration(ur5, start, centre, face, extrinsics)
    R_start = ur5.fk(q_start)[:3, :3]
    bounds = PoseBounds(box.lower, box.upper, so3.normalize_rotation(R_start), box.max_angle)
    roadmap = load_or_build(ur5, settings.roadmap)
    return ArmScene(settings, ur5, roadmap, points, face, extrinsics, q_start, bounds)


def roadmap_sampler(roadmap: Roadmap, bounds: PoseBounds) -> PoseSampler:
    """The HAP roadmap's sampler restricted to the planning region (rejection sampling).

    ``arm.yaml``'s roadmap spans the arm's whole joint box (most of its poses look away from the
    board, outside the orientation ball of the bounds); a branch toward one would end outside the
    region the next plan must start in. Only the roadmap's poses inside ``bounds`` are drawn.

    Raises:
        PlanningError: when a draw finds too few roadmap poses inside the bounds.
    """

    def sample(rng: np.random.Generator, n: int) -> tuple[Array, Array]:
        ps, Rs, found = [], [], 0
        for _ in range(_MAX_ROADMAP_ROUNDS):
            if found >= n:
                break
            p, R = roadmap.sample(rng, max(64, 32 * (n - found)))
            keep = bounds.contains(p, R)
            ps.append(p[keep])
            Rs.append(R[keep])
            found += int(keep.sum())
        if found < n:
            raise PlanningError(
                f"the roadmap has too few poses inside the planning bounds: {found} of {n} drawn"
            )
        return np.concatenate(ps)[:n], np.concatenate(Rs)[:n]

    return sample


_MAX_ROADMAP_ROUNDS = 20


def map_pixel_std(camera: CameraConfig, features: FeatureMapConfig, distance: float) -> float:
    """The pixel noise the filter and the forecast assume [px]: the tracking noise and the map
    error, ``sqrt(σ_px² + (f σ_map / d)²)`` with ``f`` the mean focal length and ``d`` the
    distance of the board's centre from the camera at the start [m] (a feature's map error moves
    its image by about ``f σ_map / d``). The map error is constant per feature, not white: a filter that treats it as
    white noise is the usual approximation, and the NEES of the study shows what it costs."""
    f = 0.5 * (camera.fx + camera.fy)
    return float(np.hypot(camera.noise_std, f * features.map_std_m / distance))


def _camera(points: Array, cfg: CameraConfig, noise_std: float) -> PinholeCamera:
    return PinholeCamera(
        points,
        fx=cfg.fx,
        fy=cfg.fy,
        cx=cfg.cx,
        cy=cfg.cy,
        width=cfg.width,
        height=cfg.height,
        noise_std=noise_std,
        min_depth=cfg.min_depth,
        max_depth=cfg.max_depth,
    )


def cameras(
    config: ArmStudyConfig, scene: ArmScene, map_error: Array
) -> tuple[PinholeCamera, PinholeCamera]:
    """A run's true camera (the images) and map camera (the filter's and the forecast's).

    Args:
        config: The study.
        scene: The cell.
        map_error: The run's error of each feature's map position, (F, 3) [m].
    """
    T = scene.ur5.fk_camera(scene.q_start)
    distance = float(np.linalg.norm(scene.board_centre - T[:3, 3]))
    std = map_pixel_std(config.camera, config.features, distance)
    true = _camera(scene.features, config.camera, config.camera.noise_std)
    return true, _camera(scene.features + map_error, config.camera, std)
