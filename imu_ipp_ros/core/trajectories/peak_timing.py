"""Segment durations at which a connector's peak linear acceleration is a given limit.

The trapezoid allocation (:mod:`.time_allocation`) gives every connector the same duration for the
same move; their accelerations then differ by shape (a minimum-snap rest-to-rest segment peaks at
7.5 ``d/T²``, the GP with ℓ/T = 0.5 at 6.5 ``d/T²``). To compare connectors "for the same maximum
acceleration setting" (the paper's words) each segment instead takes the shortest duration on the
sample grid at which *its own* peak ‖a‖ does not exceed ``a_max``, so every connector flies every
segment at (nearly) the same peak acceleration and they differ only in how the acceleration is
distributed over the segment.

For a rest-to-rest segment the accelerations scale as ``1/T²``, so ``T·sqrt(peak / a_max)`` is the
answer in one step; a moving start bends that, and a short search on the grid finishes it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .. import so3
from ..errors import ConfigError
from .connectors import BoundaryConnector
from .time_allocation import trapezoid_duration
from .trajectory import KinematicState

__all__ = ["peak_acceleration", "peak_matched_duration"]

# Scaling steps before the grid search; rest-to-rest needs one, moving starts two or three.
_SCALING_STEPS = 4


def peak_acceleration(
    connector: BoundaryConnector,
    start: KinematicState,
    goal_p: ArrayLike,
    goal_R: ArrayLike,
    duration: float,
) -> float:
    """The largest ‖a‖ over the samples of ``connector``'s segment of ``duration`` [m/s^2]."""
    traj = connector.connect(start, goal_p, goal_R, duration)
    return float(np.linalg.norm(traj.a, axis=1).max())


def peak_matched_duration(
    connector: BoundaryConnector,
    start: KinematicState,
    goal_p: ArrayLike,
    goal_R: ArrayLike,
    a_max: float,
) -> float:
    """The shortest duration on the connector's sample grid with peak ‖a‖ ≤ ``a_max`` [s].

    The duration is also at least the connector's ``min_duration`` and the rotation's trapezoid
    time (``omega_max``, ``alpha_max``), which are the same for every connector. A connector with
    a ``timing_connector()`` method (the block-form GP) is timed on the connector it returns.

    Raises:
        ConfigError: when ``a_max`` is not a finite number > 0.
    """
    if not (math.isfinite(a_max) and a_max > 0):
        raise ConfigError(f"a_max must be a finite number > 0 [m/s^2], got {a_max!r}")
    timed = getattr(connector, "timing_connector", lambda: connector)()
    cfg = timed.config
    rate = cfg.rate_hz
    R = np.asarray(goal_R, dtype=np.float64)
    angle = float(np.linalg.norm(so3.log(start.R.T @ R)))
    floor = max(cfg.min_duration, float(trapezoid_duration(angle, cfg.omega_max, cfg.alpha_max)))
    # Durations are handled as sample counts n and returned as n / rate, exactly as the
    # connectors' own allocation rounds: one duration value per sample count, so the connectors'
    # weight caches (keyed by the sample count) never mix weights of durations a rounding apart.
    lowest = _samples(floor, rate)

    def peak(n: int) -> float:
        return peak_acceleration(timed, start, goal_p, R, n / rate)

    n = max(lowest, _samples(timed.duration_for(start, goal_p, R), rate))
    for _ in range(_SCALING_STEPS):
        scaled = max(lowest, _samples(n / rate * math.sqrt(peak(n) / a_max), rate))
        if scaled == n:
            break
        n = scaled
    while peak(n) > a_max:
        n += 1
    while n - 1 >= lowest and peak(n - 1) <= a_max:
        n -= 1
    return n / rate


def _samples(T: float, rate: float) -> int:
    """``T`` [s] rounded up to a whole number of samples (as the connectors' allocation rounds)."""
    return math.ceil(T * rate - 1e-9)
