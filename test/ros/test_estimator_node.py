"""estimator_node on a replayed real bag and on bad input."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import RosHarness
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Float64MultiArray

from imu_ipp_ros.ros import msgs
from imu_ipp_ros.ros.bag import BagReader, decode
from imu_ipp_ros.ros.estimator_node import EstimatorNode
from imu_ipp_ros.ros.replay_node import ReplayNode

QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _params(**kw: Any) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in kw.items()]


def _stamp(msg: Odometry) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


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
    odom = msgs.odometry_from_msg(out["odom"][-1], ["world"])
    assert odom.child_frame_id == "imu" and np.all(np.isfinite(odom.p))
    assert np.linalg.norm(odom.p) < 1.0  # a still sensor: no runaway dead-reckoning in 4 s
    biases = msgs.biases_from_msg(out["bias"][-1])
    np.testing.assert_allclose(biases.b_w, gyro_mean, atol=3e-3)
    assert np.all(np.isfinite(biases.b_f)) and np.linalg.norm(biases.b_f) < 0.5
    P = msgs.covariance_from_msg(out["cov"][-1])
    np.testing.assert_allclose(P[12:15, 12:15], biases.P_bw, rtol=1e-12)
    np.testing.assert_allclose(P[9:12, 9:12], biases.P_bf, rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(P) > 0)


def _imu(t: float, accel: tuple[float, float, float], gyro: tuple[float, float, float]) -> Imu:
    msg = Imu()
    msg.header.stamp = msgs.time_from_sec(t)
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
    range_pub.publish(msgs.range_to_msg(11.0, 3, 1.5))
    assert ros.wait_for(lambda: sum(est.rejected.values()) >= 3, 5)
    n = len(out["odom"])
    for k in range(1, 21):
        imu_pub.publish(_imu(10.99 + 0.01 * k, *still))
    assert ros.wait_for(lambda: len(out["odom"]) >= n + 20, 5)
    assert est.rejected == {"imu": 2, "range": 1}
    odom = msgs.odometry_from_msg(out["odom"][-1])
    assert np.all(np.isfinite(odom.p)) and np.linalg.norm(odom.p) < 0.01
    np.testing.assert_allclose(est.filter.state.b_w, still[1], atol=1e-9)  # type: ignore[union-attr]


def test_separate_gyro_and_accel_streams_are_united_and_initialise_the_filter(
    ros: RosHarness,
) -> None:
    """RealSense-style gyro (200 Hz) and accel (62.5 Hz) streams, interleaved in time order,
    initialise the filter with the gyro mean as gyro bias and roll/pitch from the accel."""
    est = ros.add(
        EstimatorNode,
        parameter_overrides=_params(
            separate_imu_streams=True, init_duration=0.5, publish_rate=10.0
        ),
    )
    node = ros.node("realsense")
    gyro = node.create_publisher(Imu, "gyro/sample", QOS)
    accel = node.create_publisher(Imu, "accel/sample", QOS)
    assert ros.wait_for(
        lambda: gyro.get_subscription_count() > 0 and accel.get_subscription_count() > 0, 10
    )
    tilt = np.array([0.0, 9.81 * math.sin(0.1), 9.81 * math.cos(0.1)])  # roll 0.1 rad
    w = (2e-3, 1e-3, -1e-3)
    events = sorted([(0.005 * k, "g") for k in range(200)] + [(0.016 * k, "a") for k in range(63)])
    for t, kind in events:
        if kind == "g":
            gyro.publish(_imu(5.0 + t, (0.0, 0.0, 0.0), w))
        else:
            accel.publish(_imu(5.0 + t, tuple(tilt), (0.0, 0.0, 0.0)))
    assert ros.wait_for(lambda: est.filter is not None, 10)
    assert est.filter is not None and not est.rejected
    np.testing.assert_allclose(est.filter.state.b_w, w, atol=1e-12)
    roll = math.atan2(est.filter.state.R[2, 1], est.filter.state.R[2, 2])
    assert roll == pytest.approx(0.1, abs=1e-9)


def _initialised_with_pose_source(
    ros: RosHarness, **params: Any
) -> tuple[dict[str, list[Any]], EstimatorNode, Any, Any]:
    """An estimator initialised from 0.4 s of still IMU at 1.0-1.39 s, with an IMU and a pose
    publisher connected to it: (listener, node, imu publisher, pose publisher)."""
    out = _listen(ros)
    est = ros.add(
        EstimatorNode,
        parameter_overrides=_params(publish_rate=1000.0, init_duration=0.2, **params),
    )
    node = ros.node("mocap")
    imu_pub = node.create_publisher(Imu, "/imu", QOS)
    pose_pub = node.create_publisher(PoseWithCovarianceStamped, "/pose", 10)
    assert ros.wait_for(
        lambda: imu_pub.get_subscription_count() > 0 and pose_pub.get_subscription_count() > 0, 10
    )
    for k in range(40):
        imu_pub.publish(_imu(1.0 + 0.01 * k, (0.0, 0.0, 9.81), (0.0, 0.0, 0.0)))
    assert ros.wait_for(lambda: est.filter is not None and est.filter.t > 1.39 - 1e-9, 10)
    return out, est, imu_pub, pose_pub


def test_an_unexpected_error_in_an_update_is_counted_and_the_filter_keeps_its_state(
    ros: RosHarness, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A bug inside the filter update (here an injected ZeroDivisionError) drops that message:
    it is counted, the filter keeps its last good covariance and the node keeps publishing."""
    out, est, imu_pub, pose_pub = _initialised_with_pose_source(ros)
    assert est.filter is not None
    P_before = est.filter.P.copy()

    def broken(*_: Any) -> None:
        raise ZeroDivisionError("injected")

    monkeypatch.setattr(est.filter, "update", broken)
    pose_pub.publish(msgs.pose_to_msg(1.395, np.zeros(3), np.eye(3), np.eye(6) * 1e-6, "world"))
    assert ros.wait_for(lambda: est.rejected.get("pose") == 1, 5)
    np.testing.assert_array_equal(est.filter.P, P_before)
    n = len(out["odom"])
    imu_pub.publish(_imu(1.40, (0.0, 0.0, 9.81), (0.0, 0.0, 0.0)))
    assert ros.wait_for(lambda: len(out["odom"]) > n, 5)


