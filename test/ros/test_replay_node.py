"""replay_node against real bags: content, order, timing, pause/resume, bad bags and parameters."""

from __future__ import annotations

import itertools
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.writer import CompressionType
from mcap_ros2.writer import Writer
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import RosHarness
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, MagneticField
from std_msgs.msg import String

from imu_ipp_ros.core.errors import BagError, ConfigError
from imu_ipp_ros.ros.bag import BagReader, decode
from imu_ipp_ros.ros.replay_node import ReplayNode

TYPES = {"/imu/data_raw": Imu, "/imu/mag": MagneticField}
QOS = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE)


def _params(**kw: Any) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in kw.items()]


def assert_same(ros_msg: Any, rb_msg: Any, path: str = "") -> None:
    """Field-by-field equality of an rclpy message and a rosbags-decoded one."""
    for field in ros_msg.get_fields_and_field_types():
        a, b = getattr(ros_msg, field), getattr(rb_msg, field)
        if hasattr(a, "get_fields_and_field_types"):
            assert_same(a, b, f"{path}.{field}")
        elif isinstance(a, str | int | float):
            assert a == b, f"{path}.{field}: {a!r} != {b!r}"
        else:
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=f"{path}.{field}")


def _play(
    ros: RosHarness,
    bag: Path,
    topics: dict[str, Any],
    cli_args: list[str] | None = None,
    **params: Any,
) -> tuple[Any, dict]:
    """Start a paused replay, subscribe, resume once matched; return (node, received per topic)."""
    received: dict[str, list[tuple[int, Any]]] = {t: [] for t in topics}
    sub = ros.node("listener")
    for topic, cls in topics.items():
        sub.create_subscription(
            cls, topic, lambda m, t=topic: received[t].append((time.perf_counter_ns(), m)), QOS
        )
    node = ros.add(
        ReplayNode,
        parameter_overrides=_params(
            bag_path=str(bag), start_paused=True, qos_depth=20000, **params
        ),
        cli_args=cli_args,
    )
    matched = ros.wait_for(
        lambda: all(node._topic_pubs[t].get_subscription_count() > 0 for t in topics), 60.0
    )
    assert matched, "listener never matched the replay publishers"
    node.timing = []
    assert ros.trigger("/replay_node/resume").success
    return node, received


def _check_schedule(
    timing: list[tuple[str, int, int, int]], topic: str, log_ns: Any, rate: float
) -> None:
    """The replay's own record of ``topic`` (``ReplayNode.timing``: due, publish start, end
    [perf_counter ns]): each message was due at the recorded log time scaled by ``1/rate`` from
    the first, and none was published before it was due. How late they were depends on the
    machine's load and is measured by ``bench/bench_replay.py``, never asserted here."""
    rows = np.array([(due, start) for t, due, start, _ in timing if t == topic], dtype=np.int64)
    log = np.asarray(log_ns, dtype=np.int64)
    assert rows.shape == (log.size, 2)
    np.testing.assert_allclose(rows[:, 0] - rows[0, 0], (log - log[0]) / rate, atol=2.0)
    assert np.all(rows[:, 1] >= rows[:, 0])


def test_replay_delivers_every_message_in_order_equal_to_rosbags_decoding(
    ros: RosHarness, bags_dir: Path
) -> None:
    """At rate 10 every message of sparkfun_razor arrives, per topic in order, with the content
    rosbags decodes; each is due at its recorded log time scaled by 1/10, published no earlier,
    and the arrivals never run ahead of that schedule."""
    bag = bags_dir / "sparkfun_razor"
    with BagReader(bag) as reader:
        expected = {t: [m for m in reader.messages([t])] for t in TYPES}
    node, received = _play(ros, bag, TYPES, rate=10.0)
    total = sum(len(v) for v in expected.values())
    assert ros.wait_for(lambda: sum(len(v) for v in received.values()) >= total, 60.0)
    assert ros.wait_for(lambda: node.exit_code == 0, 60.0)
    for topic, msgs in expected.items():
        got = received[topic]
        assert len(got) == len(msgs)
        for (_, ros_msg), bag_msg in zip(got, msgs, strict=True):
            assert_same(ros_msg, decode(bag_msg))
    arrivals = np.array([t for t, _ in received["/imu/data_raw"]])
    log_ns = np.array([m.log_time_ns for m in expected["/imu/data_raw"]])
    # the in-process listener may lag behind at ~1400 msg/s, but it can never get messages early
    assert (arrivals[-1] - arrivals[0]) >= 0.95 * (log_ns[-1] - log_ns[0]) / 10.0
    _check_schedule(node.timing, "/imu/data_raw", log_ns, 10.0)


