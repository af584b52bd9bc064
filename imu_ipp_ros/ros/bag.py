"""Read rosbag2 / MCAP recordings without ROS: raw CDR bytes, type name, topic and log time.

A bag is either a rosbag2 folder (``metadata.yaml`` beside one or more ``.mcap`` files, as written by
``ros2 bag record -s mcap``) or a single ``.mcap`` file. Chunks compressed with zstd or lz4 are
decompressed by `rosbags <https://gitlab.com/ternaris/rosbags>`_. Messages come out in log-time
order as :class:`BagMessage` tuples holding the *serialized* CDR bytes, so a replay can publish them
unchanged; :func:`decode` turns one into a message object of the ``ros2_jazzy`` typestore (for tests
and offline analysis), :func:`message_class` finds the installed Python class a player or a recorder
needs for a recorded type name. Every low-level failure (missing file, bad magic, truncated file, corrupt
chunk) surfaces as a :class:`~imu_ipp_ros.core.errors.BagError` naming the bag and what is wrong.

Example:
    >>> with BagReader("/data/bags/sparkfun_razor") as bag:  # doctest: +SKIP
    ...     for msg in bag.messages(topics=["/imu/data_raw"]):
    ...         print(msg.topic, msg.msgtype, msg.log_time_ns, len(msg.data))
"""

from __future__ import annotations

import importlib
import struct
from collections.abc import Collection, Iterator
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from types import TracebackType
from typing import Any, NamedTuple

from backports import zstd  # the zstd binding rosbags decompresses chunks with
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.typesys import Stores, get_typestore

from ..core.errors import BagError

__all__ = ["BagMessage", "BagReader", "BagTopic", "decode", "message_class"]

# Exceptions the storage layer raises on damaged data (short reads, bad records, failed zstd/lz4
# decompression -- lz4.frame raises RuntimeError); each becomes a BagError naming the bag.
_STORAGE_ERRORS: tuple[type[BaseException], ...] = (
    ReaderError,
    OSError,
    EOFError,
    struct.error,
    ValueError,
    KeyError,
    IndexError,
    RuntimeError,
    zstd.ZstdError,
)


class BagMessage(NamedTuple):
    """One recorded message.

    Attributes:
        topic: Topic name as recorded, e.g. ``/imu/data_raw``.
        msgtype: Full type name, e.g. ``sensor_msgs/msg/Imu``.
        log_time_ns: Time the recorder received the message [ns] (the replay schedule).
        data: The CDR-serialized message, exactly as stored.
    """

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


@dataclass(frozen=True)
class BagTopic:
    """A topic of a bag.

    Attributes:
        name: Topic name.
        msgtype: Full type name, e.g. ``sensor_msgs/msg/Imu``.
        count: Number of messages recorded on it.
        serialization_format: Recorded serialization, ``cdr`` for ROS 2.
    """

    name: str
    msgtype: str
    count: int
    serialization_format: str


