"""How the nodes read their inputs: the planner's polled subscriptions are never spun by the
executor (so the planning thread's share does not shrink as the input rates grow, issue 14), and
a draining subscription hands every queued message over in order."""

from __future__ import annotations

from typing import Any

from ros_harness import RosHarness
from sensor_msgs.msg import JointState

from imu_ipp_ros.ros import msgs
from imu_ipp_ros.ros.subscriptions import PolledSubscription, subscribe_draining

TOPIC = "/subscriptions_test/joint_states"


def _publish(ros: RosHarness, n: int) -> None:
    pub = ros.node("publisher").create_publisher(JointState, TOPIC, 1000)
    assert ros.wait_for(lambda: pub.get_subscription_count() > 0, 60.0)
    for k in range(n):
        pub.publish(msgs.joint_state_to_msg(float(k), ["j"], [float(k)]))


def test_the_executor_never_takes_a_polled_message_and_take_drains_them_in_order(
    ros: RosHarness,
) -> None:
    """300 joint states published while the harness spins the listener's node: the executor
    takes none of them (a subscription it waited on would consume each one with a callback, the
    per-message cost that starved the planner at 125 Hz joints + 200 Hz estimates); ``take``
    returns all of them, oldest first, and then nothing; ``latest`` is the newest one."""
    node = ros.node("listener")
    polled = PolledSubscription(node, JointState, TOPIC, depth=1000)
    _publish(ros, 300)
    got: list[Any] = []

    def taken() -> int:
        got.extend(polled.take())
        return len(got)

    assert ros.wait_for(lambda: taken() >= 300, 60.0)
    assert [m.position[0] for m in got] == [float(k) for k in range(300)]
    assert polled.take() == [] and polled.latest() is None
    _publish(ros, 3)
    assert ros.wait_for(lambda: taken() >= 303, 60.0)
    assert got[-1].position[0] == 2.0


def test_a_draining_subscription_hands_over_every_message_in_order(ros: RosHarness) -> None:
    """Every message reaches the handler once, in publication order, with its MessageInfo."""
    node = ros.node("listener")
    seen: list[tuple[float, int]] = []
    subscribe_draining(
        node,
        JointState,
        TOPIC,
        lambda m, info: seen.append((m.position[0], info["source_timestamp"])),
        depth=1000,
        limit=25,
    )
    _publish(ros, 300)
    assert ros.wait_for(lambda: len(seen) >= 300, 60.0)
    assert [p for p, _ in seen] == [float(k) for k in range(300)]
    stamps = [s for _, s in seen]
    assert stamps == sorted(stamps) and stamps[0] > 0
