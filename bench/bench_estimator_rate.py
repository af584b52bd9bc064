"""Benchmark estimator_node at the real IMU rate: lag and dropped samples on the real bag.

Run: ``.venv/bin/python bench/bench_estimator_rate.py [--duration 20] [--runs 1]``.

The real ``phidgets_imu_upside_down`` bag (250 Hz, united) and its RealSense layout
(``phidgets_realsense_layout``: gyro 250 Hz + accel 62.5 Hz on separate topics) are replayed at
the recorded rate for ``--duration`` seconds into an estimator_node running in a process of its
own, once spun as the nodes are now (``SingleThreadedExecutor``, ``ros/node_main.py``) and once as
before issue 14 (``MultiThreadedExecutor(num_threads=2)``), the reference, in the same run.

Per run: samples the replay sent and the node received (the difference was dropped by an
overflowing queue), gaps the filter bridged, the lag from each sample's publication (DDS source
timestamp) to the end of its handling, p50 / p99 / max over every sample, and the process CPU time
per sample (executor, DDS threads and filter; the lag can stay low only while this times 250 Hz is
well below the CPU share the process gets). ``uptime``'s load average is printed with each run:
on a loaded 2-core machine the lag measures the machine as much as the node.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from imu_ipp_ros.ros.replay_node import ReplayNode

BAGS = Path(
    os.environ.get("IMU_IPP_BAGS", Path(__file__).resolve().parents[2] / "shared" / "data" / "bags")
)
GYRO, ACCEL = "/camera/camera/gyro/sample", "/camera/camera/accel/sample"
LAYOUTS = {
    "united": ("phidgets_imu_upside_down", ["/imu/data_raw"], ["-p", "imu_topic:=/imu/data_raw"]),
    "separate": (
        "phidgets_realsense_layout",
        [GYRO, ACCEL],
        [
            "-p",
            "separate_imu_streams:=true",
            "-p",
            f"gyro_topic:={GYRO}",
            "-p",
            f"accel_topic:={ACCEL}",
        ],
    ),
}

# The estimator in a process of its own, spun by the executor named on its command line; it keeps
# every lag (not just the diagnostics window) and prints them as JSON when told to stop.
CHILD = textwrap.dedent(
    """
    import json, sys, rclpy, numpy as np
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
    from imu_ipp_ros.ros.estimator_node import EstimatorNode
    from imu_ipp_ros.ros.input_stats import StreamStats
    executor_kind, args = sys.argv[1], sys.argv[2:]
    rclpy.init(args=["estimator_node", "--ros-args", *args])
    node = EstimatorNode()
    node.imu_stats._lags = __import__("collections").deque()  # every sample, not a window
    ex = SingleThreadedExecutor() if executor_kind == "single" else MultiThreadedExecutor(2)
    ex.add_node(node)
    print("ready", flush=True)
    import select, time
    cpu = None
    while rclpy.ok() and not select.select([sys.stdin], [], [], 0)[0]:
        n = node.imu_stats.received
        ex.spin_once(timeout_sec=0.05)
        if n == 0 and node.imu_stats.received:
            cpu, first = time.process_time(), node.imu_stats.received
        if node.imu_stats.received != n:
            cpu_end, last = time.process_time(), node.imu_stats.received
    lags = np.array(node.imu_stats._lags)
    per_sample = (cpu_end - cpu) / max(last - first, 1) if cpu is not None else None
    out = {"received": node.imu_stats.received, "gaps": node.imu_stats.gaps,
           "integrated": node.integrated, "rejected": dict(node.rejected),
           "cpu_us": None if per_sample is None else 1e6 * per_sample,
           "lag_ms": np.percentile(lags, [50, 99, 100]).tolist() if lags.size else None}
    print("RESULT " + json.dumps(out), flush=True)
    node.destroy_node()
    """
)


def run(layout: str, executor: str, duration: float) -> dict[str, object]:
    bag, topics, args = LAYOUTS[layout]
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, executor, "-p", "publish_rate:=50.0", *args],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert child.stdout is not None and child.stdin is not None
    assert child.stdout.readline().strip() == "ready"
    context = rclpy.Context()
    rclpy.init(context=context)
    replay = ReplayNode(
        context=context,
        parameter_overrides=[
            Parameter("bag_path", value=str(BAGS / bag)),
            Parameter("topics", value=topics),
            Parameter("duration", value=duration),
            Parameter("start_paused", value=True),
            Parameter("qos_depth", value=5000),
        ],
    )
    executor_ = SingleThreadedExecutor(context=context)
    executor_.add_node(replay)
    end = time.monotonic() + 30
    pubs = list(replay._topic_pubs.values())
    while time.monotonic() < end and not all(p.get_subscription_count() for p in pubs):
        executor_.spin_once(timeout_sec=0.05)
    replay.resume()
    while replay.exit_code is None:
        executor_.spin_once(timeout_sec=0.05)
    start, stop = replay.window_ns
    sent = sum(1 for _ in replay.bag.messages([topics[0]], start, stop))
    time.sleep(1.0 + 0.5 * duration)  # let a lagging estimator drain what it still holds
    child.stdin.write("stop\n")
    child.stdin.flush()
    result = next(json.loads(x[7:]) for x in child.stdout if x.startswith("RESULT "))
    child.wait(timeout=30)
    replay.destroy_node()
    executor_.shutdown()
    rclpy.try_shutdown(context=context)
    return {"sent": sent, **result}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="bag seconds replayed")
    parser.add_argument("--runs", type=int, default=1)
    opts = parser.parse_args()
    # a ROS domain of its own (the child inherits it): other graphs on a shared host stay out
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    print(f"estimator_node on {opts.duration:g} s of the real bag at the recorded rate")
    for layout in LAYOUTS:
        for executor in ("single", "multi"):
            for _ in range(opts.runs):
                r = run(layout, executor, opts.duration)
                lag = r["lag_ms"]
                lag_text = "/".join(f"{1e3 * x:.1f}" for x in lag) if lag else "-"  # type: ignore[union-attr]
                label = (
                    "SingleThreadedExecutor (now)"
                    if executor == "single"
                    else ("MultiThreadedExecutor(2) (before, reference)")
                )
                cpu = "-" if r["cpu_us"] is None else f"{r['cpu_us']:.0f}"
                print(
                    f"{layout:8s} {label:44s} sent {r['sent']:5d} received {r['received']:5d} "
                    f"(dropped {int(r['sent']) - int(r['received'])}) gaps {r['gaps']:3d} "  # type: ignore[call-overload]
                    f"lag p50/p99/max {lag_text} ms, CPU {cpu} us/sample, load "
                    f"{os.getloadavg()[0]:.1f}"
                )


if __name__ == "__main__":
    main()
