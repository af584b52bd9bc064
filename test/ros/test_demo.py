"""A short closed-loop demo run: the recording opens with rosbags and mcap, the figure exists."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from imu_ipp_ros.core.errors import ConfigError
from imu_ipp_ros.demo import DemoResult, run_closed_loop, summary

EXPECTED = {
    "/imu": "sensor_msgs/msg/Imu",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/ranges": "sensor_msgs/msg/Range",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/estimator/odometry": "nav_msgs/msg/Odometry",
    "/estimator/imu_biases": "sensor_msgs/msg/Imu",
    "/estimator/covariance": "std_msgs/msg/Float64MultiArray",
    "/scaled_joint_trajectory_controller/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
    "/planner/path": "nav_msgs/msg/Path",
    "/planner/tree": "visualization_msgs/msg/MarkerArray",
    "/arm_sim/ground_truth": "nav_msgs/msg/Odometry",
}


@pytest.fixture(scope="module")
def result(tmp_path_factory: pytest.TempPathFactory) -> DemoResult:
    """One 8 s run shared by the tests of this module."""
    return run_closed_loop(tmp_path_factory.mktemp("demo"), 8.0, 0)


def test_the_recording_opens_with_rosbags_and_holds_every_topic(result: DemoResult) -> None:
    """rosbags' AnyReader decodes every message; each expected topic is there with its type; the
    IMU stream covers the run at 200 Hz."""
    with AnyReader([result.mcap]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for topic, msgtype in EXPECTED.items():
            assert types.get(topic) == msgtype, topic
        stamps = []
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/imu":
                stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
    np.testing.assert_allclose(np.diff(stamps), 0.005, atol=1e-6)
    assert stamps[-1] - stamps[0] > 7.5


def test_the_recording_is_a_foxglove_ready_mcap(result: DemoResult) -> None:
    """ros2 profile, ros2msg schemas, cdr encoding; mcap_ros2 decodes the joint trajectories."""
    with result.mcap.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary_ = reader.get_summary()
        assert header.profile == "ros2"
        assert summary_ is not None
        assert {s.encoding for s in summary_.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary_.channels.values()} == {"cdr"}
        names = [
            list(m.joint_names)
            for _, _, _, m in reader.iter_decoded_messages(
                topics=["/scaled_joint_trajectory_controller/joint_trajectory"]
            )
        ]
    assert names and all(len(n) == 6 for n in names)


def test_the_loop_executes_stretches_and_the_biases_converge(result: DemoResult) -> None:
    """At least one planned stretch is executed, the bias trace falls, the estimate follows the
    executed motion (median error below 3 cm against the simulator's truth), the PNG is written."""
    assert result.segments >= 1
    assert result.position_error[0] < 0.03
    assert result.bias_trace[1] < 0.5 * result.bias_trace[0]
    assert result.figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = summary(result)
    assert "segments executed" in text and "planning latency" in text


def test_a_non_positive_duration_is_refused(tmp_path: Path) -> None:
    """The duration is checked before anything starts."""
    with pytest.raises(ConfigError, match=r"duration must be > 0 \[s\], got -1\.0"):
        run_closed_loop(tmp_path, -1.0, 0)
