"""Shared arm fixtures: the repository's arm configuration and the UR5 built from it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sine_motion import SineMotion

from imu_ipp_ros.core.arm.config import ArmSettings, load_arm_settings
from imu_ipp_ros.core.arm.ur5 import UR5

ARM_YAML = Path(__file__).resolve().parents[3] / "config" / "arm.yaml"

# A collision-free configuration with the sensor 0.46 m above the table, 0.46 m in front of the base.
Q_HIGH = np.array([0.0, -1.7, 1.5, -1.4, -1.57, 0.0])


@pytest.fixture(scope="session")
def settings() -> ArmSettings:
    """The settings of ``config/arm.yaml``."""
    return load_arm_settings(ARM_YAML)


@pytest.fixture(scope="session")
def arm(settings: ArmSettings) -> UR5:
    """The UR5 with the configured mount, payload and obstacles."""
    return UR5.from_config(settings.arm)


@pytest.fixture(scope="session")
def bare_arm() -> UR5:
    """The UR5 with an identity mount, no payload and no obstacles."""
    return UR5()


@pytest.fixture(scope="session")
def free_q(arm: UR5) -> np.ndarray:
    """300 collision-free configurations of ``arm`` drawn uniformly inside its limits, (300, 6)."""
    rng = np.random.default_rng(7)
    Q = rng.uniform(arm.lower, arm.upper, (3000, 6))
    return Q[~arm.in_collision_many(Q)][:300]


@pytest.fixture(scope="session")
def q_high() -> np.ndarray:
    """A collision-free configuration with the sensor well above the table (6,) [rad]."""
    return Q_HIGH.copy()


@pytest.fixture(scope="session")
def motion(arm: UR5) -> SineMotion:
    """A collision-free joint motion around ``Q_HIGH`` within all limits (peak 1.0 rad/s)."""
    return SineMotion(
        arm,
        Q_HIGH,
        np.array([0.3, 0.2, 0.2, 0.3, 0.3, 0.5]),
        np.array([1.0, 1.3, 0.7, 1.1, 0.9, 1.5]),
    )
