"""Bringing a moving arm to rest within its joint acceleration limits (the planner's ``~/stop``).

From the state ``(q0, v0, a0)`` of the committed motion at the moment of the stop, every joint
follows the same three phases, time-synchronised so that all stop together:

1. ``[0, r]``: the acceleration ramps linearly from ``a0`` to the braking value ``a_c``;
2. ``[r, τ₂]``: constant acceleration ``a_c``;
3. ``[τ₂, τ₂ + r]``: it ramps linearly to 0, reaching rest.

The velocity change is ``a0 r/2 + a_c τ₂``, so ``a_c = -(v0 + a0 r/2) / τ₂`` brings the joint to
rest, and ``τ₂ = max_j |v0_j + a0_j r/2| / (η a_max_j)`` (at least ``2 r``) is the shortest common
braking time keeping every joint within ``η`` of its acceleration limit. With the ramp ``r`` short,
the stop takes ``|v0|/a_max + r``: within ``r`` of the time-optimal bang-bang stop, which has no
finite jerk. Each phase is a polynomial of degree <= 3 in position, so the quintic the driver
interpolates between the four waypoints (``t0``, ``t0 + r``, ``t0 + τ₂``, ``t0 + τ₂ + r``)
reproduces it exactly: the published motion is the braking profile, not an approximation of it.

The caller still checks the result independently (:func:`~.joint_motion.check_motion`: position
limits and collisions along the braking distance, which this module does not know).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..checks import Array, check_array
from ..errors import InputError
from .joint_motion import JointMotion

__all__ = ["braking_motion"]


def braking_motion(
    t0: float,
    q0: ArrayLike,
    v0: ArrayLike,
    a0: ArrayLike,
    acceleration_limit: ArrayLike,
    *,
    ramp: float = 0.04,
    margin: float = 0.98,
    hold: float = 0.1,
) -> JointMotion:
    """The motion from ``(q0, v0, a0)`` at ``t0`` to rest (module docstring).

    Args:
        t0: Start time [s].
        q0: Joint positions, (J,) [rad].
        v0: Joint velocities, (J,) [rad/s].
        a0: Joint accelerations, (J,) [rad/s^2]; within the limits.
        acceleration_limit: ``a_max``, (J,) [rad/s^2], > 0.
        ramp: ``r``, the time the acceleration takes to reach its braking value [s], > 0.
        margin: ``η``, the share of each acceleration limit braking may use, in (0, 1].
        hold: Duration of the trajectory when already at rest [s]: it holds ``q0``.

    Returns:
        Four waypoints braking to rest, or two holding ``q0`` when ``v0`` and ``a0`` are zero.

    Raises:
        InputError: bad shapes, non-positive limits, or ``|a0|`` beyond ``η a_max``.
    """
    q = check_array("q0", q0)
    J = q.shape[0] if q.ndim == 1 else -1
    v, a = check_array("v0", v0, (J,)), check_array("a0", a0, (J,))
    a_max = check_array("acceleration_limit", acceleration_limit, (J,))
    if np.any(a_max <= 0) or not (0 < margin <= 1) or not ramp > 0 or not hold > 0:
        raise InputError(
            f"braking needs acceleration limits > 0 (got {a_max.tolist()}), 0 < margin <= 1 "
            f"(got {margin}), ramp > 0 and hold > 0 (got {ramp}, {hold})"
        )
    if np.any(np.abs(a) > margin * a_max + 1e-12):
        j = int(np.argmax(np.abs(a) / a_max))
        raise InputError(
            f"joint {j} accelerates at {a[j]:.4g} rad/s^2, beyond the braking margin "
            f"{margin:g} x {a_max[j]:g} rad/s^2"
        )
    if not (np.any(v) or np.any(a)):
        zero = np.zeros((2, J))
        return JointMotion(np.array([t0, t0 + hold]), np.vstack([q, q]), zero, zero)
    dv = v + a * ramp / 2  # velocity left to remove once the ramp is over, per joint
    # At least 2 r: phase 2 then lasts >= r, so the four waypoint times strictly increase.
    tau2 = max(2 * ramp, float(np.max(np.abs(dv) / (margin * a_max))))
    a_c = -dv / tau2

    def advance(q: Array, v: Array, a_start: Array, jerk: Array, dt: float) -> tuple[Array, Array]:
        return (
            q + v * dt + a_start * dt**2 / 2 + jerk * dt**3 / 6,
            v + a_start * dt + jerk * dt**2 / 2,
        )

    q1, v1 = advance(q, v, a, (a_c - a) / ramp, ramp)
    q2, v2 = advance(q1, v1, a_c, np.zeros(J), tau2 - ramp)
    q3, _ = advance(q2, v2, a_c, -a_c / ramp, ramp)
    return JointMotion(
        np.array([t0, t0 + ramp, t0 + tau2, t0 + tau2 + ramp]),
        np.vstack([q, q1, q2, q3]),
        np.vstack([v, v1, v2, np.zeros(J)]),
        np.vstack([a, a_c, a_c, np.zeros(J)]),
    )
