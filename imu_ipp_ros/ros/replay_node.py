"""``replay_node``: play a rosbag2 folder or a single ``.mcap`` onto ROS topics, like ``ros2 bag play``.

Each topic is published with its recorded type, and the recorded CDR bytes go out unchanged
(``Publisher.publish(bytes)`` → ``publish_raw``): nothing is decoded. The recorded log times are kept,
scaled by ``rate`` (wall time between two messages = recorded time / ``rate``). A reader thread
decompresses chunks ahead of the clock into a bounded queue (``read_ahead`` messages), so a chunk
never delays a message; the playback thread sleeps until shortly before each message is due and then
busy-waits the last ``spin_window`` seconds (hybrid sleep + spin). Messages already late are sent at
once, so a huge ``rate`` plays as fast as possible.

Parameters: see :class:`ReplayConfig` and ``config/replay.yaml``. Services (``std_srvs/Trigger``):
``~/pause`` and ``~/resume``; a pause shifts the schedule by its length. ``publish_clock`` publishes
``rosgraph_msgs/Clock`` on ``/clock`` with the bag time (like ``ros2 bag play --clock``). Topics are
remapped with the standard ``--ros-args -r /imu/data_raw:=/imu``. A topic whose type is not installed
is skipped with a warning. At the end of the bag the node exits with code 0 (or starts again with
``loop``); a corrupt bag ends it with a clear error and a non-zero exit code.

Run: ``ros2 run imu_ipp_ros replay_node --ros-args -p bag_path:=<bag> -p rate:=2.0``.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from ..core.config import check_fields, param_field
from ..core.errors import BagError, ConfigError
from . import topics
from .bag import BagMessage, BagReader, message_class
from .diagnostics import ERROR, OK, DiagnosticsPublisher, Status
from .msgs import time_from_ns
from .node_main import run_node
from .package_node import PackageNode
from .params import declare_config

__all__ = ["ReplayConfig", "ReplayNode", "main"]

_BATCH = 256  # messages per read-ahead queue item
_LAP = "lap"  # queue marker: the bag starts again (loop)
_END = "end"  # queue marker: no more messages


@dataclass(frozen=True)
class ReplayConfig:
    """Settings of the replay node (one ROS parameter per field)."""

    bag_path: str = param_field(None, "rosbag2 folder (metadata.yaml + .mcap) or a .mcap file")
    rate: float = param_field(
        1.0,
        "Playback speed factor [-]: 1 = recorded timing; 1e6 = as fast as possible",
        low=1e-3,
        high=1e9,
    )
    loop: bool = param_field(False, "Start again at the end of the bag")
    topics: tuple[str, ...] = param_field((), "Topics to play (recorded names); empty = all")
    exclude_topics: tuple[str, ...] = param_field((), "Topics never to play")
    start_offset: float = param_field(0.0, "Skip this much bag time from the start [s]", low=0.0)
    duration: float = param_field(
        0.0, "Bag time to play from start_offset [s]; 0 = to the end", low=0.0
    )
    publish_clock: bool = param_field(
        False, "Publish rosgraph_msgs/Clock with the bag time on /clock"
    )
    clock_frequency: float = param_field(
        100.0, "Rate of /clock messages [Hz]", low=1.0, high=10000.0
    )
    start_paused: bool = param_field(False, "Wait for ~/resume before playing")
    progress_period: float = param_field(
        5.0, "Log progress every this many wall seconds [s]", low=0.1
    )
    read_ahead: int = param_field(
        20000, "Messages decoded ahead of the clock [-]", low=_BATCH, high=10**7
    )
    spin_window: float = param_field(
        0.002,
        "Busy-wait this long before each due time instead of sleeping [s]",
        low=0.0,
        high=0.05,
    )
    qos_depth: int = param_field(100, "History depth of every publisher [-]", low=1, high=100000)

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.bag_path:
            raise ConfigError("required parameter 'bag_path' is empty (a rosbag2 folder or .mcap)")


class ReplayNode(PackageNode):
    """Plays a bag; see the module docstring. ``exit_code`` is set when playback ends."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("replay_node", allow_undeclared_parameters=False, **kwargs)
        self.config = declare_config(self, ReplayConfig)
        cfg = self.config
        self.exit_code: int | None = None
        self.bag = BagReader(cfg.bag_path)
        self._topic_pubs: dict[str, Publisher] = {}
        self.skipped: dict[str, str] = {}  # topic -> why it is not played
        qos = QoSProfile(depth=cfg.qos_depth, reliability=ReliabilityPolicy.RELIABLE)
        for name, topic in sorted(self.bag.topics.items()):
            if (cfg.topics and name not in cfg.topics) or name in cfg.exclude_topics:
                continue
            try:
                cls = message_class(topic.msgtype)
            except BagError as err:
                self.skipped[name] = str(err)
                self.get_logger().warning(f"skipping topic '{name}': {err}")
                continue
            self._topic_pubs[name] = self.create_publisher(cls, name, qos)
        missing = [t for t in cfg.topics if t not in self.bag.topics]
        if missing:
            self.get_logger().warning(f"topics not in the bag: {', '.join(missing)}")
        self._check_something_to_play()
        self._clock_pub = (
            self.create_publisher(Clock, topics.CLOCK, 10) if cfg.publish_clock else None
        )
        self._clock_period_ns = round(1e9 / cfg.clock_frequency)
        self._last_clock_ns = 0
        # (topic, due, publish call start, publish call end) perf_counter_ns of every message when a
        # caller sets a list (benchmarks, tests)
        self.timing: list[tuple[str, int, int, int]] | None = None
        self._start_ns = self.bag.start_ns + round(cfg.start_offset * 1e9)
        self._end_ns = self._start_ns + round(cfg.duration * 1e9) if cfg.duration > 0 else None
        self.published = 0
        self.diagnostics = DiagnosticsPublisher(self, "playback", self.status)
        self._progress = (0, self._start_ns)  # (messages this lap, bag time reached [ns])
        self._queue: queue.Queue[list[BagMessage] | str | BagError] = queue.Queue(
            maxsize=max(2, cfg.read_ahead // _BATCH)
        )
        self._stop = threading.Event()
        self._running = threading.Event()
        self._wake = threading.Event()  # interrupts a sleep on pause/stop
        self._paused_at: int | None = time.perf_counter_ns() if cfg.start_paused else None
        if not cfg.start_paused:
            self._running.set()
        self.create_service(Trigger, "~/pause", self._on_pause)
        self.create_service(Trigger, "~/resume", self._on_resume)
        self.get_logger().info(
            f"playing {len(self._topic_pubs)} topics from '{cfg.bag_path}', bag time "
            f"{cfg.start_offset:g}-{(self.window_ns[1] - self.bag.start_ns) * 1e-9:.3f} s, at rate "
            f"{cfg.rate:g}" + (" (paused: call ~/resume)" if cfg.start_paused else "")
        )
        self._reader = threading.Thread(target=self._read, name="replay-reader", daemon=True)
        self._player = threading.Thread(target=self._play, name="replay-player", daemon=True)
        self._reader.start()
        self._player.start()

    def _check_something_to_play(self) -> None:
        """Refuse a configuration that plays nothing (with ``loop`` it would spin for ever).

        Raises:
            ConfigError: no topic selected, or ``start_offset`` at or past the bag's end.
        """
        cfg = self.config
        if not self._topic_pubs:
            raise ConfigError(
                f"nothing to play: no playable topic of '{cfg.bag_path}' matches topics = "
                f"{list(cfg.topics)}, exclude_topics = {list(cfg.exclude_topics)} (the bag has "
                f"{sorted(self.bag.topics)})"
            )
        length = (self.bag.end_ns - self.bag.start_ns) * 1e-9
        if cfg.start_offset >= length:
            raise ConfigError(
                f"parameter 'start_offset' = {cfg.start_offset:g} s is past the end of "
                f"'{cfg.bag_path}' ({length:.3f} s long): nothing to play"
            )

    @property
    def window_ns(self) -> tuple[int, int]:
        """The bag time played, ``[start, end]`` [ns] (``start_offset``, ``duration``)."""
        end = self.bag.end_ns if self._end_ns is None else min(self._end_ns, self.bag.end_ns)
        return self._start_ns, end

    def progress(self) -> float:
        """Share of the played window's bag time reached in this lap, 0..1."""
        start, end = self.window_ns
        return min(1.0, max(0.0, (self._progress[1] - start) / max(end - start, 1)))

    def status(self) -> Status:
        """Progress through the window (``/diagnostics``)."""
        start, end = self.window_ns
        reached = (self._progress[1] - start) * 1e-9
        values = {
            "messages played": str(self.published),
            "bag time [s]": f"{reached:.2f}/{(end - start) * 1e-9:.2f}",
            "rate": f"{self.config.rate:g}",
        }
        if self.exit_code is not None:
            return Status(OK if self.exit_code == 0 else ERROR, "finished", values)
        if not self._running.is_set():
            return Status(OK, f"paused at {100 * self.progress():.0f} %", values)
        return Status(OK, f"playing: {100 * self.progress():.0f} %", values)

    # --- pause / resume (also the ~/pause and ~/resume services) ---------------------------------
    def pause(self) -> None:
        """Stop publishing; the schedule is shifted by the pause's length on :meth:`resume`."""
        if self._running.is_set():
            self._paused_at = time.perf_counter_ns()
            self._running.clear()
            self._wake.set()

    def resume(self) -> None:
        """Continue (or start, with ``start_paused``) publishing."""
        self._running.set()
        self._wake.set()

    def _on_pause(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        self.pause()
        resp.success, resp.message = True, f"paused after {self.published} messages"
        return resp

    def _on_resume(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        self.resume()
        resp.success, resp.message = True, f"playing from message {self.published}"
        return resp

    # --- reader thread --------------------------------------------------------------------------
    def _put(self, item: list[BagMessage] | str | BagError) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def _read(self) -> None:
        topics = set(self._topic_pubs)
        try:
            while True:
                batch: list[BagMessage] = []
                lap = 0
                for msg in self.bag.messages(topics, self._start_ns, self._end_ns):
                    batch.append(msg)
                    lap += 1
                    if len(batch) == _BATCH:
                        if not self._put(batch):
                            return
                        batch = []
                if lap == 0:  # a lap of nothing would repeat for ever with loop
                    start, end = (x * 1e-9 for x in self.window_ns)
                    raise BagError(
                        f"nothing to play: no message of {sorted(topics)} between {start:.3f} s "
                        f"and {end:.3f} s of '{self.config.bag_path}'"
                    )
                if (batch and not self._put(batch)) or not self.config.loop:
                    break
                if not self._put(_LAP):
                    return
        except BagError as err:
            self._put(err)
            return
        self._put(_END)

    # --- playback thread ------------------------------------------------------------------------
    def _wait_until(self, due_ns: int, origin_ns: int) -> int:
        """Sleep, then busy-wait, until ``due_ns`` (perf_counter) honouring pauses.

        Returns the schedule origin, shifted by the length of any pause [ns].
        """
        spin_ns = round(self.config.spin_window * 1e9)
        while not self._stop.is_set():
            if not self._running.is_set():
                self._running.wait(0.1)
                if self._running.is_set() and self._paused_at is not None:
                    # Only the paused time since the schedule's origin delays it: a replay
                    # started paused was paused before its origin was taken (while the node was
                    # built and its thread started), which shifted /clock before the bag's start.
                    shift = time.perf_counter_ns() - max(self._paused_at, origin_ns)
                    origin_ns, due_ns, self._paused_at = origin_ns + shift, due_ns + shift, None
                continue
            remaining = due_ns - time.perf_counter_ns()
            if remaining <= 0:
                break
            if self._clock_pub is not None and remaining > self._clock_period_ns + spin_ns:
                self._wake.wait(self._clock_period_ns * 1e-9)
                self._publish_clock(min(time.perf_counter_ns(), due_ns), origin_ns)
            elif remaining > spin_ns:
                self._wake.wait((remaining - spin_ns) * 1e-9)
            else:
                while time.perf_counter_ns() < due_ns:
                    pass
            self._wake.clear()
        return origin_ns

    def _publish_clock(self, now_ns: int, origin_ns: int) -> None:
        """Publish the bag time of wall time ``now_ns`` on /clock, at most at clock_frequency.

        Callers pass at most the next message's due time, so /clock never runs ahead of the bag.
        """
        assert self._clock_pub is not None
        if now_ns - self._last_clock_ns < self._clock_period_ns:
            return
        self._last_clock_ns = now_ns
        bag_ns = self._start_ns + round((now_ns - origin_ns) * self.config.rate)
        self._clock_pub.publish(Clock(clock=time_from_ns(bag_ns)))

    def _publish(self, msg: BagMessage) -> bool:
        """Publish one recorded message; ``False`` when the context went down (Ctrl-C) meanwhile,
        which ends playback quietly rather than with "publisher's context is invalid"."""
        try:
            self._topic_pubs[msg.topic].publish(msg.data)
        except Exception:
            if self.context.ok() and not self._stop.is_set():
                raise
            return False
        return True

    def _play(self) -> None:
        rate = self.config.rate
        period_ns = round(self.config.progress_period * 1e9)
        self._wait_until(time.perf_counter_ns(), time.perf_counter_ns())
        origin_ns = time.perf_counter_ns()
        next_progress = origin_ns + period_ns
        lap_published = 0
        while not self._stop.is_set():
            try:
                item = self._queue.get(timeout=0.1)
            except queue.Empty:
                continue
            if isinstance(item, BagError):
                self.get_logger().error(f"{item}")
                self.exit_code = 1
                return
            if item == _END:
                self.get_logger().info(f"finished: {self.published} messages played")
                self.exit_code = 0
                return
            if item == _LAP:
                origin_ns, lap_published = time.perf_counter_ns(), 0
                self._progress = (0, self._start_ns)
                self.get_logger().info("end of bag reached: looping")
                continue
            assert isinstance(item, list)
            for msg in item:
                due = origin_ns + round((msg.log_time_ns - self._start_ns) / rate)
                if due > time.perf_counter_ns() or not self._running.is_set():
                    shifted = self._wait_until(due, origin_ns)
                    due, origin_ns = due + shifted - origin_ns, shifted
                    if self._stop.is_set():
                        return
                if self._clock_pub is not None and self.context.ok():
                    self._publish_clock(due, origin_ns)  # the message's bag time, never ahead
                start = time.perf_counter_ns()
                if not self._publish(msg):
                    return
                if self.timing is not None:
                    self.timing.append((msg.topic, due, start, time.perf_counter_ns()))
                self.published += 1
                lap_published += 1
                self._progress = (lap_published, msg.log_time_ns)
            now = time.perf_counter_ns()
            if now >= next_progress:
                next_progress = now + period_ns
                start_ns, end_ns = self.window_ns
                reached = (self._progress[1] - start_ns) * 1e-9
                self.get_logger().info(
                    f"played {lap_published} messages, {reached:.1f}/"
                    f"{(end_ns - start_ns) * 1e-9:.1f} s of bag time "
                    f"({100 * self.progress():.0f} %)"
                )

    def destroy_node(self) -> None:
        """Stop the reader and playback threads, then destroy the node."""
        self._stop.set()
        self._running.set()
        self._wake.set()
        for thread in (self._player, self._reader):
            thread.join(timeout=2.0)
        self.bag.close()
        super().destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``replay_node``."""
    # Hand the interpreter lock over quickly between the reader and the playback thread, so a
    # decompressing reader delays a due message by at most ~0.1 ms instead of the default 5 ms.
    sys.setswitchinterval(1e-4)
    return run_node(ReplayNode, argv)


if __name__ == "__main__":
    sys.exit(main())
