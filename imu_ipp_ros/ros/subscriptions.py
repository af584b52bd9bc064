"""How the nodes read their inputs without an executor round per message.

Two ways, both taking messages from the subscription as ``rclpy.wait_for_message`` does
(``subscription.handle.take_message``):

* :func:`subscribe_draining`: every message matters (the IMU, a recorder): one executor callback
  handles its message and then the ones already queued behind it (up to ``limit``). The executor
  would otherwise rebuild its wait set for every 250 Hz sample, which costs as much as filtering
  it.
* :class:`PolledSubscription`: only the latest matters, and only when the node decides (the
  planner's joint states and estimates, read once per tick).

The planner needs only the latest joint state and the latest estimate when it decides to plan
(every ``tick_period``), but an executor callback per message costs as much at 125 Hz joint states
and 200 Hz estimates as the planning thread can spare: rclpy's executor rebuilds its wait set for
every message, holding the interpreter lock the worker thread plans with, so the planning latency
grew with the input rates (issue 14: 7.6-38.8 s instead of 6-7 s). A :class:`PolledSubscription`
is a normal subscription of the node (remaps, QoS and ``ros2 topic info`` as usual) in a callback
group the executor never waits on; :meth:`PolledSubscription.take` drains it when asked, as
``rclpy.wait_for_message`` takes a message, so the cost follows the tick rate, not the input rate.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

__all__ = ["PolledSubscription", "subscribe_draining"]


class _NeverWaited(CallbackGroup):
    """A callback group whose entities the executor never adds to its wait set."""

    def can_execute(self, entity: Any) -> bool:
        return False

    def beginning_execution(self, entity: Any) -> bool:
        return False

    def ending_execution(self, entity: Any) -> None:
        pass


class PolledSubscription:
    """A subscription read with :meth:`take` (module docstring).

    Args:
        node: The node the subscription belongs to.
        msg_type: The message class.
        topic: The topic (remappable as any).
        depth: Messages kept between two reads (KEEP_LAST); 1 keeps only the latest.
    """

    def __init__(self, node: Node, msg_type: Any, topic: str, depth: int = 1) -> None:
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
        self.subscription = node.create_subscription(
            msg_type, topic, lambda _msg: None, qos, callback_group=_NeverWaited()
        )

    @property
    def topic(self) -> str:
        """The resolved topic name."""
        return self.subscription.topic_name

    def take(self, limit: int = 10_000) -> list[Any]:
        """Every message received since the last call (at most ``limit``), oldest first."""
        sub, out = self.subscription, list[Any]()
        while len(out) < limit:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                break
            out.append(taken[0])
        return out

    def latest(self) -> Any | None:
        """The newest message received since the last call, or ``None``."""
        messages = self.take()
        return messages[-1] if messages else None


def subscribe_draining(
    node: Node,
    msg_type: Any,
    topic: str,
    handle: Callable[[Any, Any], None],
    depth: int,
    limit: int = 25,
    *,
    raw: bool = False,
) -> Any:
    """A subscription whose callback handles its message, then up to ``limit - 1`` queued ones.

    Args:
        node: The node.
        msg_type: The message class.
        topic: The topic.
        handle: ``(message, MessageInfo dict) -> None`` for every message, in arrival order.
        depth: Queue depth (KEEP_LAST).
        limit: Most messages one callback handles, so other callbacks are not held up long.
        raw: Hand ``handle`` the serialized bytes instead of a message (a recorder).

    Returns:
        The rclpy subscription.
    """

    def callback(msg: Any, info: Any) -> None:
        handle(msg, info)
        for _ in range(limit - 1):
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return
            handle(*taken)

    # rclpy passes the MessageInfo to a callback of two arguments (its stub says one).
    sub = node.create_subscription(msg_type, topic, callback, depth, raw=raw)  # type: ignore[arg-type]
    return sub
