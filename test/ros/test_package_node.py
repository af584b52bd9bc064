"""The nodes' base: rclpy's mismatch warnings stay on by default and come off only when asked."""

from __future__ import annotations

from rclpy.event_handler import EventHandler
from ros_harness import RosHarness
from std_msgs.msg import String

from imu_ipp_ros.ros.estimator_node import EstimatorNode
from imu_ipp_ros.ros.package_node import PackageNode


def _event_handlers(node: PackageNode) -> int:
    return sum(isinstance(w, EventHandler) for w in node.waitables)


def test_event_handlers_are_rclpys_default_and_left_out_only_on_request(ros: RosHarness) -> None:
    """A node warns of an incompatible peer by default (two handlers per endpoint); with
    ``default_event_callbacks=False`` it has none, and its topics still carry messages."""
    on = ros.add(EstimatorNode, start_parameter_services=False)
    endpoints = len(list(on.publishers)) + len(list(on.subscriptions))
    assert endpoints > 5 and _event_handlers(on) == 2 * endpoints
    quiet = ros.add(
        PackageNode,
        node_name="quiet",
        default_event_callbacks=False,
        start_parameter_services=False,
    )
    got: list[str] = []
    quiet.create_subscription(String, "/quiet_chatter", lambda m: got.append(m.data), 10)
    pub = quiet.create_publisher(String, "/quiet_chatter", 10)
    assert _event_handlers(quiet) == 0

    def delivered() -> bool:
        pub.publish(String(data="hi"))  # again until discovery has matched the two
        return bool(got)

    assert ros.wait_for(delivered, 5.0) and got[0] == "hi"
