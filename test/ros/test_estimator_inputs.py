"""estimator_node at the real IMU rate (its own process, replaying the real bag in both layouts)
and on hostile input: a sample beyond the sensor's range, a gap in the stream."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import RosHarness
from sensor_msgs.msg import Imu

from imu_ipp_ros.ros import msgs
from imu_ipp_ros.ros.estimator_node import EstimatorNode
from imu_ipp_ros.ros.replay_node import ReplayNode

QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
SECONDS = 6.0  # of the bag, at rate 1: 1500 samples at 250 Hz


def _diagnostics(ros: RosHarness) -> dict[str, dict[str, str]]:
    """The latest /diagnostics values (plus ``message``) by node name, kept up to date."""
    latest: dict[str, dict[str, str]] = {}

    def keep(msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            latest[status.name.split(":")[0]] = {**values, "message": status.message}

    ros.node("diagnostics_listener").create_subscription(DiagnosticArray, "/diagnostics", keep, 50)
    return latest


def _replay_into_estimator_process(
    ros: RosHarness, bag: Path, topics: list[str], *estimator_args: str
) -> tuple[ReplayNode, dict[str, str]]:
    """Start estimator_node as a process, replay ``SECONDS`` of ``bag`` at the recorded rate into
    it once it listens, and return the replay node and the estimator's final diagnostics."""
    diag = _diagnostics(ros)
    est = ros.process("imu_ipp_ros.ros.estimator_node", "-p", "publish_rate:=20.0", *estimator_args)
    assert ros.wait_for(lambda: "estimator_node" in diag, 60.0), ros.output(est)
    replay = ros.add(
        ReplayNode,
        parameter_overrides=[
            Parameter("bag_path", value=str(bag)),
            Parameter("topics", value=topics),
            Parameter("duration", value=SECONDS),
            Parameter("start_paused", value=True),
            Parameter("qos_depth", value=5000),
        ],
    )
    pubs = list(replay._topic_pubs.values())
    assert ros.wait_for(lambda: all(p.get_subscription_count() > 0 for p in pubs), 60.0)
    assert ros.trigger("/replay_node/resume").success
    assert ros.wait_for(lambda: replay.exit_code is not None, 60.0)
    sent = _count(replay, topics[0])  # the stream the estimator counts (united, or the gyro)
    done = ros.wait_for(lambda: int(diag["estimator_node"].get("imu received", -1)) >= sent, 120.0)
    assert done, (sent, diag["estimator_node"], ros.output(est))
    return replay, diag["estimator_node"]


def _count(replay: ReplayNode, topic: str) -> int:
    """Messages of ``topic`` the replay published (its window of the bag)."""
    start, end = replay.window_ns
    return sum(1 for _ in replay.bag.messages([topic], start, end))


def test_the_real_250_hz_bag_is_integrated_without_dropping_a_sample(
    ros: RosHarness, bags_dir: Path
) -> None:
    """6 s of the real phidgets bag at its recorded 250 Hz into estimator_node's own process:
    every sample arrives and is integrated (none dropped, no gap bridged, nothing rejected).
    Before, the MultiThreadedExecutor fell seconds behind, its queue overflowed and it reported
    'IMU gap' 14-23 times in 20 s. Its lag is in /diagnostics (bench_estimator_rate measures it)."""
    replay, diag = _replay_into_estimator_process(
        ros, bags_dir / "phidgets_imu_upside_down", ["/imu/data_raw"], "-p",
        "imu_topic:=/imu/data_raw",
    )  # fmt: skip
    sent = _count(replay, "/imu/data_raw")
    assert sent > 0.9 * 250 * SECONDS
    assert int(diag["imu received"]) == sent
    assert 0 < sent - int(diag["integrated"]) <= 250 * 1.2  # only the 1 s still period before init
    assert diag["imu gaps"] == "0" and not any(k.startswith("rejected") for k in diag), diag
    assert "lag p50/p99/max [ms]" in " ".join(diag), diag


def test_the_realsense_layout_of_the_same_bag_is_united_without_drops(
    ros: RosHarness, bags_dir: Path
) -> None:
    """The same real samples as RealSense publishes them (gyro 250 Hz and accel 62.5 Hz on their
    own topics): the filter initialises during the replay and every gyro sample is interpolated
    and integrated (before: it initialised only after the replay ended, with 0.3-0.7 s gaps)."""
    gyro, accel = "/camera/camera/gyro/sample", "/camera/camera/accel/sample"
    replay, diag = _replay_into_estimator_process(
        ros, bags_dir / "phidgets_realsense_layout", [gyro, accel], "-p",
        "separate_imu_streams:=true", "-p", f"gyro_topic:={gyro}", "-p", f"accel_topic:={accel}",
    )  # fmt: skip
    sent = _count(replay, gyro)
    assert int(diag["imu received"]) == sent > 0.9 * 250 * SECONDS
    assert diag["message"].startswith("estimating"), diag
    assert diag["gyro samples not interpolated"] == "0"
    assert sent - int(diag["integrated"]) <= 250 * 1.2  # only the still period before init
    assert diag["imu gaps"] == "0" and not any(k.startswith("rejected") for k in diag), diag


