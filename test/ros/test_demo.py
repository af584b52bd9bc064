"""A short closed-loop demo run: the recording opens with rosbags and mcap, the figure exists; the
arm's TF tree in it is complete and FK-exact, the animation and the progress output are there."""

from __future__ import annotations

import io
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from PIL import Image
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from test_tf_tree import transform_matrix

from imu_ipp_ros.core.arm.description import URDF_NAME, find_ur_description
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
    "/robot_description": "std_msgs/msg/String",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/demo/bias_trace": "std_msgs/msg/Float64",
    "/demo/position_std": "geometry_msgs/msg/Vector3",
}
PROGRESS = io.StringIO()
LAYOUT = Path(__file__).resolve().parents[2] / "docs" / "foxglove_layout.json"


@pytest.fixture(scope="module")
def result(tmp_path_factory: pytest.TempPathFactory) -> DemoResult:
    """One 8 s run shared by the tests of this module (verbose progress into ``PROGRESS``)."""
    out = tmp_path_factory.mktemp("demo")
    return run_closed_loop(out, 8.0, 0, verbose=True, progress_file=PROGRESS)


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


def _decoded(mcap: Path, topics: list[str]) -> dict[str, list[tuple[int, object]]]:
    """(log time, message) per topic, decoded by the mcap_ros2 reference decoder."""
    out: dict[str, list[tuple[int, object]]] = {t: [] for t in topics}
    with mcap.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages(topics=topics):
            out[channel.topic].append((message.log_time, msg))
    return out


def _stamp(header: object) -> int:
    return header.stamp.sec * 10**9 + header.stamp.nanosec  # type: ignore[attr-defined]


def test_the_tf_tree_is_complete_and_tool0_is_the_fk_of_the_joint_states(
    result: DemoResult,
) -> None:
    """Read back with the mcap_ros2 reference decoder: every link of /robot_description, tool0,
    imu and camera is reachable from base_link through /tf_static and /tf; one /tf per recorded
    joint state, with its stamp; and tool0 composed from /tf equals Pinocchio's FK of that joint
    state (an independent model built from the installed URDF) to 1e-9."""
    msgs = _decoded(result.mcap, ["/robot_description", "/tf_static", "/tf", "/joint_states"])
    ((_, description),) = msgs["/robot_description"]
    links = {link.get("name") for link in ET.fromstring(description.data).findall("link")}
    ((_, static),) = msgs["/tf_static"]
    parent = {t.child_frame_id: t.header.frame_id for t in static.transforms}
    fixed = {t.child_frame_id: transform_matrix(t) for t in static.transforms}
    moving_children = {t.child_frame_id for t in msgs["/tf"][0][1].transforms}
    parent |= {t.child_frame_id: t.header.frame_id for t in msgs["/tf"][0][1].transforms}
    assert {"tool0", "imu", "camera"} <= links == set(parent) | {"world"}
    for frame in links - {"world", "base_link"}:
        chain = frame
        while chain in parent and chain != "base_link":
            chain = parent[chain]
        assert chain == "base_link", frame

    model = pin.buildModelFromUrdf(str(find_ur_description() / URDF_NAME))
    data = model.createData()
    tool0 = model.getFrameId("tool0")
    tf_by_stamp = {_stamp(m.transforms[0].header): m for _, m in msgs["/tf"]}
    assert len(msgs["/tf"]) == len(msgs["/joint_states"]) > 500
    for _, js in msgs["/joint_states"]:
        tf = tf_by_stamp[_stamp(js.header)]
        edges = dict(fixed) | {t.child_frame_id: transform_matrix(t) for t in tf.transforms}
        assert {t.child_frame_id for t in tf.transforms} == moving_children
        T, frame = np.eye(4), "tool0"
        while frame != "world":
            T, frame = edges[frame] @ T, parent[frame]
        names = list(js.name)
        q = np.array([js.position[names.index(n)] for n in model.names[1:]])
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(T, data.oMf[tool0].homogeneous, atol=1e-9)


