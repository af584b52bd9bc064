"""The quintic Hermite segment: the polynomial that matches position, velocity and acceleration at
both ends of an interval, batched over any leading shape.

It is what :meth:`~.trajectory.Trajectory.evaluate` interpolates positions with, what the ros2_control
joint trajectory controller (the UR driver's ``scaled_joint_trajectory_controller``) follows between
two waypoints with positions, velocities and accelerations, and therefore what
:class:`~imu_ipp_ros.core.arm.joint_motion.JointMotion` and the arm's spline checks evaluate. One
implementation, so the planner checks exactly the curve the driver executes.

On ``τ ∈ [0, h]`` the segment is ``x(τ) = Σ_k c_k τ^k`` with (d = x1 - x0)

    c0 = x0,  c1 = v0,  c2 = a0 / 2,
    c3 = (20 d - (8 v1 + 12 v0) h - (3 a0 - a1) h²) / (2 h³),
    c4 = (-30 d + (14 v1 + 16 v0) h + (3 a0 - 2 a1) h²) / (2 h⁴),
    c5 = (12 d - 6 (v1 + v0) h - (a0 - a1) h²) / (2 h⁵),

so ``x(0), ẋ(0), ẍ(0)`` are the start values exactly and the polynomial is exact for any quintic.
This module imports only NumPy.
"""

from __future__ import annotations

import numpy as np

from ..checks import Array

__all__ = ["quintic_coefficients", "quintic_derivatives", "quintic_hermite"]


def quintic_coefficients(
    x0: Array, v0: Array, a0: Array, x1: Array, v1: Array, a1: Array, h: Array | float
) -> Array:
    """Power-series coefficients ``c (6, ...)`` of the segment in ``τ`` (module docstring).

    Args:
        x0, v0, a0: Start position, velocity, acceleration, (...) [x], [x/s], [x/s^2].
        x1, v1, a1: End position, velocity, acceleration, (...).
        h: Segment durations [s], > 0, broadcastable to the others.

    Returns:
        ``c[k]`` multiplies ``τ^k``; the leading axis is ``k = 0..5``.
    """
    d = x1 - x0
    h2 = h * h
    c3 = (20 * d - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h2) / (2 * h2 * h)
    c4 = (-30 * d + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h2) / (2 * h2 * h2)
    c5 = (12 * d - 6 * (v1 + v0) * h - (a0 - a1) * h2) / (2 * h2 * h2 * h)
    shape = np.broadcast_shapes(np.shape(x0), np.shape(c3))
    return np.stack([np.broadcast_to(c, shape) for c in (x0, v0, 0.5 * a0, c3, c4, c5)])


def quintic_derivatives(c: Array, tau: Array | float) -> tuple[Array, Array, Array]:
    """Value, first and second derivative of ``Σ c_k τ^k`` at ``τ`` (Horner), each (...).

    Args:
        c: Coefficients (6, ...) from :func:`quintic_coefficients`.
        tau: Times into the segment [s], broadcastable to ``c[0]``.
    """
    x = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))))
    dx = c[1] + tau * (2 * c[2] + tau * (3 * c[3] + tau * (4 * c[4] + tau * 5 * c[5])))
    ddx = 2 * c[2] + tau * (6 * c[3] + tau * (12 * c[4] + tau * 20 * c[5]))
    return x, dx, ddx


def quintic_hermite(
    x0: Array,
    v0: Array,
    a0: Array,
    x1: Array,
    v1: Array,
    a1: Array,
    h: Array | float,
    tau: Array | float,
) -> tuple[Array, Array, Array]:
    """Position, velocity and acceleration of the segment at ``τ`` [s] into it.

    Everything broadcasts: e.g. ends (K, 1, D), ``h`` (K, 1, 1) and ``τ`` (K, S, 1) evaluate S
    instants in each of K segments, (K, S, D) each.
    """
    return quintic_derivatives(quintic_coefficients(x0, v0, a0, x1, v1, a1, h), tau)
