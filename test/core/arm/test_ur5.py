"""UR5 model: FK against Pinocchio and the published DH table, IK round trips, collisions, errors."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from imu_ipp_ros.core.arm.config import ArmSettings, load_arm_settings, settings_from_dict
from imu_ipp_ros.core.arm.description import find_ur_description
from imu_ipp_ros.core.arm.obstacles import Box, Cylinder, HalfSpace, obstacle_from_dict
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.errors import ConfigError, KinematicsError, RotationError

# The UR5's published DH parameters (Universal Robots).
DH_D = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823]
DH_A = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0]
DH_ALPHA = [np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0]


def dh_flange(q: np.ndarray) -> np.ndarray:
    """Standard DH forward kinematics, UR base frame -> flange (4, 4)."""
    T = np.eye(4)
    for theta, d, a, alpha in zip(q, DH_D, DH_A, DH_ALPHA, strict=True):
        ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0.0, sa, ca, d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return T


def pose(p: np.ndarray, R: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def rotation_error(R1: np.ndarray, R2: np.ndarray) -> float:
    return float(np.linalg.norm(pin.log3(R1.T @ R2)))


def test_fk_equals_pinocchio_tool0_placement_composed_with_the_mount(arm: UR5) -> None:
    """fk(q) is Pinocchio's own tool0 placement (fresh model from the URDF) times the mount."""
    model = pin.buildModelFromUrdf(str(find_ur_description() / "urdf/ur5_robot.urdf"))
    data = model.createData()
    tool0 = model.getFrameId("tool0")
    rng = np.random.default_rng(0)
    for q in rng.uniform(arm.lower, arm.upper, (50, 6)):
        pin.framesForwardKinematics(model, data, q)
        expected = data.oMf[tool0].homogeneous @ arm.mount
        np.testing.assert_allclose(arm.fk(q), expected, atol=1e-12)


def test_fk_matches_the_published_dh_parameters(arm: UR5) -> None:
    """base_link -> IMU equals Rz(pi) (base_link -> UR base) . DH(q) . mount."""
    Rz_pi = np.diag([-1.0, -1.0, 1.0, 1.0])
    rng = np.random.default_rng(1)
    for q in rng.uniform(arm.lower, arm.upper, (50, 6)):
        np.testing.assert_allclose(arm.fk(q), Rz_pi @ dh_flange(q) @ arm.mount, atol=1e-9)


def test_jacobian_matches_finite_differences_of_fk(arm: UR5, q_high: np.ndarray) -> None:
    """J(q) qdot gives the IMU's linear and angular velocity in base_link (central differences)."""
    qdot = np.array([0.3, -0.2, 0.5, 0.1, -0.4, 0.7])
    eps = 1e-6
    Tp, Tm = arm.fk(q_high + eps * qdot), arm.fk(q_high - eps * qdot)
    v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
    omega_W = pin.log3(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * eps)
    np.testing.assert_allclose(arm.jacobian(q_high) @ qdot, np.r_[v, omega_W], atol=1e-7)


def test_acceleration_drift_matches_second_differences_of_fk(arm: UR5, q_high: np.ndarray) -> None:
    """J qddot + Jdot qdot is the IMU's classical acceleration along q(t) = q0 + qd t + qdd t^2/2."""
    qd = np.array([0.4, -0.3, 0.6, 0.2, -0.5, 0.8])
    qdd = np.array([0.5, 0.2, -0.4, 0.3, 0.1, -0.6])
    h = 1e-4

    def T_at(t: float) -> np.ndarray:
        return arm.fk(q_high + qd * t + 0.5 * qdd * t**2)

    T0, Tp, Tm = T_at(0.0), T_at(h), T_at(-h)
    a = (Tp[:3, 3] - 2 * T0[:3, 3] + Tm[:3, 3]) / h**2
    w_p = pin.log3(T_at(2 * h)[:3, :3] @ T0[:3, :3].T) / (2 * h)
    w_m = pin.log3(T0[:3, :3] @ T_at(-2 * h)[:3, :3].T) / (2 * h)
    alpha = (w_p - w_m) / (2 * h)
    model = arm.jacobian(q_high) @ qdd + arm.acceleration_drift(q_high, qd)
    np.testing.assert_allclose(model, np.r_[a, alpha], atol=1e-4)


def test_ik_round_trip_recovers_random_reachable_poses(arm: UR5, free_q: np.ndarray) -> None:
    """FK(IK(T)) = T within 1e-6 m and 1e-6 rad for >= 99 % of poses FK(random free q)."""
    good = 0
    for q in free_q:
        T = arm.fk(q)
        qi = arm.ik(T)
        dp = np.linalg.norm(arm.fk(qi)[:3, 3] - T[:3, 3])
        good += dp < 1e-6 and rotation_error(arm.fk(qi)[:3, :3], T[:3, :3]) < 1e-6
    assert good >= 0.99 * len(free_q)


