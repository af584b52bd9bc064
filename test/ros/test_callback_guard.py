"""The callback guard: failures are counted and dropped, warnings throttled per cause."""

from __future__ import annotations

import pytest

from imu_ipp_ros.core.errors import ConfigError, InputError
from imu_ipp_ros.ros.callback_guard import CallbackGuard


class FakeLogger:
    """Collects what would be logged."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def warning(self, message: str) -> None:
        self.lines.append(message)


class FakeClock:
    """A steady clock the test advances by hand [s]."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def _guard() -> tuple[CallbackGuard, FakeLogger, FakeClock]:
    logger, clock = FakeLogger(), FakeClock()
    return CallbackGuard(logger, throttle_s=1.0, clock=clock), logger, clock


def _bad(text: str, kind: type[Exception] = InputError) -> None:
    raise kind(text)


def test_a_callback_that_returns_is_passed_through_and_nothing_is_counted() -> None:
    """The guard returns the callback's value and leaves no trace."""
    guard, logger, _ = _guard()
    assert guard.call("imu", lambda a, b: a + b, 2, 3) == 5
    assert guard.rejected == {} and not guard.warnings and not logger.lines


def test_a_failure_is_counted_by_kind_and_named_with_its_context() -> None:
    """One of the package's errors is reported as it is; anything else as unexpected, with its
    type; both return None and are counted under their kind."""
    guard, logger, _ = _guard()
    assert guard.call("imu", _bad, "imu angular_velocity contains NaN") is None
    assert guard.call("/joint_states", _bad, "injected", RuntimeError) is None
    assert guard.rejected == {"imu": 1, "/joint_states": 1}
    assert logger.lines == [
        "ignoring imu: imu angular_velocity contains NaN",
        "ignoring /joint_states after an unexpected RuntimeError: injected",
    ]
    guard.reject("plan", RuntimeError("boom"), action="no trajectory published")
    assert logger.lines[-1] == "no trajectory published after an unexpected RuntimeError: boom"


def test_repeats_of_a_cause_are_logged_once_per_interval_with_the_suppressed_count() -> None:
    """Five NaN samples in 0.5 s give one line; the next one after the interval says 4 were
    suppressed; every warning is still kept and counted."""
    guard, logger, clock = _guard()
    for _ in range(5):
        guard.call("imu", _bad, "NaN")
        clock.now += 0.1
    assert logger.lines == ["ignoring imu: NaN"]
    clock.now += 0.6  # 1.1 s after the first line
    guard.call("imu", _bad, "NaN")
    assert logger.lines[-1] == "ignoring imu: NaN (4 repeats suppressed in the last 1.1 s)"
    assert len(guard.warnings) == 6 and guard.rejected == {"imu": 6}


def test_different_causes_do_not_throttle_each_other() -> None:
    """Another kind, or another exception type of the same kind, or a plain warning of its own
    cause is logged at once while the first cause is being throttled."""
    guard, logger, _ = _guard()
    guard.call("imu", _bad, "NaN")
    guard.call("imu", _bad, "NaN")
    guard.call("range", _bad, "no map")
    guard.call("imu", _bad, "bug", ValueError)
    guard.warn("IMU gap of 0.200 s", cause="imu gap")
    assert logger.lines == [
        "ignoring imu: NaN",
        "ignoring range: no map",
        "ignoring imu after an unexpected ValueError: bug",
        "IMU gap of 0.200 s",
    ]


def test_keyboard_interrupt_is_not_swallowed() -> None:
    """Only ``Exception`` is caught: Ctrl-C still stops the node."""
    guard, _, _ = _guard()

    def interrupt() -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        guard.call("imu", interrupt)


def test_bad_settings_are_refused_by_name() -> None:
    """A negative throttle interval or an empty history is a ConfigError naming it."""
    with pytest.raises(ConfigError, match=r"throttle_s = -1\.0 must be >= 0 \[s\]"):
        CallbackGuard(FakeLogger(), throttle_s=-1.0)
    with pytest.raises(ConfigError, match=r"history = 0 must be >= 1"):
        CallbackGuard(FakeLogger(), history=0)
