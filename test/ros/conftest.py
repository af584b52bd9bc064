"""Fixtures for in-process rclpy tests (the harness is in ``ros_harness.py``)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from ros_harness import RosHarness


@pytest.fixture
def ros() -> Iterator[RosHarness]:
    """A fresh rclpy context with a spinning executor; nodes are destroyed afterwards."""
    harness = RosHarness()
    try:
        yield harness
    finally:
        harness.close()