def test_ik_solutions_lie_inside_the_limits_and_are_collision_free(
    arm: UR5, free_q: np.ndarray
) -> None:
    """Every returned configuration is inside the joint limits and passes the collision check."""
    rng = np.random.default_rng(3)
    for q in free_q[:100]:
        qi = arm.ik(arm.fk(q), rng.uniform(arm.lower, arm.upper))
        assert np.all(qi >= arm.lower) and np.all(qi <= arm.upper)
        assert not arm.in_collision(qi)


def test_ik_returns_the_solution_nearest_the_seed(arm: UR5, free_q: np.ndarray) -> None:
    """Seeded 0.02 rad from the configuration q that made the pose, IK is never farther from the
    seed than q, and gives q itself except near singularities (two branches closer than the noise).
    """
    rng = np.random.default_rng(4)
    same = 0
    for q in free_q[:100]:
        seed = q + rng.normal(0, 0.02, 6)
        qi = arm.ik(arm.fk(q), seed)
        assert np.linalg.norm(qi - seed) <= np.linalg.norm(q - seed) + 1e-9
        same += bool(np.allclose(qi, q, atol=1e-7))
    assert same >= 95


def test_ik_on_an_unreachable_pose_says_how_far_outside_it_is(bare_arm: UR5) -> None:
    """A flange pose 2 m straight up (identity mount) is refused with its distance beyond reach.

    Its wrist centre (2 - d6 up) is 2 - d6 - d1 from the shoulder, which reaches |a2| + |a3| + d5.
    """
    T = pose(np.array([0.0, 0.0, 2.0]), np.eye(3))
    with pytest.raises(KinematicsError, match=r"unreachable: \d+\.\d+ m outside") as info:
        bare_arm.ik(T)
    outside = float(re.search(r"(\d+\.\d+) m outside", str(info.value)).group(1))  # type: ignore[union-attr]
    assert outside == pytest.approx(2.0 - 0.0823 - 0.089159 - (0.425 + 0.39225 + 0.09465), abs=1e-4)


def test_ik_reports_when_every_solution_violates_the_joint_limits(free_q: np.ndarray) -> None:
    """With the shoulder pan confined to [0, 0.1] rad, a pose made at pan 2 rad is refused."""
    from imu_ipp_ros.core.arm.config import JointLimits

    limits = JointLimits(
        lower=[0.0, -6.28, -3.14, -6.28, -6.28, -6.28], upper=[0.1, 6.28, 3.14, 6.28, 6.28, 6.28]
    )
    narrow = UR5(limits=limits, home=[0.05, -1.3, 1.6, -1.87, -1.57, 0.0])
    q = np.array([2.0, -1.3, 1.6, -1.87, -1.57, 0.0])
    with pytest.raises(KinematicsError, match="violate the joint limits"):
        narrow.ik(narrow.fk(q))


def test_ik_rejects_a_target_that_is_not_a_rigid_transform(arm: UR5, q_high: np.ndarray) -> None:
    """A scaled rotation block is refused with a RotationError naming T_target."""
    T = arm.fk(q_high)
    T[:3, :3] *= 1.1
    with pytest.raises(RotationError, match="T_target rotation block must be orthonormal"):
        arm.ik(T)


def test_collision_check_flags_the_table_self_contact_and_passes_home(arm: UR5) -> None:
    """Home is free; the tool pushed into the table and the folded elbow both collide."""
    assert not arm.in_collision(arm.home)
    into_table = np.array([0.0, -0.3, 1.6, -1.87, -1.5708, 0.0])
    assert arm.in_collision(into_table)
    assert any("table" in pair for pair in arm.colliding_pairs(into_table))
    folded = np.array([0.0, -1.57, 3.1, 0.0, 0.0, 0.0])
    assert arm.in_collision(folded)
    assert any("table" not in pair for pair in arm.colliding_pairs(folded))
    assert arm.first_collision(np.stack([arm.home, arm.home, into_table, folded])) == 2
    assert arm.first_collision(np.stack([arm.home, arm.home])) is None


def test_limits_are_the_ur5_values(arm: UR5) -> None:
    """±2π (elbow ±π), π rad/s, 5 rad/s^2, and the six UR joint names in driver order."""
    np.testing.assert_allclose(arm.upper, [2 * np.pi] * 2 + [np.pi] + [2 * np.pi] * 3)
    np.testing.assert_allclose(arm.lower, -arm.upper)
    np.testing.assert_allclose(arm.velocity_limit, np.pi)
    np.testing.assert_allclose(arm.acceleration_limit, 5.0)
    assert arm.joint_names == (
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    )


def test_srdf_adjacent_pairs_are_not_checked(bare_arm: UR5) -> None:
    """No collision pair joins two links the SRDF disables (e.g. upper arm and forearm)."""
    objs = bare_arm.geom.geometryObjects
    pairs = {
        frozenset((objs[p.first].name, objs[p.second].name)) for p in bare_arm.geom.collisionPairs
    }
    assert frozenset(("upper_arm_link_0", "forearm_link_0")) not in pairs
    assert frozenset(("base_link_0", "shoulder_link_0")) not in pairs
    assert frozenset(("base_link_0", "forearm_link_0")) in pairs


