"""The arm's frame tree against the URDF's own numbers and Pinocchio's frame placements."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from imu_ipp_ros.core.arm.frame_tree import FrameTree, urdf_joints
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.errors import ConfigError, InputError


@pytest.fixture(scope="module")
def tree(arm: UR5) -> FrameTree:
    return FrameTree(arm)


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula (written out here, not Pinocchio's)."""
    k = axis / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    ex, ey, ez = np.eye(3)
    return _rot(ez, y) @ _rot(ey, p) @ _rot(ex, r)


def _urdf_origins(tree: FrameTree) -> dict[str, tuple[np.ndarray, np.ndarray | None]]:
    """child link -> (T_parent_joint at q = 0, joint axis or None), read from the URDF text."""
    out = {}
    for joint in ET.parse(tree.urdf).getroot().findall("joint"):
        origin = joint.find("origin")
        xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
        rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = _rpy(*rpy), xyz
        axis = joint.find("axis")
        ax = None if axis is None else np.array([float(v) for v in axis.get("xyz").split()])
        out[joint.find("child").get("link")] = (T, ax if joint.get("type") != "fixed" else None)
    return out


def test_the_tree_spans_every_urdf_link_and_the_sensor_frames(tree: FrameTree) -> None:
    """One root (``world``); every URDF link, ``tool0``, ``imu`` and ``camera`` is a frame, each
    child has exactly one parent and the parents come before their children."""
    links = {link.get("name") for link in ET.parse(tree.urdf).getroot().findall("link")}
    assert tree.root == "world"
    assert set(tree.frames) == links | {"imu", "camera"}
    edges = [(t.parent, t.child) for t in tree.static] + list(tree.moving_edges)
    assert len({c for _, c in edges}) == len(edges) == len(tree.frames) - 1
    order = {f: i for i, f in enumerate(tree.frames)}
    assert all(order[p] < order[c] for p, c in edges)
    assert ("tool0", "imu") in edges and ("imu", "camera") in edges


def test_moving_edges_are_the_urdf_origin_times_the_joint_rotation(tree: FrameTree) -> None:
    """Each revolute edge equals ``origin(xyz, rpy) Rot(axis, q_i)`` computed from the URDF's
    numbers with Rodrigues' formula, for random joint angles (to 1e-12)."""
    origins = _urdf_origins(tree)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-2 * np.pi, 2 * np.pi, (20, 6)):
        for i, edge in enumerate(tree.moving(q)):
            T0, axis = origins[edge.child]
            expected = T0.copy()
            expected[:3, :3] = T0[:3, :3] @ _rot(axis, q[i])
            np.testing.assert_allclose(edge.T, expected, atol=1e-12)


def test_fixed_urdf_edges_are_their_urdf_origins_and_sensor_edges_the_mount(
    tree: FrameTree, arm: UR5
) -> None:
    """Static edges from fixed joints equal the URDF origin; tool0 -> imu is the configured mount,
    imu -> camera the configured extrinsics."""
    origins = _urdf_origins(tree)
    for edge in tree.static:
        if edge.child == "imu":
            np.testing.assert_array_equal(edge.T, arm.mount)
        elif edge.child == "camera":
            np.testing.assert_array_equal(edge.T, arm.config.T_imu_camera)
        else:
            np.testing.assert_allclose(edge.T, origins[edge.child][0], atol=1e-10)


def test_composed_poses_equal_pinocchio_and_the_arm_fk(tree: FrameTree, arm: UR5) -> None:
    """Chaining the edges from the root gives Pinocchio's placement of every link and of tool0,
    and the arm's own ``fk`` (IMU) and ``fk_camera`` (to 1e-12)."""
    model = pin.buildModelFromUrdf(str(tree.urdf))  # an independent model: no sensor frames added
    data = model.createData()
    links = [f for f in tree.frames if model.existFrame(f)]
    rng = np.random.default_rng(4)
    for q in rng.uniform(-np.pi, np.pi, (20, 6)):
        pin.framesForwardKinematics(model, data, q)
        poses = tree.poses(q, (*links, "imu", "camera"))
        for k, link in enumerate(links):
            np.testing.assert_allclose(
                poses[k], data.oMf[model.getFrameId(link)].homogeneous, atol=1e-12
            )
        np.testing.assert_allclose(poses[-2], arm.fk(q), atol=1e-12)
        np.testing.assert_allclose(poses[-1], arm.fk_camera(q), atol=1e-12)


def test_bad_joint_angles_and_unknown_frames_are_refused(tree: FrameTree) -> None:
    """A wrong length or a NaN names ``q``; an unknown frame lists the frames there are."""
    with pytest.raises(InputError, match=r"q must be 6 finite joint angles \[rad\], got \[0.0\]"):
        tree.moving([0.0])
    with pytest.raises(InputError, match="q must be 6 finite"):
        tree.moving([0.0, np.nan, 0, 0, 0, 0])
    with pytest.raises(InputError, match=r"unknown frame 'flange'; frames: \['world', 'base_link'"):
        tree.poses(np.zeros(6), ("flange",))


def test_a_broken_urdf_is_a_config_error(tmp_path: Path) -> None:
    """Not XML, or a joint without a child link: a ConfigError naming the file."""
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><joint name='j' type='fixed'><parent link='a'/></joint></robot>")
    with pytest.raises(ConfigError, match=r"bad.urdf: joint 'j' lacks parent/child link"):
        urdf_joints(bad)
    bad.write_text("<robot")
    with pytest.raises(ConfigError, match="cannot read the URDF"):
        urdf_joints(bad)
