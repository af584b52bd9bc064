"""The forecast kernel's measurement step, compiled: the whitened rows of the sensors' models and
the zero-innovation update (step 4 of :mod:`.forecast_kernel`, which calls them every
``update_every`` filter steps).

:func:`range_rows` and :func:`camera_rows` append to ``W`` the rows ``R^{-1/2} H[:, c]`` of the
landmarks a :class:`~.sensors.RangeSensor` / :class:`~.sensors.PinholeCamera` sees (their
``_compact`` models' formulas, so the forecast equals the ESKF in the tests); :func:`update`
applies them to ``P`` in place.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..checks import Array
from ..so3_compiled import FASTMATH
from .state import STATE_DIM

__all__ = ["camera_rows", "cholesky", "range_rows", "update"]


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def range_rows(r: Array, R: Array, c: Array, beacons: Array, cols: Array, W: Array, v: int) -> int:
    """Append the whitened rows of the beacons in range of ``(r, R)`` to ``W`` from row ``v``;
    returns the new row count. ``beacons`` rows: x, y, z [m], 1/σ [1/m], max range [m]; ``cols``
    maps ``δr, δθ, δc`` to ``W``'s columns. As ``RangeSensor._compact``: ``ρ = |r + R c - l|``,
    ``u = (r + R c - l) / ρ``, rows ``(uᵀ, c × Rᵀu, Rᵀu) / σ``."""
    o0 = r[0] + R[0, 0] * c[0] + R[0, 1] * c[1] + R[0, 2] * c[2]
    o1 = r[1] + R[1, 0] * c[0] + R[1, 1] * c[1] + R[1, 2] * c[2]
    o2 = r[2] + R[2, 0] * c[0] + R[2, 1] * c[1] + R[2, 2] * c[2]
    for m in range(beacons.shape[0]):
        d0, d1, d2 = o0 - beacons[m, 0], o1 - beacons[m, 1], o2 - beacons[m, 2]
        rho = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if not (rho <= beacons[m, 4] and rho > 1e-9):
            continue
        d0, d1, d2 = d0 / rho, d1 / rho, d2 / rho
        u0 = d0 * R[0, 0] + d1 * R[1, 0] + d2 * R[2, 0]
        u1 = d0 * R[0, 1] + d1 * R[1, 1] + d2 * R[2, 1]
        u2 = d0 * R[0, 2] + d1 * R[1, 2] + d2 * R[2, 2]
        w = beacons[m, 3]
        for k in range(W.shape[1]):
            W[v, k] = 0.0
        W[v, cols[0]], W[v, cols[1]], W[v, cols[2]] = w * d0, w * d1, w * d2
        W[v, cols[3]] = w * (c[1] * u2 - c[2] * u1)
        W[v, cols[4]] = w * (c[2] * u0 - c[0] * u2)
        W[v, cols[5]] = w * (c[0] * u1 - c[1] * u0)
        W[v, cols[6]], W[v, cols[7]], W[v, cols[8]] = w * u0, w * u1, w * u2
        v += 1
    return v


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def camera_rows(
    r: Array, R: Array, c: Array, R_IS: Array, features: Array, cols: Array, W: Array, v: int
) -> int:
    """Append the whitened pixel rows of the features the camera sees from ``(r, R)`` (as
    ``PinholeCamera._compact``) to ``W`` from row ``v``; returns the new row count. ``features``
    rows: x, y, z [m], fx, fy, cx, cy, width, height [px], 1/σ [1/px], min and max depth [m];
    ``cols`` maps ``δr, δθ, δc, δz`` to ``W``'s columns."""
    if features.shape[0] == 0:
        return v  # no camera: none of the scratch below is allocated (this runs every step)
    wI = np.empty(3)
    q = np.empty(3)
    Jp = np.zeros((2, 3))
    JpRt = np.empty((2, 3))
    Rm = np.empty(3)
    for m in range(features.shape[0]):
        fx, fy, cx, cy = features[m, 3], features[m, 4], features[m, 5], features[m, 6]
        width, height, w = features[m, 7], features[m, 8], features[m, 9]
        lo, hi = features[m, 10], features[m, 11]
        for i in range(3):
            wI[i] = (
                R[0, i] * (features[m, 0] - r[0])
                + R[1, i] * (features[m, 1] - r[1])
                + R[2, i] * (features[m, 2] - r[2])
            )
        for i in range(3):
            q[i] = (
                R_IS[0, i] * (wI[0] - c[0])
                + R_IS[1, i] * (wI[1] - c[1])
                + R_IS[2, i] * (wI[2] - c[2])
            )
        depth = q[2]
        safe = depth if abs(depth) > 1e-9 else 1e-9
        u = fx * q[0] / safe + cx
        vv = fy * q[1] / safe + cy
        if not (lo <= depth <= hi and 0.0 <= u < width and 0.0 <= vv < height):
            continue
        Jp[0, 0] = fx / safe
        Jp[1, 1] = fy / safe
        Jp[0, 2] = -fx * q[0] / (safe * safe)
        Jp[1, 2] = -fy * q[1] / (safe * safe)
        for row in range(2):
            for j in range(3):
                JpRt[row, j] = (
                    Jp[row, 0] * R_IS[j, 0] + Jp[row, 1] * R_IS[j, 1] + Jp[row, 2] * R_IS[j, 2]
                )
        for row in range(2):
            for k in range(W.shape[1]):
                W[v, k] = 0.0
            mr = JpRt[row]
            jr = Jp[row]
            for j in range(3):
                Rm[j] = R[j, 0] * mr[0] + R[j, 1] * mr[1] + R[j, 2] * mr[2]
            for i in range(3):
                W[v, cols[i]] = -w * Rm[i]
                W[v, cols[6 + i]] = -w * mr[i]
            # Row vectors times [x]×: m [x]× = m × x.
            W[v, cols[3]] = w * (mr[1] * wI[2] - mr[2] * wI[1])
            W[v, cols[4]] = w * (mr[2] * wI[0] - mr[0] * wI[2])
            W[v, cols[5]] = w * (mr[0] * wI[1] - mr[1] * wI[0])
            W[v, cols[9]] = w * (jr[1] * q[2] - jr[2] * q[1])
            W[v, cols[10]] = w * (jr[2] * q[0] - jr[0] * q[2])
            W[v, cols[11]] = w * (jr[0] * q[1] - jr[1] * q[0])
            v += 1
    return v


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def cholesky(A: Array, L: Array, n: int) -> bool:
    """The lower Cholesky factor of ``A[:n, :n]`` (its lower triangle is read) into ``L[:n, :n]``'s
    lower triangle; ``L`` may be ``A`` (in place). Returns False when ``A`` is not positive definite
    (a pivot ≤ 0 or NaN)."""
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        d = np.sqrt(d)
        L[j, j] = d
        inv = 1.0 / d
        for i in range(j + 1, n):
            x = A[i, j]
            for k in range(j):
                x -= L[i, k] * L[j, k]
            L[i, j] = x * inv
    return True


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def update(
    P: Array, W: Array, v: int, cols: Array, V: Array, S: Array, WT: Array, Pc: Array, ZZ: Array
) -> bool:
    """``P ← P - Zᵀ Z``, ``Z = L⁻¹ W P[c, :]``, ``L Lᵀ = I + W P_cc Wᵀ`` over the first ``v`` rows of
    ``W`` (module docstring). Returns False when ``L`` does not exist (a non-finite ``P``).

    The two products over all 21 columns (``W P[c, :]`` and ``Zᵀ Z``) go to BLAS: numba's loops
    over 21 columns run LLVM's 4-wide remainder path behind a runtime alias check, and at these
    sizes a BLAS call is about twice as fast (about a third of a forecast step saved). ``WT``
    (len(c), len(c)), ``Pc`` (len(c), 21) and ``ZZ`` (21, 21) are scratch."""
    m = cols.size
    n = STATE_DIM
    if v > m:
        # Square root of the information: the same Wᵀ W with m rows.
        Y = np.zeros((m, m))
        for a in range(v):
            for k in range(m):
                for j in range(m):
                    Y[k, j] += W[a, k] * W[a, j]
        lam, vec = np.linalg.eigh(Y)
        for k in range(m):
            s = np.sqrt(max(lam[k], 0.0))
            for j in range(m):
                W[k, j] = s * vec[j, k]
        v = m
    for k in range(m):
        row = cols[k]
        for j in range(n):
            Pc[k, j] = P[row, j]
    Z = V[:v]
    np.dot(W[:v], Pc, Z)
    # S = I + Z[:, c] Wᵀ accumulated along rows (independent sums: vectorized), then factored in
    # place (lower Cholesky). Wᵀ goes to WT, the k-th row of which is column k of W.
    for k in range(m):
        for b in range(v):
            WT[k, b] = W[b, k]
    for a in range(v):
        for b in range(v):
            S[a, b] = 0.0
        S[a, a] = 1.0
        for k in range(m):
            coef = Z[a, cols[k]]
            for b in range(v):
                S[a, b] += coef * WT[k, b]
    if not cholesky(S, S, v):
        return False
    # Z = L⁻¹ V in place (forward substitution), then P -= Zᵀ Z, kept exactly symmetric.
    for a in range(v):
        for k in range(a):
            coef = S[a, k]
            for j in range(n):
                Z[a, j] -= coef * Z[k, j]
        inv = 1.0 / S[a, a]
        for j in range(n):
            Z[a, j] *= inv
    np.dot(Z.T, Z, ZZ)
    for i in range(n):
        for j in range(i + 1):
            x = P[i, j] - ZZ[i, j]
            P[i, j] = x
            P[j, i] = x
    return True