def test_latched_topics_carry_transient_local_qos_and_the_plot_topics_follow_the_covariance(
    result: DemoResult,
) -> None:
    """rosbags reads /robot_description and /tf_static as transient local (as robot_state_publisher
    offers them); one /demo/bias_trace and /demo/position_std per covariance, at its log time."""
    with AnyReader([result.mcap]) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    for topic in ("/robot_description", "/tf_static"):
        assert [q.durability for q in qos[topic]] == [QosDurability.TRANSIENT_LOCAL], topic
    msgs = _decoded(
        result.mcap, ["/estimator/covariance", "/demo/bias_trace", "/demo/position_std"]
    )
    cov, trace, std = (
        msgs["/estimator/covariance"],
        msgs["/demo/bias_trace"],
        msgs["/demo/position_std"],
    )
    assert len(cov) == len(trace) == len(std) > 10
    for (t_c, c), (t_b, b), (t_s, s) in zip(cov, trace, std, strict=True):
        d = np.diag(np.asarray(c.data).reshape(21, 21))
        assert t_c == t_b == t_s
        assert b.data == pytest.approx(d[9:15].sum(), rel=1e-12)
        np.testing.assert_allclose([s.x, s.y, s.z], np.sqrt(d[:3]), rtol=1e-12)


def test_the_animation_and_the_progress_output(result: DemoResult) -> None:
    """demo.gif: two frames per simulated second of estimates, well below 5 MB; the progress went
    to the given stream with the bar over simulated time, one line per published stretch, and the
    summary names the GIF and the extras' wall time."""
    assert result.animation is not None and result.animation.stat().st_size < 5e6
    with Image.open(result.animation) as gif:
        assert 12 <= gif.n_frames <= 16 and gif.info["loop"] == 0
    text = PROGRESS.getvalue()
    assert "closed loop" in text and "s simulated" in text and "tr(P_b)" in text
    assert text.count("stretch 1: starts at t =") == 1
    assert sum(line.startswith("stretch ") for line in text.splitlines()) == len(result.stretch_s)
    lines = summary(result)
    assert "animation:" in lines and "/tf from FK" in lines


def _leaves(node: object) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert isinstance(node, dict) and node["direction"] in ("row", "column")
    return _leaves(node["first"]) + _leaves(node["second"])


def test_the_foxglove_layout_shows_what_the_recording_holds(result: DemoResult) -> None:
    """docs/foxglove_layout.json (Foxglove's layout format: configById + a split tree): every panel
    is placed; the 3D panel's topics are recorded, its frames are TF frames, the URDF is shown;
    each plot series names a recorded topic and a numeric field of its messages."""
    layout = json.loads(LAYOUT.read_text())
    assert sorted(_leaves(layout["layout"])) == sorted(layout["configById"])
    three_d = layout["configById"]["3D!arm"]
    plots = [c for k, c in layout["configById"].items() if k.startswith("Plot!")]
    series = [p["value"] for c in plots for p in c["paths"]]
    topics = {v.split(".")[0] for v in series} | set(three_d["topics"])
    decoded = _decoded(result.mcap, sorted(topics | {"/tf_static", "/tf"}))
    assert all(decoded[t] for t in topics), {t: len(decoded[t]) for t in topics}
    assert three_d["topics"]["/robot_description"]["visible"] is True
    frames = {"world"} | {
        t.child_frame_id for topic in ("/tf_static", "/tf") for t in decoded[topic][0][1].transforms
    }
    used = {three_d["followTf"], *(k.removeprefix("frame:") for k in three_d["transforms"])}
    used |= {layer["frameId"] for layer in three_d["layers"].values() if "frameId" in layer}
    assert used <= frames
    for value in series:
        topic, *fields = value.split(".")
        msg = decoded[topic][0][1]
        for name in fields:
            msg = getattr(msg, name)
        assert isinstance(msg, float), value
