"""``/tf``, ``/tf_static`` and ``/robot_description`` of the arm, serialized for a recording.

What ``robot_state_publisher`` publishes for the UR5 carrying the sensor, made from the arm's
:class:`~imu_ipp_ros.core.arm.frame_tree.FrameTree`: the URDF (``std_msgs/String``), the fixed
edges once (``tf2_msgs/TFMessage`` on ``/tf_static``), and for every ``sensor_msgs/JointState``
the six revolute edges stamped with the joint state's own stamp (``/tf``).

The ROS 2 wheels this package runs on carry no ``tf2_msgs``, so nothing here publishes over DDS:
messages are CDR bytes made with rosbags' Jazzy typestore, whose ``tf2_msgs/msg/TFMessage`` is
generated from the ROS IDL (``geometry_msgs/TransformStamped[] transforms``), and its ``ros2msg``
text is the schema written to MCAP. :class:`~imu_ipp_ros.ros.mcap_recorder.McapRecorder` writes
them beside the recorded topics.

Mesh URIs: the example-robot-data URDF names its meshes ``package://example-robot-data/...``,
which a viewer resolves only with that package on its package path; :func:`robot_description`
rewrites them to ``file://`` URIs of the installed meshes, which Foxglove's desktop app and RViz
open as they are on the machine that wrote the recording.
"""

from __future__ import annotations

import math
import struct
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.arm.config import JOINT_NAMES
from ..core.arm.description import URDF_NAME
from ..core.arm.frame_tree import CAMERA_FRAME, FLANGE_FRAME, IMU_FRAME, FrameTransform, FrameTree
from ..core.arm.ur5 import UR5
from ..core.checks import Array
from ..core.errors import BagError
from . import topics

if TYPE_CHECKING:
    from .mcap_recorder import McapRecorder

__all__ = [
    "STRING_TYPE",
    "TF_TYPE",
    "TfEncoder",
    "encode_string",
    "encode_tf",
    "record_robot",
    "robot_description",
    "schema_text",
]

TF_TYPE = "tf2_msgs/msg/TFMessage"
STRING_TYPE = "std_msgs/msg/String"
_PACKAGE_PREFIX = "package://"


@lru_cache(maxsize=1)
def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def schema_text(type_name: str) -> str:
    """The ``ros2msg`` schema (definition with its dependencies) of ``pkg/msg/Type``."""
    text, _ = _typestore().generate_msgdef(type_name, ros_version=2)
    return str(text)


def encode_string(text: str) -> bytes:
    """CDR bytes of a ``std_msgs/String`` holding ``text``."""
    store = _typestore()
    return bytes(store.serialize_cdr(store.types[STRING_TYPE](data=text), STRING_TYPE))


def robot_description(arm: UR5) -> str:
    """The arm's URDF as ``robot_state_publisher`` would publish it.

    The example-robot-data UR5 with mesh URIs made ``file://`` URIs of the installed meshes, and the
    sensor frames of the arm configuration appended: ``tool0`` -> ``imu`` -> ``camera`` as fixed
    joints, the sensor's collision box (``payload``) drawn on ``tool0``, so the frames of the URDF
    are exactly those of :class:`FrameTree`.
    """
    tree = ET.parse(arm.description_dir / URDF_NAME)
    robot = tree.getroot()
    share = arm.description_dir.parents[2]  # the package:// root (share/)
    for mesh in robot.iter("mesh"):
        uri = mesh.get("filename", "")
        if uri.startswith(_PACKAGE_PREFIX):
            mesh.set("filename", (share / uri[len(_PACKAGE_PREFIX) :]).as_uri())
    if arm.config.payload is not None:
        flange = next(link for link in robot.findall("link") if link.get("name") == FLANGE_FRAME)
        visual = ET.SubElement(flange, "visual")
        p = arm.config.payload
        _origin(visual, p.center, p.rpy)
        ET.SubElement(ET.SubElement(visual, "geometry"), "box", size=_floats(p.size))
        material = ET.SubElement(visual, "material", name="sensor_payload")
        ET.SubElement(material, "color", rgba="0.15 0.15 0.15 1")
    for parent, child, T in (
        (FLANGE_FRAME, IMU_FRAME, arm.mount),
        (IMU_FRAME, CAMERA_FRAME, arm.config.T_imu_camera),
    ):
        ET.SubElement(robot, "link", name=child)
        joint = ET.SubElement(robot, "joint", name=f"{parent}-{child}_fixed_joint", type="fixed")
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=child)
        _origin(joint, T[:3, 3], _rpy(T[:3, :3]))
    return ET.tostring(robot, encoding="unicode", xml_declaration=True)


