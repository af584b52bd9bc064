"""Closed-form inverse kinematics of the UR5 (all eight solutions), vectorized over poses.

The UR5 is a 6R arm with three parallel middle axes, so its inverse kinematics has up to eight
closed-form solutions (Hawkins 2013, "Analytic Inverse Kinematics for the Universal Robots UR-5/UR-10
Arms"; the formulas of ROS-Industrial's ``ur_kinematics``). The frames are the DH frames: ``base``
(joint 1 axis at the foot, the UR controller's base frame) to ``tool0`` (the flange), with the
published UR5 DH parameters below; ``ur5.UR5`` maps ``base_link`` and the IMU frame onto them and
checks every returned solution with Pinocchio's forward kinematics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..checks import Array

D1 = 0.089159
"""Height of the shoulder axis above the base [m] (UR5 DH d1)."""
A2 = -0.425
"""Upper-arm length [m] (UR5 DH a2)."""
A3 = -0.39225
"""Forearm length [m] (UR5 DH a3)."""
D4 = 0.10915
"""Shoulder-to-wrist lateral offset [m] (UR5 DH d4)."""
D5 = 0.09465
"""Wrist 1 to wrist 2 offset [m] (UR5 DH d5)."""
D6 = 0.0823
"""Wrist 2 to flange offset [m] (UR5 DH d6)."""

# Below this |sin(q5)| the wrist is singular: q1 and q6 axes align and q6 is taken from the seed.
_WRIST_SINGULAR = 1e-9


@dataclass(frozen=True)
class IKSolutions:
    """All closed-form solutions for a batch of flange poses.

    Attributes:
        q: Joint angles in (-pi, pi], shape (N, 8, 6) [rad]; rows with ``valid`` False hold NaN.
        valid: Whether each of the 8 branches exists, shape (N, 8).
        violation: How far each pose lies outside the workspace, shape (N,) [m]; 0 when reachable.
            The largest of: the wrist centre's distance inside the shoulder-offset cylinder
            (radius d4); its distance from the shoulder beyond |a2| + |a3| + d5; the flange's
            excess over the wrist-2 circle (radius d6); and the wrist-1 centre's distance from the
            shoulder beyond |a2| + |a3| (or short of ||a2| - |a3||).
    """

    q: Array
    valid: NDArray[np.bool_]
    violation: Array


@njit(cache=True, nogil=True)
def wrap_angle(x: Any) -> Any:
    """Angles wrapped into (-pi, pi] (a scalar or an array; compiled, so kernels share it)."""
    return np.pi - np.mod(np.pi - x, 2.0 * np.pi)


@njit(cache=True, nogil=True)
def _wrap_valid(q: Array, valid: NDArray[np.bool_]) -> Array:
    """The branches ``q`` (N, 8, 6) wrapped into (-pi, pi] where ``valid`` (N, 8), NaN elsewhere,
    in place (one pass, no temporaries)."""
    for i in range(q.shape[0]):
        for k in range(q.shape[1]):
            for j in range(q.shape[2]):
                q[i, k, j] = wrap_angle(q[i, k, j]) if valid[i, k] else np.nan
    return q


@njit(cache=True, nogil=True)
def nearest_one(qb: Array, ref: Array, lo: Array, hi: Array, out: Array) -> bool:
    """:func:`nearest_representation` of one configuration into ``out``; whether it is inside."""
    inside = True
    for k in range(len(qb)):
        q = ref[k] + wrap_angle(qb[k] - ref[k])
        if q < lo[k] or q > hi[k]:
            alt = q - 2.0 * np.pi * np.sign(q - ref[k])
            if lo[k] <= alt <= hi[k]:
                q = alt
        out[k] = q
        if not (lo[k] <= q <= hi[k]):  # NaN (a missing branch) is never inside
            inside = False
    return inside


@njit(cache=True, nogil=True)
def nearest_representation(
    q_branches: Array, q_ref: Array, lower: Array, upper: Array
) -> tuple[Array, NDArray[np.bool_]]:
    """Each configuration in the joint representation (angle + 2 pi k) nearest its reference.

    Args:
        q_branches: Angles (K, J) [rad] (NaN rows for missing branches).
        q_ref: References (K, J) [rad].
        lower, upper: Joint limits (J,) [rad].

    Returns:
        The shifted angles (K, J) and whether each row lies inside the limits (K,). When the
        nearest representation of a joint leaves its limits, the one 2 pi the other way is used if
        it fits.
    """
    out = np.empty_like(q_branches)
    inside = np.empty(len(q_branches), dtype=np.bool_)
    for i in range(len(q_branches)):
        inside[i] = nearest_one(q_branches[i], q_ref[i], lower, upper, out[i])
    return out, inside


def solve(T_base_tool0: Array, q6_seed: Array | float = 0.0) -> IKSolutions:
    """All eight closed-form IK solutions for each flange pose.

    Args:
        T_base_tool0: Flange poses in the DH base frame, shape (N, 4, 4).
        q6_seed: Wrist-3 angle to use where the wrist is singular (sin q5 = 0), scalar or (N,) [rad].

    Returns:
        The solutions; branch order is (shoulder ±) x (wrist ±) x (elbow ±).
    """
    T = np.asarray(T_base_tool0, dtype=np.float64)
    n = T.shape[0]
    seed6 = np.broadcast_to(np.asarray(q6_seed, dtype=np.float64), (n,))
    r00, r01, r02, px = T[:, 0, 0], T[:, 0, 1], T[:, 0, 2], T[:, 0, 3]
    r10, r11, r12, py = T[:, 1, 0], T[:, 1, 1], T[:, 1, 2], T[:, 1, 3]
    r20, r21, r22, pz = T[:, 2, 0], T[:, 2, 1], T[:, 2, 2], T[:, 2, 3]

    # Shoulder pan q1 from the wrist centre p05 = p - d6 z6 (two branches).
    p05x, p05y = px - D6 * r02, py - D6 * r12
    rho = np.hypot(p05x, p05y)
    v_cyl = D4 - rho
    # Necessary for any branch: the wrist centre within |a2| + |a3| + d5 of the shoulder axis point.
    v_reach = np.hypot(np.sqrt(np.maximum(rho**2 - D4**2, 0.0)), pz - D6 * r22 - D1) - (
        abs(A2) + abs(A3) + D5
    )
    ratio1 = D4 / np.maximum(rho, 1e-300)
    acos1 = np.arccos(np.clip(ratio1, -1.0, 1.0))
    psi = np.arctan2(p05y, p05x)
    q1 = np.stack([psi + acos1 + np.pi / 2, psi - acos1 + np.pi / 2], axis=1)  # (N, 2)
    ok1 = np.repeat((rho >= D4)[:, None], 2, axis=1)
    s1, c1 = np.sin(q1), np.cos(q1)

    # Wrist 2 q5 (two branches per q1).
    numer = px[:, None] * s1 - py[:, None] * c1 - D4
    v_wrist = np.min(np.abs(numer), axis=1) - D6
    acos5 = np.arccos(np.clip(numer / D6, -1.0, 1.0))
    q5 = np.stack([acos5, -acos5], axis=2)  # (N, 2, 2)
    ok5 = np.repeat(ok1[:, :, None] & (np.abs(numer) <= D6 * (1.0 + 1e-12))[:, :, None], 2, axis=2)
    s5, c5 = np.sin(q5), np.cos(q5)

    # Rotation columns projected on the q1 direction (c1, s1): X, Y, Z = r0k c1 + r1k s1, and the
    # same on (s1, -c1) for q6; each (N, 2, 1) to broadcast over the q5 branches.
    X = (r00[:, None] * c1 + r10[:, None] * s1)[:, :, None]
    Y = (r01[:, None] * c1 + r11[:, None] * s1)[:, :, None]
    Z = (r02[:, None] * c1 + r12[:, None] * s1)[:, :, None]
    num6 = -(r01[:, None] * s1 - r11[:, None] * c1)[:, :, None]
    den6 = (r00[:, None] * s1 - r10[:, None] * c1)[:, :, None]

    # Wrist 3 q6.
    singular = np.abs(s5) < _WRIST_SINGULAR
    sgn = np.where(s5 >= 0.0, 1.0, -1.0)
    q6 = np.where(singular, seed6[:, None, None], np.arctan2(sgn * num6, sgn * den6))
    s6, c6 = np.sin(q6), np.cos(q6)

    # The planar RRR chain q2, q3, q4.
    r20b, r21b, r22b = r20[:, None, None], r21[:, None, None], r22[:, None, None]
    x04x = -s5 * Z - c5 * (s6 * Y - c6 * X)
    x04y = c5 * (r20b * c6 - r21b * s6) - r22b * s5
    p13x = D5 * (s6 * X + c6 * Y) - D6 * Z + (px[:, None] * c1 + py[:, None] * s1)[:, :, None]
    p13y = (pz - D1 - D6 * r22)[:, None, None] + D5 * (r21b * c6 + r20b * s6)
    dist13 = np.hypot(p13x, p13y)
    c3 = (p13x**2 + p13y**2 - A2**2 - A3**2) / (2.0 * A2 * A3)
    ok3 = ok5 & (np.abs(c3) <= 1.0 + 1e-12)
    reach_far = dist13 - (abs(A2) + abs(A3))
    reach_near = abs(abs(A2) - abs(A3)) - dist13
    v_elbow_branch = np.where(ok5, np.maximum(reach_far, reach_near), np.inf)
    v_elbow = np.min(v_elbow_branch.reshape(n, -1), axis=1)
    acos3 = np.arccos(np.clip(c3, -1.0, 1.0))
    q3 = np.stack([acos3, -acos3], axis=3)  # (N, 2, 2, 2)
    s3 = np.sin(q3)
    c3b = c3[..., None]
    Acoef = A2 + A3 * c3b
    Bcoef = A3 * s3
    p13xb, p13yb = p13x[..., None], p13y[..., None]
    q2 = np.arctan2(Acoef * p13yb - Bcoef * p13xb, Acoef * p13xb + Bcoef * p13yb)
    q23 = q2 + q3
    c23, s23 = np.cos(q23), np.sin(q23)
    x04xb, x04yb = x04x[..., None], x04y[..., None]
    q4 = np.arctan2(c23 * x04yb - s23 * x04xb, x04xb * c23 + x04yb * s23)

    q = np.empty((n, 2, 2, 2, 6))
    q[..., 0] = q1[:, :, None, None]
    q[..., 1] = q2
    q[..., 2] = q3
    q[..., 3] = q4
    q[..., 4] = q5[..., None]
    q[..., 5] = q6[..., None]
    valid = np.repeat(ok3[..., None], 2, axis=3).reshape(n, 8)
    q = _wrap_valid(q.reshape(n, 8, 6), valid)
    violation = np.maximum(0.0, np.maximum(np.maximum(v_cyl, v_wrist), v_reach))
    violation = np.where(np.isfinite(v_elbow), np.maximum(violation, v_elbow), violation)
    violation = np.where(valid.any(axis=1), 0.0, np.maximum(violation, 0.0))
    return IKSolutions(q=q, valid=valid, violation=violation)
