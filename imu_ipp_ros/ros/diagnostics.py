"""``/diagnostics`` for every node: one ``diagnostic_msgs/DiagnosticStatus`` a second.

A node gives a function returning its :class:`Status` (level, a one-line message, key/value pairs);
:class:`DiagnosticsPublisher` publishes it as a ``DiagnosticArray`` on ``/diagnostics`` from a
steady-clock timer, so it keeps reporting when simulated time stands still (no ``/clock`` yet).
The status is named ``<node name>: <what>`` as ``diagnostic_aggregator`` expects, and stamped with
the node's clock.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from . import topics

__all__ = ["ERROR", "OK", "WARN", "DiagnosticsPublisher", "Status", "status_message"]

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


@dataclass(frozen=True)
class Status:
    """What a node reports.

    Attributes:
        level: ``OK``, ``WARN`` or ``ERROR`` (``diagnostic_msgs/DiagnosticStatus`` levels).
        message: One line: what the node is doing, or why not.
        values: Further figures, key -> value (strings as published).
    """

    level: bytes
    message: str
    values: Mapping[str, str] = field(default_factory=dict)


def status_message(node: Node, what: str, status: Status) -> DiagnosticArray:
    """The ``DiagnosticArray`` of one node's status, stamped with the node's clock."""
    item = DiagnosticStatus(
        level=status.level,
        name=f"{node.get_name()}: {what}",
        message=status.message,
        hardware_id=node.get_fully_qualified_name(),
        values=[KeyValue(key=str(k), value=str(v)) for k, v in status.values.items()],
    )
    msg = DiagnosticArray(status=[item])
    msg.header.stamp = node.get_clock().now().to_msg()
    return msg


class DiagnosticsPublisher:
    """Publishes ``status()`` on ``/diagnostics`` every ``period`` wall seconds.

    Args:
        node: The node reporting.
        what: Short name of what is reported (e.g. ``"planning"``).
        status: Called at every period; must be cheap.
        period: Publication period [s] (1 s: the ROS diagnostics convention).
    """

    def __init__(
        self, node: Node, what: str, status: Callable[[], Status], period: float = 1.0
    ) -> None:
        self.node, self.what, self.status = node, what, status
        self.publisher = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = node.create_timer(period, self.publish, clock=steady)

    def publish(self) -> None:
        """Publish the current status now."""
        self.publisher.publish(status_message(self.node, self.what, self.status()))