def _origin(parent: ET.Element, xyz: Array, rpy: Array) -> None:
    ET.SubElement(parent, "origin", xyz=_floats(xyz), rpy=_floats(rpy))


def _floats(v: Array) -> str:
    return " ".join(repr(float(x)) for x in v)


def _rpy(R: Array) -> Array:
    """URDF roll, pitch, yaw of ``R = Rz(yaw) Ry(pitch) Rx(roll)`` [rad]."""
    pitch = np.arcsin(-np.clip(R[2, 0], -1.0, 1.0))
    if abs(R[2, 0]) < 1.0 - 1e-12:
        return np.array([np.arctan2(R[2, 1], R[2, 2]), pitch, np.arctan2(R[1, 0], R[0, 0])])
    return np.array([0.0, pitch, np.arctan2(-R[0, 1], R[1, 1])])  # gimbal lock: roll folded in


class TfEncoder:
    """TFMessage CDR bytes of the arm's frame tree (module docstring).

    Args:
        arm: The UR5 with its mount (its URDF and Pinocchio model).
        joint_names: Order of the joint angles passed to :meth:`moving`.
    """

    def __init__(self, arm: UR5, joint_names: Sequence[str] = JOINT_NAMES) -> None:
        self.tree = FrameTree(arm)
        self.joint_names = tuple(joint_names)
        if sorted(self.joint_names) != sorted(self.tree.joint_names):
            raise BagError(
                f"joint_names {list(self.joint_names)} are not the URDF's revolute joints "
                f"{list(self.tree.joint_names)}"
            )
        # URDF joint order -> position in joint_names
        self._order = np.array([self.joint_names.index(n) for n in self.tree.joint_names])

    def static(self, stamp_ns: int = 0) -> bytes:
        """``/tf_static``: every fixed edge, one message."""
        return self._encode(list(self.tree.static), stamp_ns)

    def moving(self, q: Array, stamp_ns: int) -> bytes:
        """``/tf``: the revolute edges at joint angles ``q`` (in ``joint_names`` order) [rad]."""
        T = self.tree.moving_matrices(np.asarray(q, dtype=np.float64)[self._order])
        edges = [FrameTransform(p, c, T[k]) for k, (p, c) in enumerate(self.tree.moving_edges)]
        return self._encode(edges, stamp_ns)

    def from_joint_state(self, data: bytes) -> bytes:
        """``/tf`` for one CDR-serialized ``sensor_msgs/JointState``, with its stamp.

        Raises:
            BagError: the bytes do not decode as a JointState or lack one of the joints.
        """
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import JointState

        # rclpy's decoder, as the DDS subscription would: the bytes as they came off the wire
        # (with the RMW's trailing alignment padding, which rosbags' strict size check refuses).
        try:
            msg = deserialize_message(data, JointState)
        except Exception as err:  # rclpy raises bare exceptions of its C layer
            raise BagError(f"joint state does not decode: {err}") from err
        names = list(msg.name)
        missing = sorted(set(self.joint_names) - set(names))
        if missing or len(msg.position) != len(names):
            raise BagError(
                f"joint state lacks {missing or 'positions'}: names {names}, "
                f"{len(msg.position)} positions"
            )
        q = np.asarray(msg.position, dtype=np.float64)[[names.index(n) for n in self.joint_names]]
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        return self.moving(q, stamp)

    def _encode(self, edges: list[FrameTransform], stamp_ns: int) -> bytes:
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        return encode_tf(
            [(e.parent, e.child) for e in edges],
            (sec, nanosec),
            [(*e.T[:3, 3].tolist(), *_quaternion(e.T[:3, :3].tolist())) for e in edges],
        )


