"""The connectors' samples, compiled: every sample of a batch of segments from the segments'
normalized boundary values and their length's cached weight matrices, in one call.

For segment ``b`` of duration ``T`` with normalized boundary values ``x_b`` (position, (k_p, 3);
rotation vector, (k_r, 3)), sample ``j`` is the weight rows times ``x_b`` (a (k, 3) product per
derivative order), scaled back to seconds (order ``o`` divided by ``T^o``); the orientation is
``R0_b Exp(φ_j)`` and the body rate ``J_r(φ_j) φ'_j``. numpy did this group by group with a dozen
temporaries per group; at a belief RRT*'s batch sizes (tens of segments, a few thousand samples)
that overhead was most of a connect.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..checks import Array
from ..so3_compiled import FASTMATH, exp_and_right_jacobian, mat3

__all__ = ["sample_segments"]


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def sample_segments(
    position_weights: Array,
    rotation_weights: Array,
    std_weights: Array,
    s: Array,
    first: Array,
    offsets: Array,
    lengths: Array,
    pos: Array,
    rot: Array,
    T: Array,
    t0: Array,
    p0: Array,
    R0: Array,
    small_angle: float,
    t: Array,
    p: Array,
    v: Array,
    a: Array,
    R: Array,
    omega: Array,
    std: Array,
) -> None:
    """Write the samples of every segment into the flat outputs.

    Args:
        position_weights: (3, M, k_p) weight rows of orders 0, 1, 2 of the batch's segment lengths
            laid end to end (M rows in all); rotation_weights: (2, M, k_r); std_weights: (3, M)
            normalized posterior stds, or (3, 0) when the connector has none; s: (M,) normalized
            sample times.
        first: (B,) the first weight row of segment b's length; offsets, lengths: (B,) where its
            samples go in the outputs and how many there are.
        pos: (B, k_p, 3), rot: (B, k_r, 3) normalized boundary values; T, t0: (B,) duration and
            start time [s]; p0: (B, 3) start position; R0: (B, 3, 3) start orientation.
        small_angle: so3's series switch.
        t: (N,), p, v, a, omega: (N, 3), R: (N, 3, 3), std: (3, N, 3) (or (3, 0, 3)): outputs.
    """
    kp = pos.shape[1]
    kr = rot.shape[1]
    with_std = std_weights.shape[1] > 0
    Phi = np.empty((3, 3))
    J = np.empty((3, 3))
    phi = np.empty(3)
    dphi = np.empty(3)
    for b in range(T.shape[0]):
        Tb = T[b]
        for j in range(lengths[b]):
            m = first[b] + j
            q = offsets[b] + j
            t[q] = t0[b] + Tb * s[m]
            for c in range(3):
                x0 = 0.0
                x1 = 0.0
                x2 = 0.0
                for k in range(kp):
                    x0 += position_weights[0, m, k] * pos[b, k, c]
                    x1 += position_weights[1, m, k] * pos[b, k, c]
                    x2 += position_weights[2, m, k] * pos[b, k, c]
                p[q, c] = p0[b, c] + x0
                v[q, c] = x1 / Tb
                a[q, c] = x2 / (Tb * Tb)
                y0 = 0.0
                y1 = 0.0
                for k in range(kr):
                    y0 += rotation_weights[0, m, k] * rot[b, k, c]
                    y1 += rotation_weights[1, m, k] * rot[b, k, c]
                phi[c] = y0
                dphi[c] = y1 / Tb
            exp_and_right_jacobian(phi[0], phi[1], phi[2], small_angle, Phi, J)
            mat3(R0[b], Phi, R[q])
            for c in range(3):
                omega[q, c] = J[c, 0] * dphi[0] + J[c, 1] * dphi[1] + J[c, 2] * dphi[2]
            if with_std:
                scale = 1.0
                for o in range(3):
                    for c in range(3):
                        std[o, q, c] = std_weights[o, m] / scale
                    scale *= Tb
