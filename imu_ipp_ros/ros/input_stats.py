"""How an input stream arrives: message count, rate, end-to-end lag and gaps.

A node notes every message it has handled with the DDS source timestamp of its publication
(``MessageInfo["source_timestamp"]``, the publisher's system clock) and the wall time when the
handling ended: the difference is the *lag*, publication to processed, which includes any time the
message waited in the subscription's queue because the node fell behind. The statistics are kept
over the latest ``window`` messages and reported in the node's diagnostics.

No rclpy here: plain numbers, tested without a node.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable

import numpy as np

from ..core.errors import ConfigError

__all__ = ["StreamStats"]


class StreamStats:
    """Count, rate, lag percentiles and stamp gaps of one stream.

    Args:
        window: Number of latest messages the rate and lag statistics cover; >= 2.
        clock: Wall clock [s] (``time.time``, the clock DDS stamps publications with).
    """

    def __init__(self, window: int = 2500, clock: Callable[[], float] = time.time) -> None:
        if window < 2:
            raise ConfigError(f"window = {window!r} must be >= 2 messages")
        self._clock = clock
        self._lock = threading.Lock()
        self._arrivals: deque[float] = deque(maxlen=window)
        self._lags: deque[float] = deque(maxlen=window)
        self.received = 0
        """Messages handled since the start."""
        self.gaps = 0
        """Stamp gaps noted with :meth:`note_gap`."""
        self.longest_gap = 0.0
        """The longest of them [s]."""

    def note(self, source_timestamp_ns: int | None = None) -> None:
        """One message handled now; ``source_timestamp_ns`` is its publication time [ns]
        (``None`` or 0 when unknown: counted, without a lag)."""
        now = self._clock()
        with self._lock:
            self.received += 1
            self._arrivals.append(now)
            if source_timestamp_ns:
                self._lags.append(now - source_timestamp_ns * 1e-9)

    def note_gap(self, seconds: float) -> None:
        """A gap of ``seconds`` [s] between two consecutive stamps of the stream."""
        with self._lock:
            self.gaps += 1
            self.longest_gap = max(self.longest_gap, float(seconds))

    def rate(self) -> float:
        """Messages per second over the window [Hz] (0 with fewer than two, or none lately)."""
        with self._lock:
            arrivals = list(self._arrivals)
        if len(arrivals) < 2:
            return 0.0
        span = max(self._clock(), arrivals[-1]) - arrivals[0]
        return (len(arrivals) - 1) / span if span > 0 else 0.0

    def lag(self) -> tuple[float, float, float] | None:
        """``(p50, p99, max)`` of the lag over the window [s], or ``None`` before any."""
        with self._lock:
            lags = np.array(self._lags)
        if lags.size == 0:
            return None
        p50, p99 = np.percentile(lags, [50.0, 99.0])
        return float(p50), float(p99), float(lags.max())

    def summary(self) -> dict[str, str]:
        """Diagnostics values: ``received``, ``rate [Hz]``, ``lag p50/p99/max [ms]``, gaps."""
        out = {"received": str(self.received), "rate [Hz]": f"{self.rate():.1f}"}
        lag = self.lag()
        if lag is not None:
            out["lag p50/p99/max [ms]"] = "/".join(f"{1e3 * x:.1f}" for x in lag)
        out["gaps"] = str(self.gaps)
        if self.gaps:
            out["longest gap [s]"] = f"{self.longest_gap:.3f}"
        return out