def test_pose_update_shrinks_the_position_covariance(ros: RosHarness) -> None:
    """After initialisation, a PoseWithCovarianceStamped of the sensor frame with 1 mm position
    std cuts the published IMU position std from 0.5 m to below 2 mm (the extrinsic lever arm is
    known to 0.1 mm here; with the default 1 cm it would bound the IMU position at ~1 cm)."""
    out, est, imu_pub, pose_pub = _initialised_with_pose_source(ros, sigma_r0=0.5, sigma_c0=1e-4)
    assert est.filter is not None
    before = np.sqrt(np.diag(est.filter.P)[:3])
    cov = np.diag([1e-6] * 3 + [1e-4] * 3)
    pose_pub.publish(msgs.pose_to_msg(1.4, np.zeros(3), np.eye(3), cov, "world"))
    assert ros.wait_for(lambda: np.sqrt(np.diag(est.filter.P)[:3]).max() < 2e-3, 5)  # type: ignore[union-attr]
    assert before.min() > 0.4 and not est.rejected
    imu_pub.publish(_imu(1.401, (0.0, 0.0, 9.81), (0.0, 0.0, 0.0)))
    # odometry published before the update may still be in flight: wait for the message stamped
    # at the new IMU sample. The 11 ms of prediction since the last IMU sample (1.39 s) add what
    # one pose update leaves unobserved (velocity, accelerometer bias), so the bound is 1 cm.
    assert ros.wait_for(lambda: bool(out["odom"]) and _stamp(out["odom"][-1]) > 1.401 - 1e-6, 5)
    assert math.sqrt(out["odom"][-1].pose.covariance[0]) < 1e-2


def test_shipped_estimator_yaml_starts_the_node(tmp_path: Path) -> None:
    """config/estimator.yaml as a real --params-file gives the node its noise and init values."""
    import rclpy
    import yaml
    from rclpy.context import Context

    repo = Path(__file__).resolve().parents[2]
    shipped = yaml.safe_load((repo / "config" / "estimator.yaml").read_text())["estimator_node"][
        "ros__parameters"
    ]
    context = Context()
    rclpy.init(
        args=["x", "--ros-args", "--params-file", str(repo / "config" / "estimator.yaml")],
        context=context,
    )
    try:
        node = EstimatorNode(context=context)
        assert node.config.noise.accel_noise_std == shipped["noise"]["accel_noise_std"]
        assert node.config.init_duration == shipped["init_duration"]
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_odometry_starts_at_the_configured_initial_position_and_yaw(ros: RosHarness) -> None:
    """With ``initial_position`` and ``initial_yaw`` set, the first published odometry of a still,
    tilted IMU is at that position with that yaw, while roll still comes from gravity and the gyro
    bias from the still period; ``R = R_z(yaw) R_y(pitch) R_x(roll)``."""
    out = _listen(ros)
    p0, yaw0 = [0.61, 0.11, 0.26], 3.0
    ros.add(
        EstimatorNode,
        parameter_overrides=_params(
            publish_rate=1000.0, init_duration=0.2, initial_position=p0, initial_yaw=yaw0
        ),
    )
    imu_pub = ros.node("imu_source").create_publisher(Imu, "/imu", QOS)
    assert ros.wait_for(lambda: imu_pub.get_subscription_count() > 0, 10)
    f = (0.0, 9.81 * math.sin(0.2), 9.81 * math.cos(0.2))  # roll 0.2 rad
    for k in range(40):
        imu_pub.publish(_imu(2.0 + 0.01 * k, f, (1e-3, 0.0, 0.0)))
    assert ros.wait_for(lambda: len(out["odom"]) > 0, 10)
    odom = msgs.odometry_from_msg(out["odom"][0])
    np.testing.assert_allclose(odom.p, p0, atol=1e-6)
    R = odom.R
    assert math.atan2(R[1, 0], R[0, 0]) == pytest.approx(yaw0, abs=1e-6)
    assert math.atan2(R[2, 1], R[2, 2]) == pytest.approx(0.2, abs=1e-6)


def test_initial_position_with_two_values_is_rejected_by_name(ros: RosHarness) -> None:
    """An ``initial_position`` that is not three finite numbers stops start-up with its name."""
    from imu_ipp_ros.core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"'initial_position' = \(1\.0, 2\.0\) must have 3"):
        ros.add(EstimatorNode, parameter_overrides=_params(initial_position=[1.0, 2.0]))