def _imu(t: float, accel: tuple[float, float, float], gyro: tuple[float, ...] = (0, 0, 0)) -> Imu:
    return msgs.imu_to_msg(t, accel, gyro, "imu")


def _still_estimator(ros: RosHarness, **params: Any) -> tuple[EstimatorNode, Any]:
    """An estimator initialised from 0.5 s of still IMU at 100 Hz (t = 10.00 .. 10.49 s), and a
    connected IMU publisher."""
    est = ros.add(
        EstimatorNode,
        parameter_overrides=[
            Parameter(k, value=v) for k, v in {"init_duration": 0.3, **params}.items()
        ],
    )
    pub = ros.node("imu_source").create_publisher(Imu, "/imu", QOS)
    assert ros.wait_for(lambda: pub.get_subscription_count() > 0, 10)
    for k in range(50):
        pub.publish(_imu(10.0 + 0.01 * k, (0.0, 0.0, 9.81)))
    assert ros.wait_for(lambda: est.filter is not None and est.filter.t > 10.485, 10)
    return est, pub


def test_a_sample_beyond_the_sensor_range_is_rejected_and_counted(ros: RosHarness) -> None:
    """One 1e6 m/s^2 sample (before: integrated, the estimate 59 km off 3 s later) is rejected as
    'imu out of range' with a warning naming accel_range; 3 s of still IMU later the estimate
    is where it was."""
    est, pub = _still_estimator(ros)
    pub.publish(_imu(10.5, (1e6, 0.0, 9.81)))
    pub.publish(_imu(10.51, (0.0, 0.0, 9.81), (0.0, 50.0, 0.0)))  # 2865 deg/s: beyond 2000
    for k in range(2, 300):
        pub.publish(_imu(10.5 + 0.01 * k, (0.0, 0.0, 9.81)))
    assert ros.wait_for(lambda: est.filter is not None and est.filter.t > 13.485, 10)
    assert est.rejected == {"imu accel out of range": 1, "imu gyro out of range": 1}
    assert any(
        "beyond the sensor's range +-156.906 m/s^2 (accel_range)" in w for w in est.guard.warnings
    )
    assert any("(gyro_range)" in w for w in est.guard.warnings)
    assert est.filter is not None and np.linalg.norm(est.filter.state.r) < 0.05


def test_a_gap_is_bridged_and_grows_the_covariance(ros: RosHarness) -> None:
    """A 0.5 s hole in a 100 Hz stream (max_dt 0.1 s) is bridged: counted, warned about with the
    position std before and after, and the covariance grows by the noise over the gap (before,
    the filter restarted integration keeping the covariance as if nothing had been missed)."""
    est, pub = _still_estimator(ros)
    assert est.filter is not None
    P_before = est.filter.P
    pub.publish(_imu(10.99, (0.0, 0.0, 9.81)))
    assert ros.wait_for(lambda: est.filter is not None and est.filter.t > 10.985, 10)
    P_after = est.filter.P
    assert est.imu_stats.gaps == 1 and math.isclose(est.imu_stats.longest_gap, 0.5, abs_tol=1e-6)
    assert np.all(np.diag(P_after)[:9] > np.diag(P_before)[:9])
    velocity_growth = P_after[5, 5] - P_before[5, 5]
    noise = est.config.noise
    assert velocity_growth >= noise.accel_noise_std**2 * 0.5 / noise.rate_hz
    assert any(
        "IMU gap of 0.500 s > max_dt 0.1 s" in w and "bridged" in w for w in est.guard.warnings
    )


def test_ranges_without_a_map_are_said_once_and_counted(ros: RosHarness) -> None:
    """The shipped estimator.yaml next to arm_sim: ranges arrive but no 'landmarks' are set. One
    warning says so (before: one a second, for ever); every range is counted in rejected."""
    from sensor_msgs.msg import Range

    est, _ = _still_estimator(ros)
    lines: list[str] = []
    real = est.get_logger()

    class Counting:
        def warning(self, text: str) -> None:
            lines.append(text)

    est.get_logger = lambda: Counting()  # type: ignore[method-assign]
    pub = ros.node("ranges").create_publisher(Range, "/ranges", 100)
    assert ros.wait_for(lambda: pub.get_subscription_count() > 0, 10)
    for k in range(60):
        pub.publish(msgs.range_to_msg(10.5 + 0.05 * k, k % 8, 1.5))
    assert ros.wait_for(lambda: est.rejected.get("range", 0) == 60, 10)
    est.get_logger = lambda: real  # type: ignore[method-assign]
    assert len(lines) == 1 and "no 'landmarks' parameter is set" in lines[0]
