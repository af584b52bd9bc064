"""The core.arm package: its re-exports, and that it imports in any order with core.planning."""

from __future__ import annotations

import subprocess
import sys

import imu_ipp_ros.core.arm as arm


def test_every_re_exported_name_is_the_defining_modules_object() -> None:
    """Each name in core.arm.__all__ exists and is the object of the module that defines it."""
    assert len(arm.__all__) == len(set(arm.__all__))
    for name in arm.__all__:
        obj = getattr(arm, name)
        module = getattr(obj, "__module__", None)
        if module is not None and module.startswith("imu_ipp_ros.core.arm."):
            assert getattr(sys.modules[module], name) is obj, name


def test_arm_and_planning_import_in_either_order() -> None:
    """core.arm (which implements planning's validity hook) and core.planning.receding (which
    gates joint motions) import cleanly whichever is imported first."""
    orders = [
        "import imu_ipp_ros.core.arm; import imu_ipp_ros.core.planning.receding",
        "import imu_ipp_ros.core.planning.receding; import imu_ipp_ros.core.arm",
        "from imu_ipp_ros.core.arm.validator import ArmEdgeValidator",
    ]
    for code in orders:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        assert out.returncode == 0, f"{code}: {out.stderr[-2000:]}"
