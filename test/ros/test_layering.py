"""What the ROS side's shared modules may load: the message conversions, the topic names, the
callback guard and the bag reader need no rclpy (the demo and offline analysis import them)."""

from __future__ import annotations

import subprocess
import sys

import pytest

LIGHT = (
    "imu_ipp_ros.ros.msgs",
    "imu_ipp_ros.ros.topics",
    "imu_ipp_ros.ros.callback_guard",
    "imu_ipp_ros.ros.bag",
    "imu_ipp_ros.demo",
    "imu_ipp_ros.demo_figure",
    "imu_ipp_ros.demo_animation",
    "imu_ipp_ros.demo_progress",
    "imu_ipp_ros.demo_driver",
    "imu_ipp_ros.ros.tf_tree",
)


@pytest.mark.parametrize("module", LIGHT)
def test_module_loads_no_rclpy(module: str) -> None:
    """Importing the module in a fresh interpreter leaves rclpy out of ``sys.modules``."""
    code = (
        f"import sys, {module}\nprint(sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy'))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_the_check_sees_rclpy_when_it_is_loaded() -> None:
    """The same check reports rclpy after a node module is imported (it can fail)."""
    code = "import sys, imu_ipp_ros.ros.node_main\nprint('rclpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"
