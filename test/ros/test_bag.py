"""ros.bag: reading rosbag2 folders and single MCAP files without ROS."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap_ros2.writer import Writer

from imu_ipp_ros.core.errors import BagError
from imu_ipp_ros.ros.bag import BagReader, decode, message_class


def test_folder_matches_its_metadata_yaml(bags_dir: Path) -> None:
    """Topics, types and per-topic counts equal what metadata.yaml records, for every real bag."""
    for bag in sorted(p for p in bags_dir.iterdir() if p.is_dir()):
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        with BagReader(bag) as reader:
            assert reader.message_count == meta["message_count"]
            assert reader.start_ns == meta["starting_time"]["nanoseconds_since_epoch"]
            for entry in meta["topics_with_message_count"]:
                topic = reader.topics[entry["topic_metadata"]["name"]]
                assert topic.msgtype == entry["topic_metadata"]["type"]
                assert topic.count == entry["message_count"]


def test_messages_equal_an_independent_mcap_reader_in_log_time_order(bags_dir: Path) -> None:
    """The serialized bytes, topics and log times equal those of the mcap library's reader, and log
    times never decrease."""
    path = bags_dir / "sparkfun_razor" / "sparkfun_razor.mcap"
    with path.open("rb") as f:
        truth = [
            (ch.topic, m.log_time, bytes(m.data))
            for _, ch, m in make_reader(f).iter_messages(log_time_order=True)
        ]
    with BagReader(path) as reader:
        got = [(m.topic, m.log_time_ns, m.data) for m in reader.messages()]
    assert got == truth
    times = [t for _, t, _ in got]
    assert times == sorted(times)


def test_folder_and_its_single_mcap_give_the_same_messages(bags_dir: Path) -> None:
    """Opening the rosbag2 folder or its .mcap file yields identical message streams."""
    folder = bags_dir / "rl_test2"
    with BagReader(folder) as a, BagReader(folder / "rl_test2.mcap") as b:
        assert list(a.messages()) == list(b.messages())


def test_time_window_and_topic_filter_select_inclusively(bags_dir: Path) -> None:
    """messages(topics, start, end) returns exactly the messages of those topics with start <=
    log time <= end."""
    with BagReader(bags_dir / "rl_test2") as reader:
        every = list(reader.messages())
        lo, hi = every[100].log_time_ns, every[200].log_time_ns
        got = list(reader.messages(["/imu/data"], lo, hi))
    want = [m for m in every if m.topic == "/imu/data" and lo <= m.log_time_ns <= hi]
    assert got == want and len(got) > 40


def test_decode_gives_the_recorded_fields(bags_dir: Path) -> None:
    """A decoded sparkfun Imu message carries the recorded frame id and a stamp near its log time,
    and gravity (~9.8 m/s^2) in its acceleration."""
    with BagReader(bags_dir / "sparkfun_razor") as reader:
        msg = next(reader.messages(["/imu/data_raw"]))
    imu = decode(msg)
    assert imu.header.frame_id in ("imu", "/imu")
    stamp = imu.header.stamp.sec * 10**9 + imu.header.stamp.nanosec
    assert abs(stamp - msg.log_time_ns) < 10**9
    a = imu.linear_acceleration
    assert 9.0 < (a.x**2 + a.y**2 + a.z**2) ** 0.5 < 10.5


@pytest.mark.parametrize("compression", [CompressionType.LZ4, CompressionType.ZSTD])
def test_lz4_and_zstd_chunks_read_back_what_was_written(
    tmp_path: Path, compression: CompressionType
) -> None:
    """A .mcap written with small lz4 or zstd chunks reads back every message with its content."""
    path = tmp_path / "chunks.mcap"
    with path.open("wb") as f:
        writer = Writer(f, chunk_size=256, compression=compression)
        schema = writer.register_msgdef("std_msgs/msg/String", "string data")
        for i in range(200):
            writer.write_message("/chatter", schema, {"data": f"message {i}"}, log_time=1000 + i)
        writer.finish()
    with BagReader(path) as reader:
        got = list(reader.messages())
    assert [decode(m).data for m in got] == [f"message {i}" for i in range(200)]
    assert [m.log_time_ns for m in got] == [1000 + i for i in range(200)]


def test_unknown_type_decodes_to_a_bag_error(tmp_path: Path) -> None:
    """A made-up message type is listed with its name but decode() refuses it by name."""
    path = tmp_path / "made_up.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        schema = writer.register_msgdef("made_up_msgs/msg/Thing", "float64 x")
        writer.write_message("/thing", schema, {"x": 1.0}, log_time=5)
        writer.finish()
    with BagReader(path) as reader:
        assert reader.topics["/thing"].msgtype == "made_up_msgs/msg/Thing"
        msg = next(reader.messages())
    with pytest.raises(BagError, match="'made_up_msgs/msg/Thing' on '/thing' is unknown"):
        decode(msg)


@pytest.mark.parametrize(
    ("cut", "match"),
    [(0.5, "File end magic is invalid"), (0.999, "File end magic is invalid"), (0.0, "")],
)
def test_truncated_mcap_is_a_bag_error_naming_the_file(
    tmp_path: Path, bags_dir: Path, cut: float, match: str
) -> None:
    """A truncated copy of a real bag (even an empty file) raises BagError naming the path."""
    src = (bags_dir / "sparkfun_razor" / "sparkfun_razor.mcap").read_bytes()
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(src[: int(len(src) * cut)])
    with pytest.raises(BagError, match=rf"cannot open bag '.*cut\.mcap'.*{match}"):
        BagReader(bad)


def test_missing_or_wrong_paths_are_bag_errors(tmp_path: Path) -> None:
    """A missing path, a non-.mcap file and a folder without metadata.yaml each get a clear error."""
    with pytest.raises(BagError, match="does not exist"):
        BagReader(tmp_path / "nope")
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(BagError, match=r"is a file but not a \.mcap file"):
        BagReader(tmp_path / "notes.txt")
    with pytest.raises(BagError, match=r"folder without metadata\.yaml"):
        BagReader(tmp_path)


def test_corrupt_chunk_is_a_bag_error_while_reading(tmp_path: Path, bags_dir: Path) -> None:
    """Garbage written over the middle of the file is detected at open or while iterating, always
    as a BagError (never another exception type)."""
    src = bytearray((bags_dir / "sparkfun_razor" / "sparkfun_razor.mcap").read_bytes())
    mid = len(src) // 2
    src[mid : mid + 4096] = b"\xff" * 4096
    bad = tmp_path / "corrupt.mcap"
    bad.write_bytes(bytes(src))
    with pytest.raises(BagError, match="corrupt"), BagReader(bad) as reader:
        for _ in reader.messages():
            pass


def test_message_class_finds_every_type_of_the_real_bags(bags_dir: Path) -> None:
    """Each recorded type name resolves to the installed rclpy class of that name and package."""
    for bag in sorted(p for p in bags_dir.iterdir() if p.is_dir()):
        with BagReader(bag) as reader:
            for topic in reader.topics.values():
                cls = message_class(topic.msgtype)
                pkg, _, name = topic.msgtype.split("/")
                assert cls.__name__ == name and cls.__module__.startswith(f"{pkg}.msg")


def test_message_class_of_an_unknown_or_malformed_type_is_a_bag_error() -> None:
    """A package that is not installed, a type missing from an installed package and a name not of
    the form pkg/msg/Name are each named."""
    with pytest.raises(BagError, match=r"'made_up_msgs/msg/Thing' is not installed \(No module"):
        message_class("made_up_msgs/msg/Thing")
    with pytest.raises(BagError, match=r"'sensor_msgs/msg/Thing' is not installed \(no Thing in"):
        message_class("sensor_msgs/msg/Thing")
    with pytest.raises(BagError, match=r"'sensor_msgs/Imu' is not of the form pkg/msg/Name"):
        message_class("sensor_msgs/Imu")
