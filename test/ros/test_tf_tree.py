"""/tf, /tf_static and /robot_description bytes: equal to the reference encoder, FK-exact."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState

from imu_ipp_ros.core.arm.config import JOINT_NAMES, load_arm_settings
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.errors import BagError
from imu_ipp_ros.ros import tf_tree
from imu_ipp_ros.ros.tf_tree import TF_TYPE, TfEncoder, encode_string, robot_description

STORE = get_typestore(Stores.ROS2_JAZZY)
ARM_YAML = Path(__file__).resolve().parents[2] / "config" / "arm.yaml"


@pytest.fixture(scope="module")
def arm() -> UR5:
    return UR5.from_config(load_arm_settings(ARM_YAML).arm)


@pytest.fixture(scope="module")
def encoder(arm: UR5) -> TfEncoder:
    return TfEncoder(arm)


def transform_matrix(t: object) -> np.ndarray:
    """The (4, 4) pose of a decoded ``geometry_msgs/TransformStamped``."""
    tr, r = t.transform.translation, t.transform.rotation  # type: ignore[attr-defined]
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
    T[:3, 3] = [tr.x, tr.y, tr.z]
    return T


def test_hand_written_cdr_is_byte_identical_to_rosbags_serializer(encoder: TfEncoder) -> None:
    """The field-by-field TFMessage encoding equals rosbags' generated serializer on the same
    message (frame ids of different lengths exercise the alignment), and decodes back."""
    q = np.array([0.3, -1.2, 1.1, -0.4, 0.8, 2.9])
    data = encoder.moving(q, 12_345_678_901)
    msg = STORE.deserialize_cdr(data, TF_TYPE)
    assert bytes(STORE.serialize_cdr(msg, TF_TYPE)) == data
    stamps = {(t.header.stamp.sec, t.header.stamp.nanosec) for t in msg.transforms}
    assert stamps == {(12, 345_678_901)}
    for t, edge in zip(msg.transforms, encoder.tree.moving(q), strict=True):
        assert (t.header.frame_id, t.child_frame_id) == (edge.parent, edge.child)
        np.testing.assert_allclose(transform_matrix(t), edge.T, atol=1e-12)
    static = STORE.deserialize_cdr(encoder.static(), TF_TYPE)
    assert bytes(STORE.serialize_cdr(static, TF_TYPE)) == encoder.static()
    assert [(t.header.frame_id, t.child_frame_id) for t in static.transforms] == [
        (e.parent, e.child) for e in encoder.tree.static
    ]


def test_quaternions_match_scipy_including_half_turns() -> None:
    """Shepperd's method against scipy for random rotations and rotations by pi about each axis
    (where the trace branch fails); unit norm, w >= 0."""
    rng = np.random.default_rng(5)
    Rs = list(Rotation.random(200, random_state=rng).as_matrix())
    Rs += [Rotation.from_rotvec(np.pi * a).as_matrix() for a in np.eye(3)]
    Rs += [Rotation.from_rotvec((np.pi - 1e-9) * np.array([1.0, 1.0, 0]) / np.sqrt(2)).as_matrix()]
    for R in Rs:
        q = np.array(tf_tree._quaternion(R.tolist()))
        assert abs(np.linalg.norm(q) - 1) < 1e-12 and q[3] >= 0
        np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(), R, atol=1e-12)


def test_joint_states_in_any_order_give_the_fk_of_their_angles(encoder: TfEncoder) -> None:
    """A JointState (rclpy-serialized, joints shuffled) becomes the revolute edges at its angles,
    stamped with its stamp."""
    q = np.array([0.1, -1.0, 1.4, -1.9, -1.5, 0.7])
    order = [3, 0, 5, 1, 4, 2]
    msg = JointState(name=[JOINT_NAMES[i] for i in order], position=q[order].tolist())
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 250_000_000
    tf = STORE.deserialize_cdr(encoder.from_joint_state(serialize_message(msg)), TF_TYPE)
    assert {(t.header.stamp.sec, t.header.stamp.nanosec) for t in tf.transforms} == {(7, 250e6)}
    for t, edge in zip(tf.transforms, encoder.tree.moving(q), strict=True):
        np.testing.assert_allclose(transform_matrix(t), edge.T, atol=1e-12)


def test_a_joint_state_missing_a_joint_or_not_decoding_is_a_bag_error(encoder: TfEncoder) -> None:
    """The missing joint is named; bytes that are no JointState say so."""
    msg = JointState(name=list(JOINT_NAMES[:5]), position=[0.0] * 5)
    with pytest.raises(BagError, match=r"joint state lacks \['wrist_3_joint'\]"):
        encoder.from_joint_state(serialize_message(msg))
    with pytest.raises(BagError, match="joint state does not decode"):
        encoder.from_joint_state(b"\x00\x01\x00\x00\xff")


def test_robot_description_frames_are_the_tf_tree_and_meshes_resolve(
    arm: UR5, encoder: TfEncoder
) -> None:
    """The URDF's links are exactly the TF tree's frames; every mesh is a file:// URI of an
    existing file; the added imu and camera joints carry the configured transforms; the String
    message decodes to the text."""
    text = robot_description(arm)
    root = ET.fromstring(text)
    assert {link.get("name") for link in root.findall("link")} == set(encoder.tree.frames)
    meshes = [m.get("filename") for m in root.iter("mesh")]
    assert len(meshes) >= 14  # visual and collision mesh of every UR5 link
    for uri in meshes:
        parsed = urlparse(uri)
        assert parsed.scheme == "file" and Path(unquote(parsed.path)).is_file(), uri
    joints = {j.find("child").get("link"): j for j in root.findall("joint")}
    for child, expected in (("imu", arm.mount), ("camera", arm.config.T_imu_camera)):
        origin = joints[child].find("origin")
        T = np.eye(4)
        rpy = [float(v) for v in origin.get("rpy").split()]
        T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()  # URDF: fixed-axis x, y, z
        T[:3, 3] = [float(v) for v in origin.get("xyz").split()]
        np.testing.assert_allclose(T, expected, atol=1e-12)
    assert STORE.deserialize_cdr(encode_string(text), "std_msgs/msg/String").data == text