class BagReader:
    """An open rosbag2 folder or single ``.mcap`` file.

    Args:
        path: The bag folder (with ``metadata.yaml``) or a ``.mcap`` file.

    Raises:
        BagError: The path is missing, is not a bag, or the file is corrupt or truncated (the
            MCAP summary and end magic are checked on open; chunk damage found while reading raises
            from :meth:`messages`).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(
                f"bag_path '{self.path}' does not exist (expected a rosbag2 folder or .mcap)"
            )
        if self.path.is_file() and self.path.suffix != ".mcap":
            raise BagError(f"bag_path '{self.path}' is a file but not a .mcap file")
        if self.path.is_dir() and not (self.path / "metadata.yaml").is_file():
            raise BagError(f"bag_path '{self.path}' is a folder without metadata.yaml")
        self._reader = Reader(self.path)
        try:
            self._reader.open()
        except _STORAGE_ERRORS as err:
            raise BagError(f"cannot open bag '{self.path}': {err} (corrupt or truncated?)") from err
        topics: dict[str, BagTopic] = {}
        for conn in self._reader.connections:
            fmt = getattr(conn.ext, "serialization_format", "cdr")
            prev = topics.get(conn.topic)
            count = conn.msgcount + (prev.count if prev else 0)
            topics[conn.topic] = BagTopic(conn.topic, conn.msgtype, count, fmt)
        self.topics: dict[str, BagTopic] = topics

    @property
    def start_ns(self) -> int:
        """Log time of the first message [ns]."""
        return int(self._reader.start_time)

    @property
    def end_ns(self) -> int:
        """Log time of the last message [ns]."""
        return max(int(self._reader.end_time) - 1, self.start_ns)

    @property
    def message_count(self) -> int:
        """Total number of messages in the bag."""
        return int(self._reader.message_count)

    def count(self, topics: Collection[str] | None = None) -> int:
        """Number of messages on ``topics`` (all topics when ``None``)."""
        return sum(t.count for t in self.topics.values() if topics is None or t.name in topics)

    def messages(
        self,
        topics: Collection[str] | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[BagMessage]:
        """Iterate over messages in log-time order.

        Args:
            topics: Topics to read; ``None`` reads all.
            start_ns: First log time to include [ns], inclusive.
            end_ns: Last log time to include [ns], inclusive.

        Yields:
            BagMessage: Serialized messages, log time non-decreasing.

        Raises:
            BagError: A chunk is corrupt or the file ends early.
        """
        conns = [c for c in self._reader.connections if topics is None or c.topic in topics]
        if not conns:
            return
        stop = None if end_ns is None else end_ns + 1
        try:
            for conn, stamp, raw in self._reader.messages(conns, start=start_ns, stop=stop):
                yield BagMessage(conn.topic, conn.msgtype, stamp, raw)
        except _STORAGE_ERRORS as err:
            raise BagError(f"bag '{self.path}' is corrupt or truncated: {err}") from err

    def close(self) -> None:
        """Close the underlying files."""
        self._reader.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


@lru_cache(maxsize=1)
def _jazzy_typestore() -> Any:
    return get_typestore(Stores.ROS2_JAZZY)


def decode(msg: BagMessage) -> Any:
    """Deserialize a recorded message with the ``ros2_jazzy`` typestore of rosbags.

    Args:
        msg: A message from :meth:`BagReader.messages`.

    Returns:
        A rosbags message object (dataclass with the ROS field names; arrays as numpy).

    Raises:
        BagError: The type is not in the typestore or the bytes do not decode as that type.
    """
    store = _jazzy_typestore()
    if msg.msgtype not in store.fielddefs:
        raise BagError(f"message type '{msg.msgtype}' on '{msg.topic}' is unknown to ros2_jazzy")
    try:
        return store.deserialize_cdr(msg.data, msg.msgtype)
    except (struct.error, ValueError, IndexError) as err:
        raise BagError(f"message on '{msg.topic}' does not decode as {msg.msgtype}: {err}") from err


def message_class(type_name: str) -> Any:
    """The installed rclpy message class of a recorded type name ``pkg/msg/Name``.

    Imported on demand (``sensor_msgs.msg.Imu``), so this module loads no message package itself.

    Raises:
        BagError: The name is not of the form ``pkg/msg/Name``, or no such type is installed.
    """
    parts = type_name.split("/")
    if len(parts) != 3 or not all(parts):
        raise BagError(f"message type '{type_name}' is not of the form pkg/msg/Name")
    pkg, kind, name = parts
    try:
        cls = getattr(importlib.import_module(f"{pkg}.{kind}"), name, None)
    except ImportError as err:
        raise BagError(f"message type '{type_name}' is not installed ({err})") from err
    if cls is None:
        raise BagError(f"message type '{type_name}' is not installed (no {name} in {pkg}.{kind})")
    return cls
