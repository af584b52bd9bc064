"""How the demo's simulated time passes while the planner plans (``demo_driver.Driver``)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from imu_ipp_ros.core.errors import ConfigError
from imu_ipp_ros.demo_driver import Driver


class _Arm:
    def __init__(self) -> None:
        self.steps = 0
        self.last_counts: dict[str, int] = {}

    def advance(self, dt: float) -> None:
        self.steps += 1


def _driver(pace: str, dt: float) -> tuple[Driver, _Arm, SimpleNamespace]:
    arm, planner = _Arm(), SimpleNamespace(busy=False)
    recorder = SimpleNamespace(counts={})
    estimator = SimpleNamespace(imu_stats=SimpleNamespace(received=0))
    return Driver(arm, estimator, planner, recorder, 100, dt, pace), arm, planner


def test_lockstep_stops_simulated_time_while_planning() -> None:
    driver, arm, planner = _driver("lockstep", 1e-9)
    assert driver.tick() and arm.steps == 1
    planner.busy = True
    assert not any(driver.tick() for _ in range(20))
    planner.busy = False
    assert driver.tick() and arm.steps == 2


def test_realtime_keeps_the_arm_moving_at_wall_clock_pace_while_planning() -> None:
    driver, arm, planner = _driver("realtime", 1e-9)  # one step is due after 1 ns of wall time
    planner.busy = True
    assert driver.tick() and driver.tick() and arm.steps == 2
    slow, slow_arm, slow_planner = _driver("realtime", 30.0)  # 30 s per step: none due yet
    assert slow.tick()  # not planning: as fast as the nodes keep up
    slow_planner.busy = True
    assert not slow.tick() and slow_arm.steps == 1


def test_an_unknown_pace_is_refused_with_the_choices() -> None:
    with pytest.raises(
        ConfigError, match=r"pace must be one of \('realtime', 'lockstep'\), got 'fast'"
    ):
        _driver("fast", 0.04)