def test_replay_at_rate_one_follows_recorded_inter_arrival_times(
    ros: RosHarness, bags_dir: Path
) -> None:
    """A 5 s slice at rate 1 (from 10 s in): only the slice's messages arrive, each due at its
    recorded log time from the first, published no earlier, never compressed in time."""
    bag = bags_dir / "sparkfun_razor"
    with BagReader(bag) as reader:
        t0 = reader.start_ns + 10_000_000_000
        imu = list(reader.messages(["/imu/data_raw"], t0, t0 + 5_000_000_000))
    node, received = _play(
        ros, bag, {"/imu/data_raw": Imu}, rate=1.0, start_offset=10.0, duration=5.0
    )
    assert ros.wait_for(lambda: node.exit_code == 0, 60.0)
    assert ros.wait_for(lambda: len(received["/imu/data_raw"]) >= len(imu), 60.0)
    got = received["/imu/data_raw"]
    assert len(got) == len(imu)
    assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in got] == [
        decode(m).header.stamp.sec * 10**9 + decode(m).header.stamp.nanosec for m in imu
    ]
    _check_schedule(node.timing, "/imu/data_raw", [m.log_time_ns for m in imu], 1.0)
    assert (got[-1][0] - got[0][0]) >= 0.95 * (imu[-1].log_time_ns - imu[0].log_time_ns)


def test_pause_stops_playback_and_resume_continues_it(ros: RosHarness, bags_dir: Path) -> None:
    """~/pause stops the flow of messages (nothing is published while paused, and what was
    published before has arrived); ~/resume continues it."""
    node, received = _play(
        ros, bags_dir / "sparkfun_razor", {"/imu/data_raw": Imu}, rate=2.0, duration=4.0
    )
    assert ros.wait_for(lambda: len(received["/imu/data_raw"]) > 20, 60.0)
    assert ros.trigger("/replay_node/pause").success

    def sent() -> int:
        return sum(1 for row in node.timing if row[0] == "/imu/data_raw")

    # every message in flight at the pause arrives; then, for a while, nothing more is sent
    assert ros.wait_for(lambda: len(received["/imu/data_raw"]) == sent(), 60.0)
    n_paused = sent()
    assert not ros.wait_for(lambda: sent() > n_paused, 1.0)
    assert len(received["/imu/data_raw"]) == n_paused
    assert ros.trigger("/replay_node/resume").success
    assert ros.wait_for(lambda: node.exit_code == 0, 60.0)
    assert len(received["/imu/data_raw"]) > n_paused


def test_topic_allow_list_and_exclude_list_select_topics(ros: RosHarness, bags_dir: Path) -> None:
    """``topics`` plays only the listed topics and ``exclude_topics`` removes one from them."""
    bag = str(bags_dir / "sparkfun_razor")
    only = ros.add(
        ReplayNode,
        parameter_overrides=_params(bag_path=bag, topics=["/imu/mag"], start_paused=True),
    )
    assert set(only._topic_pubs) == {"/imu/mag"}
    only.destroy_node()
    ros.nodes.remove(only)
    ros.executor.remove_node(only)
    excl = ros.add(
        ReplayNode,
        parameter_overrides=_params(bag_path=bag, exclude_topics=["/imu/mag"], start_paused=True),
    )
    assert set(excl._topic_pubs) == {"/imu/data_raw"}


def _made_up_bag(path: Path) -> Path:
    """A single .mcap (lz4 chunks) with a made-up type on /thing and std_msgs/String on /chatter."""
    with path.open("wb") as f:
        writer = Writer(f, chunk_size=512, compression=CompressionType.LZ4)
        thing = writer.register_msgdef("made_up_msgs/msg/Thing", "float64 x")
        text = writer.register_msgdef("std_msgs/msg/String", "string data")
        for i in range(20):
            writer.write_message("/thing", thing, {"x": float(i)}, log_time=10**9 + i * 10**7)
            writer.write_message(
                "/chatter", text, {"data": f"hello {i}"}, log_time=10**9 + i * 10**7 + 1
            )
        writer.finish()
    return path


