"""Segment durations from a maximum velocity and acceleration (velocity-ramp / trapezoid profile).

Shared by the GP and the minimum-snap trajectories so that both are compared "for the same maximum
acceleration setting" (paper §GP regression trajectories vs minimal snap trajectory). A rest-to-rest
move of length ``d`` under ``|v| ≤ v_max`` and ``|a| ≤ a_max`` takes, with a bang-coast-bang
(trapezoidal velocity) profile,

.. math::
    T(d) = 2\\sqrt{d / a_{max}}                 \\quad (d \\le v_{max}^2 / a_{max}),\\qquad
    T(d) = d / v_{max} + v_{max} / a_{max}      \\quad \\text{otherwise}.

A smooth (C² or smoother) profile over the same time reaches a higher peak acceleration: a quintic
peaks at ``5.77 d / T²`` against the trapezoid's ``4 d / T²`` (×1.44); the benchmarks report the
peaks actually reached.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..checks import Array
from ..errors import ConfigError, InputError, NonFiniteError


def _positive(value: float, name: str) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise ConfigError(f"{name} must be a finite number > 0, got {value}")
    return value


def trapezoid_duration(distance: ArrayLike, v_max: float, a_max: float) -> Array:
    """Time of a rest-to-rest move along a trapezoidal velocity profile (module docstring).

    Args:
        distance: path lengths, any shape [m] (or [rad] with angular limits), each ≥ 0.
        v_max: maximum speed [m/s] (or [rad/s]).
        a_max: maximum acceleration [m/s^2] (or [rad/s^2]).

    Returns:
        durations of the same shape as ``distance`` [s]; 0 for a zero distance.

    Raises:
        ConfigError: when ``v_max`` or ``a_max`` is not a finite number > 0.
        InputError: when a distance is negative, NaN or inf.
    """
    v_max = _positive(v_max, "v_max")
    a_max = _positive(a_max, "a_max")
    d = np.asarray(distance, dtype=np.float64)
    if not np.all(np.isfinite(d)):
        raise NonFiniteError("distance contains NaN or inf")
    if np.any(d < 0):
        raise InputError(f"distance must be ≥ 0, got {d.min():.6g}")
    ramp = v_max * v_max / a_max
    return np.where(d <= ramp, 2.0 * np.sqrt(d / a_max), d / v_max + v_max / a_max)


def allocate_times(
    waypoints: ArrayLike, v_max: float, a_max: float, *, t0: float = 0.0, min_duration: float = 0.0
) -> Array:
    """Knot times for a path through ``waypoints``: a trapezoid move per straight leg.

    Args:
        waypoints: (M, D) points, M ≥ 2 [m].
        v_max: maximum speed [m/s].
        a_max: maximum acceleration [m/s^2].
        t0: time of the first waypoint [s].
        min_duration: lower bound on each segment's duration [s] (keeps repeated points apart).

    Returns:
        (M,) strictly increasing times [s].

    Raises:
        InputError: when ``waypoints`` is not (M ≥ 2, D), holds NaN, or two consecutive waypoints
            coincide while ``min_duration`` is 0 (a zero-duration segment).
    """
    pts = np.asarray(waypoints, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[0] < 2:
        raise InputError(f"waypoints must have shape (M >= 2, D), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise NonFiniteError("waypoints contain NaN or inf")
    durations = np.maximum(
        trapezoid_duration(np.linalg.norm(np.diff(pts, axis=0), axis=1), v_max, a_max),
        float(min_duration),
    )
    if np.any(durations <= 0):
        k = int(np.argmax(durations <= 0))
        raise InputError(
            f"waypoints {k} and {k + 1} coincide, which gives a zero-duration segment; "
            "pass min_duration > 0"
        )
    return float(t0) + np.concatenate([[0.0], np.cumsum(durations)])
