"""ros.msgs.time: stamps and durations."""

from __future__ import annotations

import math

import pytest
from builtin_interfaces.msg import Duration

from imu_ipp_ros.core.errors import NonFiniteError, TimestampError
from imu_ipp_ros.ros import msgs


def test_time_round_trips_through_nanoseconds_and_seconds() -> None:
    """ns -> Time -> ns is exact; seconds round to the nanosecond; bad times are rejected."""
    for ns in (0, 1, 999_999_999, 1_360_242_236_211_477_457):
        assert msgs.time_to_ns(msgs.time_from_ns(ns)) == ns
    assert msgs.time_to_ns(msgs.time_from_sec(47.58)) == 47_580_000_000
    with pytest.raises(TimestampError, match="outside builtin_interfaces/Time"):
        msgs.time_from_ns(-1)
    with pytest.raises(NonFiniteError, match="time nan s is not finite"):
        msgs.time_from_sec(math.nan)


def test_duration_splits_seconds_into_whole_seconds_and_nanoseconds() -> None:
    """1.25 s is (1 s, 250 000 000 ns); 0.9999999996 s rounds up to (1 s, 0 ns); back to seconds."""
    d = msgs.duration_from_sec(1.25)
    assert (d.sec, d.nanosec) == (1, 250_000_000)
    d = msgs.duration_from_sec(0.9999999996)
    assert (d.sec, d.nanosec) == (1, 0)
    assert msgs.duration_to_sec(Duration(sec=3, nanosec=500)) == 3 + 500e-9
