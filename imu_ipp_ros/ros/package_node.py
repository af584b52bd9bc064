"""The base of the package's nodes: rclpy's ``Node``, with rclpy's mismatch warnings made optional.

rclpy gives every publisher and subscription two event handlers by default, which log a warning
when a peer with an incompatible QoS or message type appears on the topic. On a rig, where other
nodes join, that warning is how a user learns why no message arrives, so the nodes keep them by
default. Each handler is a waitable, though, and the executor polls every waitable in Python on
every wait. In ``imu-ipp demo`` (:mod:`imu_ipp_ros.demo`) the four nodes share one process and a DDS
domain of their own, so every endpoint is the package's own and no mismatch can appear. There the
handlers were a tenth of the process's CPU: the 30 s demo took 37.1 s without the change and 34.1 s
with it (2026-12-21, 2 cores). ``default_event_callbacks=False`` leaves them out.
"""

from __future__ import annotations

from typing import Any

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node

__all__ = ["PackageNode"]


class PackageNode(Node):
    """A node of this package.

    Args:
        node_name: The node's name.
        default_event_callbacks: Give each publisher and subscription rclpy's default handlers,
            which warn when a peer with an incompatible QoS or type appears. Set it to ``False``
            only where every endpoint on the graph is this process's own (see the module
            docstring).
        **kwargs: rclpy ``Node`` arguments.
    """

    def __init__(self, node_name: str, *, default_event_callbacks: bool = True, **kwargs: Any):
        self._default_event_callbacks = default_event_callbacks  # Node.__init__ creates endpoints
        super().__init__(node_name, **kwargs)

    def create_publisher(self, *args: Any, **kwargs: Any) -> Any:
        if not self._default_event_callbacks:
            kwargs.setdefault(
                "event_callbacks", PublisherEventCallbacks(use_default_callbacks=False)
            )
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, *args: Any, **kwargs: Any) -> Any:
        if not self._default_event_callbacks:
            kwargs.setdefault(
                "event_callbacks", SubscriptionEventCallbacks(use_default_callbacks=False)
            )
        return super().create_subscription(*args, **kwargs)
