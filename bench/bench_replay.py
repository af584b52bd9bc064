"""Benchmark replay_node: throughput with no rate limit, and publish-time lateness at rates 1 and 4.

Run: ``.venv/bin/python bench/bench_replay.py [--duration 20] [--no-subscriber]``.

1. Max speed: the whole phidgets bag (27 928 messages, zstd chunks) at ``rate = 1e9``; messages/s
   from resume to the end (reader thread decompressing ahead, playback thread publishing bytes).
2. Rates 1 and 4: the 250 Hz ``/imu/data_raw`` topic; lateness = time ``publish`` is called minus
   the scheduled time (p50, p90, p99, max) and drift = change of the median lateness from the
   first to the last fifth of the run per minute [ms/min] (medians, so that one scheduler stall
   does not tilt it as it tilts a least-squares slope);
   the median duration of the publish call itself (DDS hand-over to the listener) is printed
   beside it.
3. A bare loop doing the same hybrid sleep + spin to the same schedule (250 Hz x rate), with no
   ROS, in the same process right after each replay: what the machine's scheduler alone costs.

A separate listener process subscribes to every topic (raw bytes) so publishing goes through DDS to
a real reader; its received count is printed.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from imu_ipp_ros.ros.replay_node import ReplayNode

# ../shared/data/bags next to the checkout, or $IMU_IPP_BAGS (as the tests look for them).
BAGS = Path(
    os.environ.get("IMU_IPP_BAGS", Path(__file__).resolve().parents[2] / "shared" / "data" / "bags")
)
BAG = BAGS / "phidgets_imu_upside_down"
TOPIC = "/imu/data_raw"

LISTENER = textwrap.dedent(
    """
    import sys, rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu, MagneticField
    rclpy.init()
    node = rclpy.create_node("bench_listener")
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    count = [0]
    def cb(_msg): count[0] += 1
    node.create_subscription(Imu, "/imu/data_raw", cb, qos, raw=True)
    node.create_subscription(MagneticField, "/imu/mag", cb, qos, raw=True)
    print("ready", flush=True)
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
            if sys.stdin in __import__("select").select([sys.stdin], [], [], 0)[0]:
                break
    finally:
        print(count[0], flush=True)
    """
)


def _stats_ms(late_ns: np.ndarray) -> tuple[float, float, float, float]:
    ms = late_ns * 1e-6
    return tuple(float(np.percentile(ms, q)) for q in (50, 90, 99, 100))  # type: ignore[return-value]


def _bare_loop(rate_hz: float, duration: float, spin_window: float = 0.002) -> np.ndarray:
    """Lateness [ns] of a sleep-then-spin loop to a fixed schedule (no ROS)."""
    period = round(1e9 / rate_hz)
    spin = round(spin_window * 1e9)
    n = int(duration * rate_hz)
    origin = time.perf_counter_ns()
    late = np.empty(n, dtype=np.int64)
    for i in range(n):
        due = origin + (i + 1) * period
        remaining = due - time.perf_counter_ns()
        if remaining > spin:
            time.sleep((remaining - spin) * 1e-9)
        while time.perf_counter_ns() < due:
            pass
        late[i] = time.perf_counter_ns() - due
    return late


def _listener() -> subprocess.Popen[str]:
    """Start the listener process and wait until it has subscribed."""
    proc = subprocess.Popen(
        [sys.executable, "-c", LISTENER], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None
    proc.stdout.readline()
    return proc


def _stop(proc: subprocess.Popen[str]) -> str:
    """Stop the listener; returns the number of messages it received."""
    try:
        out, _ = proc.communicate("stop\n", timeout=20)
        return out.strip().splitlines()[-1]
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return "?"


def _run(params: dict[str, object], wait_s: float) -> tuple[ReplayNode, float]:
    node = ReplayNode(
        parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
        + [Parameter("bag_path", value=str(BAG)), Parameter("start_paused", value=True)]
    )
    node.timing = []
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    end = time.monotonic() + 5.0
    while time.monotonic() < end and node._topic_pubs[TOPIC].get_subscription_count() == 0:
        executor.spin_once(timeout_sec=0.05)
    time.sleep(0.5)  # let discovery settle
    t0 = time.perf_counter()
    node.resume()
    deadline = time.monotonic() + wait_s
    while node.exit_code is None and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    elapsed = time.perf_counter() - t0
    executor.remove_node(node)
    return node, elapsed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--duration",
        type=float,
        default=20.0,
        help="bag seconds at rate 1 (rate 4 plays the whole bag)",
    )
    parser.add_argument(
        "--no-subscriber", action="store_true", help="publish with no listener process"
    )
    args = parser.parse_args()
    sys.setswitchinterval(1e-4)  # as replay_node's main()
    rclpy.init()
    rows = []
    listener = None
    try:
        node, elapsed = _run({"rate": 1e9}, 120.0)
        n = node.published
        print(f"max speed, no subscriber: {n} msgs in {elapsed:.3f} s = {n / elapsed:,.0f} msg/s")
        node.destroy_node()
        if not args.no_subscriber:
            listener = _listener()
            node, elapsed = _run({"rate": 1e9}, 120.0)
            got = _stop(listener)
            n = node.published
            print(
                f"max speed, Python listener process: {n} msgs in {elapsed:.3f} s = "
                f"{n / elapsed:,.0f} msg/s (the listener kept up with {got}; KEEP_LAST depth 100 "
                "drops what a slow reader misses, as ros2 bag play does)"
            )
            node.destroy_node()
            listener = _listener()
        for rate, duration in ((1.0, args.duration), (4.0, 0.0)):
            node, elapsed = _run({"rate": rate, "duration": duration}, 120.0)
            timing = np.array([r[1:] for r in node.timing if r[0] == TOPIC], dtype=np.int64)
            late = timing[:, 1] - timing[:, 0]
            call = np.median(timing[:, 2] - timing[:, 1]) * 1e-6
            worst = int(np.argmax(late))
            print(
                f"rate {rate:g}: median duration of the publish call {call:.3f} ms (not in "
                f"lateness); the worst lateness is message {worst} of {len(late)}, "
                f"{(timing[worst, 0] - timing[0, 0]) * 1e-9:.2f} s into the run"
            )
            minutes = (timing[:, 0] - timing[0, 0]) * 1e-9 / 60.0
            drift = _drift_ms_per_min(minutes, late * 1e-6)
            node.destroy_node()
            bare = _bare_loop(250.0 * rate, min(elapsed, 20.0))
            rows.append((f"replay rate {rate:g}", len(late), *_stats_ms(late), drift))
            rows.append(
                (f"bare loop ({250 * rate:g} Hz)", len(bare), *_stats_ms(bare), float("nan"))
            )
    finally:
        rclpy.try_shutdown()
        if listener is not None:
            print(f"listener received {_stop(listener)} messages during the timed runs")
    print(
        f"{'lateness of /imu/data_raw [ms]':<24} {'n':>6} {'p50':>7} {'p90':>7} {'p99':>7} {'max':>7} {'drift ms/min':>12}"
    )
    for name, n, p50, p90, p99, mx, drift in rows:
        print(f"{name:<24} {n:>6} {p50:>7.3f} {p90:>7.3f} {p99:>7.3f} {mx:>7.2f} {drift:>12.4f}")
    return 0


def _drift_ms_per_min(minutes: np.ndarray, late_ms: np.ndarray) -> float:
    """Median lateness of the last fifth minus that of the first, per minute between them."""
    fifth = len(late_ms) // 5
    if fifth == 0 or minutes[-1] <= 0:
        return 0.0
    span = float(np.median(minutes[-fifth:]) - np.median(minutes[:fifth]))
    return float(np.median(late_ms[-fifth:]) - np.median(late_ms[:fifth])) / span


if __name__ == "__main__":
    sys.exit(main())