def test_unknown_message_type_skips_that_topic_with_a_warning(
    ros: RosHarness, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """A topic whose type is not installed is skipped with a warning; the others play fully."""
    bag = _made_up_bag(tmp_path / "made_up.mcap")
    node, received = _play(ros, bag, {"/chatter": String}, rate=100.0)
    assert ros.wait_for(lambda: node.exit_code == 0 and len(received["/chatter"]) >= 20, 60.0)
    assert "/thing" in node.skipped and "made_up_msgs/msg/Thing" in node.skipped["/thing"]
    assert [m.data for _, m in received["/chatter"]] == [f"hello {i}" for i in range(20)]
    err = capfd.readouterr().err
    assert "skipping topic '/thing'" in err


@pytest.mark.parametrize("damage", ["truncated", "garbage"])
def test_corrupt_or_truncated_mcap_exits_non_zero_with_a_clear_error(
    tmp_path: Path, bags_dir: Path, damage: str
) -> None:
    """The console entry point exits non-zero and names the bag and the damage."""
    src = (bags_dir / "sparkfun_razor" / "sparkfun_razor.mcap").read_bytes()
    bad = tmp_path / f"{damage}.mcap"
    bad.write_bytes(src[: len(src) // 2] if damage == "truncated" else b"not an mcap" * 100)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "imu_ipp_ros.ros.replay_node",
            "--ros-args",
            "-p",
            f"bag_path:={bad}",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode != 0
    assert "cannot open bag" in proc.stderr and str(bad) in proc.stderr
    assert "magic is invalid" in proc.stderr


def test_missing_bag_path_is_a_clear_config_error(ros: RosHarness) -> None:
    """Without bag_path the node does not start and says how to give it."""
    with pytest.raises(
        ConfigError, match=r"required parameter 'bag_path' is not set.*-p bag_path:="
    ):
        ros.add(ReplayNode)


def test_nonexistent_bag_path_is_a_bag_error(ros: RosHarness, tmp_path: Path) -> None:
    """A bag_path that does not exist raises BagError naming it."""
    with pytest.raises(BagError, match=r"bag_path '.*nowhere' does not exist"):
        ros.add(ReplayNode, parameter_overrides=_params(bag_path=str(tmp_path / "nowhere")))


def test_misspelt_key_in_params_file_stops_start_up(tmp_path: Path, bags_dir: Path) -> None:
    """A misspelt key in a --params-file makes the console script exit 2 naming the key and the
    parameter it probably meant."""
    params = tmp_path / "replay.yaml"
    params.write_text(
        f"replay_node:\n  ros__parameters:\n    bag_path: {bags_dir / 'sparkfun_razor'}\n    rat: 2.0\n"
    )
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "imu_ipp_ros.ros.replay_node",
            "--ros-args",
            "--params-file",
            str(params),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert "unknown parameter 'rat' = 2.0" in proc.stderr and "did you mean 'rate'" in proc.stderr


def test_loop_plays_the_bag_again_and_clock_follows_bag_time(
    ros: RosHarness, tmp_path: Path
) -> None:
    """With loop the messages come around again in the same order; with publish_clock /clock
    (remapped, as --ros-args -r allows, away from any other clock on this host) carries bag times
    inside the bag's span, non-decreasing within a lap."""
    bag = _made_up_bag(tmp_path / "loop.mcap")
    clock: list[int] = []
    ros.node("clock_listener").create_subscription(
        Clock,
        "/replay_test_clock",
        lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec),
        100,
    )
    node, received = _play(
        ros,
        bag,
        {"/chatter": String},
        cli_args=["--ros-args", "-r", "/clock:=/replay_test_clock"],
        rate=2.0,
        loop=True,
        publish_clock=True,
    )
    assert ros.wait_for(lambda: len(received["/chatter"]) >= 45, 60.0)
    assert node.exit_code is None  # still looping
    data = [m.data for _, m in received["/chatter"]][:40]
    assert data == [f"hello {i}" for i in range(20)] * 2
    assert ros.wait_for(lambda: len(clock) > 30, 60.0)  # the clock subscription matches later
    snapshot = list(clock)
    assert all(10**9 <= c <= 10**9 + 19 * 10**7 + 1 for c in snapshot), [
        c for c in snapshot if not 10**9 <= c <= 10**9 + 19 * 10**7 + 1
    ][:5]
    # time only goes back where a lap wraps: from the end of the bag to its start
    for a, b in itertools.pairwise(snapshot):
        assert b >= a or (a >= 10**9 + 15 * 10**7 and b <= 10**9 + 5 * 10**7), (a, b)


def test_progress_covers_the_played_window_not_the_whole_bag(
    ros: RosHarness, bags_dir: Path
) -> None:
    """With start_offset and duration, playback ends at 100 % of that window, and /diagnostics
    says so (it said '18 %' of the whole bag before)."""
    from diagnostic_msgs.msg import DiagnosticArray

    statuses: list[Any] = []
    ros.node("diag_listener").create_subscription(
        DiagnosticArray, "/diagnostics", lambda m: statuses.extend(m.status), 10
    )
    node, received = _play(
        ros, bags_dir / "sparkfun_razor", {"/imu/data_raw": Imu}, rate=10.0, start_offset=5.0,
        duration=3.0, progress_period=0.1, exclude_topics=["/imu/mag"],
    )  # fmt: skip
    assert ros.wait_for(lambda: node.exit_code is not None, 60.0)
    assert node.exit_code == 0 and node.progress() == pytest.approx(1.0, abs=0.02)
    start, end = node.window_ns
    assert end - start == 3_000_000_000
    expected = sum(1 for _ in node.bag.messages(["/imu/data_raw"], start, end))
    assert ros.wait_for(lambda: len(received["/imu/data_raw"]) == expected, 60.0)
    assert node.published == expected > 0
    assert ros.wait_for(lambda: any(s.message == "finished" for s in statuses), 60.0)
    done = next(s for s in statuses if s.message == "finished")
    values = {kv.key: kv.value for kv in done.values}
    reached, window = (float(x) for x in values["bag time [s]"].split("/"))
    assert window == pytest.approx(3.0, abs=1e-6) and reached == pytest.approx(3.0, abs=0.05)


def test_a_replay_with_nothing_to_play_is_refused(ros: RosHarness, bags_dir: Path) -> None:
    """A start_offset past the bag's end, or no topic matching, is a ConfigError at start-up
    naming the parameter (with loop it used to spin for ever, 1400 log lines a second)."""
    bag = str(bags_dir / "sparkfun_razor")
    with pytest.raises(
        ConfigError, match=r"'start_offset' = 100 s is past the end.*31\.\d+ s long"
    ):
        ros.add(
            ReplayNode, parameter_overrides=_params(bag_path=bag, start_offset=100.0, loop=True)
        )
    with pytest.raises(ConfigError, match=r"nothing to play.*topics = \['/imu/nothing'\]"):
        ros.add(ReplayNode, parameter_overrides=_params(bag_path=bag, topics=["/imu/nothing"]))


def test_a_looping_window_without_messages_ends_with_an_error(
    ros: RosHarness, bags_dir: Path
) -> None:
    """A window holding no message of the played topics (1 µs between two IMU samples) ends the
    replay with exit code 1 and the reason, instead of looping over nothing."""
    with BagReader(bags_dir / "sparkfun_razor") as reader:
        first, second = itertools.islice(reader.messages(["/imu/data_raw"]), 2)
        offset = ((first.log_time_ns + second.log_time_ns) // 2 - reader.start_ns) * 1e-9
    node = ros.add(
        ReplayNode,
        parameter_overrides=_params(
            bag_path=str(bags_dir / "sparkfun_razor"), topics=["/imu/data_raw"], loop=True,
            start_offset=offset, duration=1e-6,
        ),
    )  # fmt: skip
    assert ros.wait_for(lambda: node.exit_code is not None, 60.0)
    assert node.exit_code == 1 and node.published == 0
