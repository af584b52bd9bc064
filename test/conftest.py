"""Shared test setup.

DDS stays on this host and every test session gets its own ROS domain, so parallel CI jobs (or a
developer's running nodes) never cross-talk with the suite. This runs before any test imports rclpy.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ.setdefault("MPLBACKEND", "Agg")

REPO_ROOT = Path(__file__).resolve().parents[1]
# ../shared/data/bags next to the checkout; IMU_IPP_BAGS points elsewhere (a clone in /tmp).
BAGS_DIR = Path(os.environ.get("IMU_IPP_BAGS", REPO_ROOT.parent / "shared" / "data" / "bags"))


@pytest.fixture(scope="session")
def bags_dir() -> Path:
    """The read-only folder of real recorded bags (``../shared/data/bags``)."""
    if not BAGS_DIR.is_dir():
        pytest.fail(
            f"real bags not found at {BAGS_DIR} (expected ../shared/data/bags or $IMU_IPP_BAGS)"
        )
    return BAGS_DIR