def encode_tf(
    edges: Sequence[tuple[str, str]], stamp: tuple[int, int], values: Sequence[Sequence[float]]
) -> bytes:
    """CDR bytes (little endian, ROS 2 XCDR1) of a ``tf2_msgs/TFMessage``.

    Written field by field (``geometry_msgs/TransformStamped[] transforms``: header stamp, frame
    ids, translation, rotation), since one JointState makes one message at 125 Hz and building
    rosbags message objects for it costs several times more (``bench/bench_tf.py``). Read back by
    the reference decoders in the tests.

    Args:
        edges: ``(parent, child)`` frame ids per transform.
        stamp: ``(sec, nanosec)`` of every header.
        values: ``(x, y, z, qx, qy, qz, qw)`` per transform [m], unit quaternion.
    """
    out = bytearray(b"\x00\x01\x00\x00")  # CDR_LE encapsulation; alignment counts after it
    out += struct.pack("<I", len(edges))
    for (parent, child), v in zip(edges, values, strict=True):
        _align(out, 4)
        out += struct.pack("<iI", *stamp)
        for name in (parent, child):
            _align(out, 4)
            raw = name.encode() + b"\x00"
            out += struct.pack("<I", len(raw)) + raw
        _align(out, 8)
        out += struct.pack("<7d", *v)
    return bytes(out)


def _align(buf: bytearray, n: int) -> None:
    buf += b"\x00" * (-(len(buf) - 4) % n)


def _quaternion(R: list[list[float]]) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation matrix, ``w >= 0`` (Shepperd: divide by the largest)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = R
    trace = m00 + m11 + m22
    if trace >= max(m00, m11, m22):
        w = 0.5 * math.sqrt(max(1.0 + trace, 0.0))
        x, y, z = (m21 - m12) / (4 * w), (m02 - m20) / (4 * w), (m10 - m01) / (4 * w)
    elif m00 >= m11 and m00 >= m22:
        x = 0.5 * math.sqrt(max(1.0 + m00 - m11 - m22, 0.0))
        w, y, z = (m21 - m12) / (4 * x), (m01 + m10) / (4 * x), (m02 + m20) / (4 * x)
    elif m11 >= m22:
        y = 0.5 * math.sqrt(max(1.0 - m00 + m11 - m22, 0.0))
        w, x, z = (m02 - m20) / (4 * y), (m01 + m10) / (4 * y), (m12 + m21) / (4 * y)
    else:
        z = 0.5 * math.sqrt(max(1.0 - m00 - m11 + m22, 0.0))
        w, x, y = (m10 - m01) / (4 * z), (m02 + m20) / (4 * z), (m12 + m21) / (4 * z)
    return (x, y, z, w) if w >= 0 else (-x, -y, -z, -w)


def record_robot(recorder: McapRecorder, arm: UR5) -> TfEncoder:
    """Make ``recorder`` carry the arm: ``/robot_description`` and ``/tf_static`` (latched, written
    now), and ``/tf`` for every ``/joint_states`` message it records. Call before
    :meth:`~McapRecorder.discover`."""
    encoder = TfEncoder(arm)
    recorder.add_channel(topics.ROBOT_DESCRIPTION, STRING_TYPE, latched=True)
    recorder.add_channel(topics.TF_STATIC, TF_TYPE, latched=True)
    recorder.add_channel(topics.TF, TF_TYPE)
    recorder.write(topics.ROBOT_DESCRIPTION, encode_string(robot_description(arm)))
    recorder.write(topics.TF_STATIC, encoder.static())
    recorder.derive(topics.JOINT_STATES, lambda data: [(topics.TF, encoder.from_joint_state(data))])
    return encoder
