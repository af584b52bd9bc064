"""Compiled passes over the joint splines of a batch of edges: the spline points, limit checks and
peak rates of every interval, and the configurations to collision-check.

Every value is the one :func:`~imu_ipp_ros.core.trajectories.hermite.quintic_hermite` gives (the
same IEEE operations in the same order, no fast-math; a test compares them bit for bit), so the
checks decide exactly as a NumPy evaluation of the spline would; compiled, they skip NumPy's
per-call cost and its temporaries, which dominate the ~20-sample edges of a planner batch.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..checks import Array

__all__ = ["collision_checkpoints", "quintic_at", "spline_limits"]


@njit(cache=True, nogil=True)
def quintic_at(
    x0: float, v0: float, a0: float, x1: float, v1: float, a1: float, h: float, tau: float
) -> tuple[float, float, float]:  # fmt: skip
    """:func:`~imu_ipp_ros.core.trajectories.hermite.quintic_hermite` of one scalar segment."""
    d = x1 - x0
    h2 = h * h
    c2 = 0.5 * a0
    c3 = (20.0 * d - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h2) / (2.0 * h2 * h)
    c4 = (-30.0 * d + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h2) / (2.0 * h2 * h2)
    c5 = (12.0 * d - 6.0 * (v1 + v0) * h - (a0 - a1) * h2) / (2.0 * h2 * h2 * h)
    x = x0 + tau * (v0 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5))))
    dx = v0 + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5)))
    ddx = 2.0 * c2 + tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5))
    return x, dx, ddx


@njit(cache=True, nogil=True)
def _point(
    Q: Array, qd: Array, qdd: Array, t: Array, k: int, s: float, x: Array, dx: Array, ddx: Array
) -> None:  # fmt: skip
    """The spline of interval ``k`` (samples ``k``, ``k + 1``) at fraction ``s``, into x, dx, ddx."""
    h = t[k + 1] - t[k]
    tau = s * h
    for j in range(Q.shape[1]):
        x[j], dx[j], ddx[j] = quintic_at(
            Q[k, j], qd[k, j], qdd[k, j], Q[k + 1, j], qd[k + 1, j], qdd[k + 1, j], h, tau
        )


@njit(cache=True, nogil=True)
def spline_limits(
    Q: Array, qd: Array, qdd: Array, t: Array, starts: NDArray[np.int64],
    lengths: NDArray[np.int64], substeps: int, lower: Array, upper: Array, v_max: Array,
    a_max: Array,
) -> tuple[Array, NDArray[np.int64], Array, Array]:  # fmt: skip
    """Each interval's spline at ``substeps`` inner points, and per edge its first interval whose
    points leave ``[lower, upper]`` (its interval count when none does) and the peak ratios of
    ``|qd|`` to ``v_max`` and ``|qdd|`` to ``a_max`` over its knots and spline points.

    Args:
        Q, qd, qdd: The samples of all edges, one after the other (M, D); ``t`` (M,) [s].
        starts, lengths: Each edge's first sample and sample count (E,).

    Returns:
        The points (M - E, substeps, D), each edge's intervals in order; first outside (E,);
        speed and acceleration ratios (E,).
    """
    M, D, E = Q.shape[0], Q.shape[1], len(starts)
    xs = np.empty((M - E, substeps, D))
    outside = np.empty(E, dtype=np.int64)
    ratio_v, ratio_a = np.zeros(E), np.zeros(E)
    dx, ddx = np.empty(D), np.empty(D)
    K = 0  # intervals so far
    for e in range(E):
        a, n = starts[e], lengths[e]
        rv = ra = 0.0
        for m in range(a, a + n):  # the knots
            for j in range(D):
                rv = max(rv, abs(qd[m, j]) / v_max[j])
                ra = max(ra, abs(qdd[m, j]) / a_max[j])
        outside[e] = n - 1
        for i in range(n - 1):
            for p in range(substeps):
                x = xs[K + i, p]
                _point(Q, qd, qdd, t, a + i, (p + 1) / (substeps + 1), x, dx, ddx)
                for j in range(D):
                    if (x[j] < lower[j] or x[j] > upper[j]) and outside[e] == n - 1:
                        outside[e] = i
                    rv = max(rv, abs(dx[j]) / v_max[j])
                    ra = max(ra, abs(ddx[j]) / a_max[j])
        ratio_v[e], ratio_a[e] = rv, ra
        K += n - 1
    return xs, outside, ratio_v, ratio_a


@njit(cache=True, nogil=True)
def collision_checkpoints(
    Q: Array, qd: Array, qdd: Array, t: Array, xs: Array, starts: NDArray[np.int64],
    lengths: NDArray[np.int64], step: float,
) -> tuple[Array, NDArray[np.int64], NDArray[np.int64]]:  # fmt: skip
    """Configurations to collision-check, each edge's in time order, for all edges at once.

    Every sample, plus points on the joint spline of each interval so that consecutive checked
    configurations are at most about ``step`` apart in every joint: an interval's joint travel is
    measured along the spline through its points ``xs`` (as from :func:`spline_limits`), so a
    motion that leaves and comes back between two samples is checked too; one where the arm
    barely moves is not. An interval of travel ``w`` gets ``ceil(w / step) - 1`` evenly spaced
    points (in its spline's time).

    Returns:
        The checkpoints (C, D), each one's sample or interval index within its edge (C,), and
        where each edge's checkpoints start (E,).
    """
    M, D, E, S = Q.shape[0], Q.shape[1], len(starts), xs.shape[1]
    extra = np.zeros(M - E, dtype=np.int64)
    K = 0
    for e in range(E):
        a, n = starts[e], lengths[e]
        for i in range(n - 1):
            travel = 0.0
            for j in range(D):
                w = abs(xs[K + i, 0, j] - Q[a + i, j])  # summed in path order, as NumPy does
                for p in range(1, S):
                    w += abs(xs[K + i, p, j] - xs[K + i, p - 1, j])
                w += abs(Q[a + i + 1, j] - xs[K + i, S - 1, j])
                travel = max(travel, w)
            extra[K + i] = max(int(np.ceil(travel / step)) - 1, 0)
        K += n - 1
    points = np.empty((M + extra.sum(), D))
    index = np.empty(len(points), dtype=np.int64)
    first = np.empty(E, dtype=np.int64)
    dx, ddx = np.empty(D), np.empty(D)
    c = K = 0
    for e in range(E):
        a, n = starts[e], lengths[e]
        first[e] = c
        for i in range(n):
            points[c], index[c] = Q[a + i], i
            c += 1
            if i == n - 1:
                break
            m = extra[K + i]
            for r in range(1, m + 1):
                _point(Q, qd, qdd, t, a + i, r / (m + 1), points[c], dx, ddx)
                index[c] = i
                c += 1
        K += n - 1
    return points, index, first
