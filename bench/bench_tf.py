"""Benchmark what the demo's recorder adds per joint state: ``/tf`` from FK, and its encoding.

Run: ``.venv/bin/python bench/bench_tf.py``. Prints, per recorded ``sensor_msgs/JointState``
(125 Hz in the demo), the cost of ``TfEncoder.from_joint_state`` (decode, Pinocchio FK of the six
revolute edges, quaternions, CDR) and its parts, beside two references measured in the same run:
rclpy decoding the joint state alone, and encoding the same TFMessage with rosbags' generated
serializer from message objects (what the field-by-field encoder replaces).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from imu_ipp_ros.core.arm.config import JOINT_NAMES, load_arm_settings
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.ros.tf_tree import TF_TYPE, TfEncoder

ARM_YAML = Path(__file__).resolve().parents[1] / "config" / "arm.yaml"
N = 3000


def per_call(fn: Callable[[int], object], n: int = N) -> float:
    """Mean wall time of ``fn(i)`` over ``n`` calls [s] (after one warm-up call)."""
    fn(0)
    start = time.perf_counter()
    for i in range(n):
        fn(i)
    return (time.perf_counter() - start) / n


def main() -> None:
    arm = UR5.from_config(load_arm_settings(ARM_YAML).arm)
    encoder = TfEncoder(arm)
    rng = np.random.default_rng(0)
    Q = arm.home + rng.uniform(-0.5, 0.5, (N, 6))
    states = [serialize_message(JointState(name=list(JOINT_NAMES), position=q.tolist())) for q in Q]
    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types

    def rosbags_encode(i: int) -> bytes:
        from scipy.spatial.transform import Rotation

        edges = encoder.tree.moving(Q[i])
        quat = Rotation.from_matrix(np.array([e.T[:3, :3] for e in edges])).as_quat()
        msg = types[TF_TYPE](
            transforms=[
                types["geometry_msgs/msg/TransformStamped"](
                    header=types["std_msgs/msg/Header"](
                        stamp=types["builtin_interfaces/msg/Time"](sec=1, nanosec=2),
                        frame_id=e.parent,
                    ),
                    child_frame_id=e.child,
                    transform=types["geometry_msgs/msg/Transform"](
                        translation=types["geometry_msgs/msg/Vector3"](*e.T[:3, 3].tolist()),
                        rotation=types["geometry_msgs/msg/Quaternion"](*q.tolist()),
                    ),
                )
                for e, q in zip(edges, quat, strict=True)
            ]
        )
        return bytes(store.serialize_cdr(msg, TF_TYPE))

    # Same message layout (the quaternions may differ in the last bits: scipy vs Shepperd).
    assert len(rosbags_encode(0)) == len(encoder.moving(Q[0], 1_000_000_002))
    full = per_call(lambda i: encoder.from_joint_state(states[i % N]))
    fk = per_call(lambda i: encoder.tree.moving_matrices(Q[i % N]))
    ours = per_call(lambda i: encoder.moving(Q[i % N], i))
    decode = per_call(lambda i: deserialize_message(states[i % N], JointState))
    reference = per_call(rosbags_encode, N // 3)
    print(f"{'per joint state':<58} {'us':>8}")
    print(f"{'TfEncoder.from_joint_state (decode + FK + quaternions + CDR)':<58} {full * 1e6:8.1f}")
    print(f"{'  of which FK of the 6 revolute edges (moving_matrices)':<58} {fk * 1e6:8.1f}")
    print(f"{'  of which FK + quaternions + CDR (TfEncoder.moving)':<58} {ours * 1e6:8.1f}")
    print(f"{'reference: rclpy decode of the JointState alone':<58} {decode * 1e6:8.1f}")
    print(f"{'reference: FK + rosbags message objects + serialize_cdr':<58} {reference * 1e6:8.1f}")
    print(f"field-by-field encoder vs rosbags objects: {reference / ours:.1f}x faster")
    print(f"60 s demo (7500 joint states at 125 Hz): {full * 7500:.2f} s of recorder time")


if __name__ == "__main__":
    main()
