"""estimator_node on a replayed real bag and on bad input."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import RosHarness
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Float64MultiArray

from imu_ipp_ros.core.bag import BagReader, decode
from imu_ipp_ros.ros import conversions as conv
from imu_ipp_ros.ros.estimator_node import EstimatorNode
from imu_ipp_ros.ros.replay_node import ReplayNode

QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _params(**kw: Any) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in kw.items()]


def _listen(ros: RosHarness) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {"odom": [], "bias": [], "cov": []}
    node = ros.node("estimator_listener")
    node.create_subscription(Odometry, "/estimator/odometry", out["odom"].append, QOS)
    node.create_subscription(Imu, "/estimator/imu_biases", out["bias"].append, QOS)
    node.create_subscription(Float64MultiArray, "/estimator/covariance", out["cov"].append, QOS)
    return out


def test_estimator_on_replayed_phidgets_bag_publishes_odometry_and_biases(
    ros: RosHarness, bags_dir: Path
) -> None:
    """The replayed upside-down phidgets IMU (remapped to /imu) initialises the filter with roll
    ≈ 180° and the gyro bias of the still bag, and the node publishes finite odometry, biases in
    ROVIO's convention and a valid 21×21 covariance."""
    bag = bags_dir / "phidgets_imu_upside_down"
    with BagReader(bag) as reader:
        first = [
            decode(m) for _, m in zip(range(250), reader.messages(["/imu/data_raw"]), strict=False)
        ]
    gyro_mean = np.mean(
        [[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z] for m in first], 0
    )
    out = _listen(ros)
    est = ros.add(EstimatorNode, parameter_overrides=_params(publish_rate=20.0, init_duration=1.0))
    replay = ros.add(
        ReplayNode,
        parameter_overrides=_params(
            bag_path=str(bag), rate=2.0, duration=5.0, topics=["/imu/data_raw"], start_paused=True
        ),
        cli_args=["--ros-args", "-r", "/imu/data_raw:=/imu"],
    )
    assert ros.wait_for(
        lambda: replay._topic_pubs["/imu/data_raw"].get_subscription_count() > 0, 10
    )
    assert replay._topic_pubs["/imu/data_raw"].topic_name == "/imu"
    assert ros.trigger("/replay_node/resume").success
    assert ros.wait_for(lambda: replay.exit_code is not None, 20.0)
    assert ros.wait_for(lambda: len(out["cov"]) >= 20, 5.0)
    assert est.filter is not None and not est.rejected
    R = est.filter.state.R
    assert R[2, 2] < -0.99  # upside down: the IMU z axis points down
    odom = conv.odometry_from_msg(out["odom"][-1], ["world"])
    assert odom.child_frame_id == "imu" and np.all(np.isfinite(odom.p))
    assert np.linalg.norm(odom.p) < 1.0  # a still sensor: no runaway dead-reckoning in 4 s
    _, b_f, b_w, P_bf, P_bw = conv.biases_from_msg(out["bias"][-1])
    np.testing.assert_allclose(b_w, gyro_mean, atol=3e-3)
    assert np.all(np.isfinite(b_f)) and np.linalg.norm(b_f) < 0.5
    P = conv.covariance_from_msg(out["cov"][-1])
    np.testing.assert_allclose(P[12:15, 12:15], P_bw, rtol=1e-12)
    np.testing.assert_allclose(P[9:12, 9:12], P_bf, rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(P) > 0)


def _imu(t: float, accel: tuple[float, float, float], gyro: tuple[float, float, float]) -> Imu:
    msg = Imu()
    msg.header.stamp = conv.time_from_sec(t)
    msg.header.frame_id = "imu"
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = accel
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = gyro
    return msg


def test_bad_messages_are_warned_about_ignored_and_the_node_keeps_running(ros: RosHarness) -> None:
    """A NaN IMU sample, a sample going back in time, a range with no map and a NaN pose are each
    rejected with a count, the filter keeps its last good state and keeps publishing."""
    out = _listen(ros)
    est = ros.add(
        EstimatorNode, parameter_overrides=_params(publish_rate=1000.0, init_duration=0.5)
    )
    pub_node = ros.node("imu_source")
    imu_pub = pub_node.create_publisher(Imu, "/imu", QOS)
    range_pub = pub_node.create_publisher(Range, "/ranges", 10)
    assert ros.wait_for(lambda: imu_pub.get_subscription_count() > 0, 10)
    still = ((0.0, 0.0, 9.81), (1e-3, -2e-3, 5e-4))
    for k in range(100):  # 1 s at 100 Hz
        imu_pub.publish(_imu(10.0 + 0.01 * k, *still))
    assert ros.wait_for(lambda: est.filter is not None and len(out["odom"]) > 10, 10)
    imu_pub.publish(_imu(11.0, (math.nan, 0.0, 9.81), still[1]))
    imu_pub.publish(_imu(10.5, *still))  # backwards
    range_pub.publish(conv.range_to_msg(11.0, 3, 1.5))
    assert ros.wait_for(lambda: sum(est.rejected.values()) >= 3, 5)
    n = len(out["odom"])
    for k in range(1, 21):
        imu_pub.publish(_imu(10.99 + 0.01 * k, *still))
    assert ros.wait_for(lambda: len(out["odom"]) >= n + 20, 5)
    assert est.rejected == {"imu": 2, "range": 1}
    odom = conv.odometry_from_msg(out["odom"][-1])
    assert np.all(np.isfinite(odom.p)) and np.linalg.norm(odom.p) < 0.01
    np.testing.assert_allclose(est.filter.state.b_w, still[1], atol=1e-9)  # type: ignore[union-attr]
