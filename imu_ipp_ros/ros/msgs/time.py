"""``builtin_interfaces/Time`` and ``Duration`` <-> integer nanoseconds or float seconds, and headers.

A stamp is an ``int`` of nanoseconds where exactness matters (bags, ``/clock``) and float seconds
[s] everywhere else (``core`` works in float seconds).
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Duration, Time
from std_msgs.msg import Header

from ...core.errors import NonFiniteError, TimestampError

__all__ = [
    "duration_from_sec",
    "duration_to_sec",
    "header",
    "time_from_ns",
    "time_from_sec",
    "time_to_ns",
    "time_to_sec",
]

_NS = 1_000_000_000


def time_to_ns(stamp: Time) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def time_from_ns(ns: int) -> Time:
    """Integer nanoseconds (>= 0) -> ``builtin_interfaces/Time``.

    Raises:
        TimestampError: ``ns`` is negative or beyond the int32 seconds range.
    """
    ns = int(ns)
    if ns < 0 or ns >= 2**31 * _NS:
        raise TimestampError(f"time {ns} ns is outside builtin_interfaces/Time [0, 2^31 s)")
    sec, nanosec = divmod(ns, _NS)
    return Time(sec=sec, nanosec=nanosec)


def time_to_sec(stamp: Time) -> float:
    """``builtin_interfaces/Time`` -> float seconds [s]."""
    return time_to_ns(stamp) * 1e-9


def time_from_sec(t: float) -> Time:
    """Float seconds [s] (finite, >= 0) -> ``builtin_interfaces/Time`` (rounded to 1 ns)."""
    if not math.isfinite(t):
        raise NonFiniteError(f"time {t} s is not finite")
    return time_from_ns(round(t * 1e9))


def duration_to_sec(d: Duration) -> float:
    """``builtin_interfaces/Duration`` -> float seconds [s]."""
    return d.sec + 1e-9 * d.nanosec


def duration_from_sec(t: float) -> Duration:
    """Float seconds [s] -> ``builtin_interfaces/Duration`` (rounded to 1 ns)."""
    sec, nanosec = divmod(round(t * 1e9), _NS)
    return Duration(sec=int(sec), nanosec=int(nanosec))


def header(t: float, frame_id: str) -> Header:
    """A ``std_msgs/Header`` stamped ``t`` [s] in ``frame_id``."""
    return Header(stamp=time_from_sec(t), frame_id=frame_id)