def test_missing_urdf_error_names_the_package_and_the_path_searched(tmp_path: Path) -> None:
    """A description folder without the URDF, or an absent package, is a ConfigError saying where."""
    with pytest.raises(ConfigError, match=rf"example-robot-data.*{re.escape(str(tmp_path))}"):
        UR5(description_dir=tmp_path)
    with pytest.raises(ConfigError, match="package 'no-such-robot-data' is not installed"):
        find_ur_description("no-such-robot-data")


def test_mount_that_is_not_se3_is_rejected_with_its_value() -> None:
    """Non-orthonormal, reflected, and bad-last-row mounts each raise a clear error."""
    skewed = np.eye(4)
    skewed[0, 1] = 0.2
    with pytest.raises(RotationError, match=r"mount.T_tool0_imu rotation block.*max\|R\^T R - I\|"):
        UR5(skewed)
    reflected = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(RotationError, match=r"det = -1"):
        UR5(reflected)
    bad_row = np.eye(4)
    bad_row[3, 0] = 1.0
    with pytest.raises(ConfigError, match=r"last row must be \[0, 0, 0, 1\], got \[1.0"):
        UR5(bad_row)


def test_obstacles_with_negative_sizes_are_rejected() -> None:
    """Negative box edges and cylinder radii raise ConfigErrors naming the obstacle and field."""
    with pytest.raises(ConfigError, match=r"obstacles.crate.size must be positive.*-0.2"):
        Box("crate", [0.3, -0.2, 0.1], [0.5, 0.0, 0.2])
    with pytest.raises(ConfigError, match=r"obstacles.cable.radius must be > 0 \[m\], got -0.05"):
        Cylinder("cable", -0.05, 0.5, [0.0, 0.0, 0.0])
    with pytest.raises(ConfigError, match=r"obstacles\.floor\.normal must be non-zero"):
        HalfSpace("floor", [0.0, 0.0, 0.0], 0.0)
    with pytest.raises(ConfigError, match=r"obstacles.x.type must be one of"):
        obstacle_from_dict("x", {"type": "sphere", "radius": 1.0})
    with pytest.raises(ConfigError, match=r"obstacles.x has unknown keys \['colour'\]"):
        obstacle_from_dict(
            "x", {"type": "box", "size": [1, 1, 1], "center": [0, 0, 0], "colour": 1}
        )


def test_arm_yaml_loads_and_rejects_misspelt_keys(settings: ArmSettings, tmp_path: Path) -> None:
    """config/arm.yaml loads into validated settings; an unknown key is an error, not a default."""
    assert {o.name for o in settings.arm.obstacles} >= {"table", "camera_cable"}
    with pytest.raises(
        ConfigError, match=r"unknown key 'roadmap.n_vertex' \(did you mean 'n_vertices'\?\)"
    ):
        settings_from_dict({"roadmap": {"n_vertex": 10}})
    path = tmp_path / "arm.yaml"
    path.write_text("mount: [1, 2\n")
    with pytest.raises(ConfigError, match="is not valid YAML"):
        load_arm_settings(path)


def test_arm_with_configured_obstacles_keeps_home_free_and_cache_key_tracks_config(
    settings: ArmSettings,
) -> None:
    """The configured home is collision-free, and moving an obstacle changes the arm fingerprint."""
    a = UR5.from_config(settings.arm)
    moved = UR5(
        settings.arm.T_tool0_imu,
        [Box("crate", [0.2, 0.2, 0.2], [0.5, 0.5, 0.1])],
        payload=settings.arm.payload,
    )
    assert not a.in_collision(a.home)
    assert a.fingerprint != moved.fingerprint


def test_bad_ignore_links_and_colliding_home_are_config_errors(settings: ArmSettings) -> None:
    """A misspelt link in ignore_links and a home inside an obstacle are refused at build time."""
    typo = HalfSpace("table", [0, 0, 1], 0.0, ignore_links=("base_lnk",))
    with pytest.raises(
        ConfigError, match=r"obstacles.table.ignore_links has unknown links \['base_lnk'\]"
    ):
        UR5(obstacles=[typo])
    crate = Box("crate", [0.3, 0.3, 0.3], UR5().fk(UR5().home)[:3, 3])
    with pytest.raises(ConfigError, match=r"home \[.*\] is in collision: .*crate"):
        UR5(obstacles=[crate])


def test_camera_frame_is_the_imu_frame_composed_with_the_extrinsics(
    arm: UR5, q_high: np.ndarray
) -> None:
    """fk_camera(q) = fk(q) T_imu_camera."""
    np.testing.assert_allclose(
        arm.fk_camera(q_high), arm.fk(q_high) @ arm.config.T_imu_camera, atol=1e-12
    )
