"""Capsules around convex bodies, and lower bounds on the distance from a capsule to another
capsule, a box or a cylinder, and from a convex hull to a box or a cylinder (compiled scalar
functions, for the broad phase's kernel).

A capsule (segment ``[a, b]`` and radius ``r``) is convex, so one that contains every vertex of a
convex hull contains the hull; the distance from the capsule to anything is then at most the
hull's. Each bound below is a true lower bound on the distance between the capsule and the other
solid (0 or negative where they may touch), so "bound > margin" proves that the bodies are more
than ``margin`` apart. Where the capsule is too loose (a long link next to the payload), the
hull's own vertices or face planes give a tighter bound. Tested against coal's exact distances.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import ConvexHull

from ..checks import Array

__all__ = [
    "box_clearance",
    "capsule_clearance",
    "cylinder_clearance",
    "enclosing_capsule",
    "hull_box_clearance",
    "hull_cylinder_clearance",
    "hull_planes",
]

# Relative slack on a fitted radius, for the rounding of the coordinates it is computed from.
_RADIUS_SLACK = 1e-9


def _point_segment_distance(x: Array, a: Array, b: Array) -> Array:
    """Distance from points ``x`` (K, 3) to the segment ``[a, b]``, (K,)."""
    d = b - a
    dd = float(d @ d)
    s = np.zeros(len(x)) if dd == 0.0 else np.clip((x - a) @ d / dd, 0.0, 1.0)
    return np.asarray(np.linalg.norm(x - a - s[:, None] * d, axis=1))


def enclosing_capsule(points: Array, fits: int = 24) -> tuple[Array, Array, float]:
    """A small capsule ``(a, b, r)`` containing ``points`` (K, 3), hence their convex hull.

    The axis is the points' principal direction through their centroid; among ``fits`` radii from
    the largest distance to that line up, each with the shortest segment that covers every point,
    the one of least volume is kept, its radius then recomputed as the largest point-to-segment
    distance (so containment does not depend on the search).
    """
    P = np.asarray(points, dtype=np.float64)
    c = P.mean(axis=0)
    u = np.linalg.svd(P - c)[2][0]
    t = (P - c) @ u
    rho = np.linalg.norm(P - c - t[:, None] * u, axis=1)
    r_line = float(rho.max())
    best: tuple[float, float, float] | None = None
    for r in r_line * (1.0 + np.linspace(0.0, 1.0, fits) ** 2) + 1e-12:
        reach = np.sqrt(np.maximum(r * r - rho * rho, 0.0))
        t0, t1 = float((t + reach).min()), float((t - reach).max())
        if t0 > t1:
            t0 = t1 = 0.5 * (t0 + t1)
        volume = np.pi * r * r * (t1 - t0) + 4.0 / 3.0 * np.pi * r**3
        if best is None or volume < best[0]:
            best = (volume, t0, t1)
    assert best is not None
    a, b = c + best[1] * u, c + best[2] * u
    r = float(_point_segment_distance(P, a, b).max()) * (1.0 + _RADIUS_SLACK) + _RADIUS_SLACK
    return a, b, r


@njit(cache=True, nogil=True)
def _clip01(x: float) -> float:
    return min(max(x, 0.0), 1.0)


@njit(cache=True, nogil=True)
def capsule_clearance(
    p1: Array, q1: Array, r1: float, p2: Array, q2: Array, r2: float
) -> float:  # fmt: skip
    """Distance between the capsules ``([p1, q1], r1)`` and ``([p2, q2], r2)`` (negative where
    they overlap).

    The closest points of the two segments (Ericson, *Real-Time Collision Detection*, 5.1.9): the
    unconstrained minimizer of the convex quadratic, clamped to the square, with the other
    parameter re-optimized on the clamped edge. Nearly parallel segments (sine of the angle below
    1e-6) take ``s = 0`` first; the distance is then off by at most the segment length times 1e-6.
    """
    a = e = f = c = b = 0.0
    for k in range(3):  # scalar arithmetic: no temporary arrays in the kernel's inner loop
        d1, d2, w = q1[k] - p1[k], q2[k] - p2[k], p1[k] - p2[k]
        a += d1 * d1
        e += d2 * d2
        f += d2 * w
        c += d1 * w
        b += d1 * d2
    s = t = 0.0
    if a <= 1e-300 and e <= 1e-300:
        pass
    elif a <= 1e-300:
        t = _clip01(f / e)
    elif e <= 1e-300:
        s = _clip01(-c / a)
    else:
        denom = a * e - b * b
        s = _clip01((b * f - c * e) / denom) if denom > 1e-12 * a * e else 0.0
        t = (b * s + f) / e
        if t < 0.0:
            t, s = 0.0, _clip01(-c / a)
        elif t > 1.0:
            t, s = 1.0, _clip01((b - c) / a)
    g2 = 0.0
    for k in range(3):
        g = p1[k] - p2[k] + s * (q1[k] - p1[k]) - t * (q2[k] - p2[k])
        g2 += g * g
    return float(np.sqrt(g2)) - r1 - r2


@njit(cache=True, nogil=True)
def _local(x: Array, R: Array, c: Array, k: int) -> float:
    """Coordinate ``k`` of the point ``x`` in the frame with axes ``R`` (columns) at ``c``."""
    return (x[0] - c[0]) * R[0, k] + (x[1] - c[1]) * R[1, k] + (x[2] - c[2]) * R[2, k]


@njit(cache=True, nogil=True)
def _slab_gap(u: float, v: float, half: float) -> float:
    """How far the interval between ``u`` and ``v`` lies outside ``[-half, half]`` (0: overlap)."""
    return max(min(u, v) - half, -half - max(u, v), 0.0)


@njit(cache=True, nogil=True)
def box_clearance(a: Array, b: Array, r: float, R: Array, c: Array, half: Array) -> float:
    """Lower bound on the distance from the capsule ``([a, b], r)`` to the box at ``c`` with axes
    ``R`` (columns) and half sizes ``half``.

    Every point of the segment lies, along each box axis ``k``, at least the segment's gap ``g_k``
    outside the box's slab, so its distance to the box is at least ``sqrt(Σ g_k²)``.
    """
    g2 = 0.0
    for k in range(3):
        g = _slab_gap(_local(a, R, c, k), _local(b, R, c, k), half[k])
        g2 += g * g
    return float(np.sqrt(g2)) - r


@njit(cache=True, nogil=True)
def cylinder_clearance(
    a: Array, b: Array, r: float, R: Array, c: Array, radius: float, half_length: float
) -> float:
    """Lower bound on the distance from the capsule ``([a, b], r)`` to the solid cylinder at ``c``
    whose axis is ``R``'s third column.

    A point's distance to the cylinder is ``sqrt(max(ρ - radius, 0)² + max(|z| - h, 0)²)`` (radial
    distance ``ρ``, axial ``z``); each term is bounded below by its least value along the segment:
    ``ρ`` by the segment's exact distance to the axis line, ``|z|`` by the slab gap.
    """
    gz = _slab_gap(_local(a, R, c, 2), _local(b, R, c, 2), half_length)
    x0, y0 = _local(a, R, c, 0), _local(a, R, c, 1)
    dx, dy = _local(b, R, c, 0) - x0, _local(b, R, c, 1) - y0
    dd = dx * dx + dy * dy
    s = _clip01(-(x0 * dx + y0 * dy) / dd) if dd > 1e-300 else 0.0
    rho = np.sqrt((x0 + s * dx) ** 2 + (y0 + s * dy) ** 2)
    g_rho = max(rho - radius, 0.0)
    return float(np.sqrt(g_rho * g_rho + gz * gz)) - r


@njit(cache=True, nogil=True)
def _to_local(
    R: Array, p: Array, vertices: Array, v0: int, v1: int, Rb: Array, cb: Array, out: Array
) -> None:  # fmt: skip
    """The vertices ``v0 : v1`` of a body posed at ``(R, p)``, in the frame with axes ``Rb``
    (columns) at ``cb``, into ``out`` (v1 - v0, 3)."""
    for v in range(v0, v1):
        w0 = (
            p[0]
            - cb[0]
            + R[0, 0] * vertices[v, 0]
            + R[0, 1] * vertices[v, 1]
            + R[0, 2] * vertices[v, 2]
        )
        w1 = (
            p[1]
            - cb[1]
            + R[1, 0] * vertices[v, 0]
            + R[1, 1] * vertices[v, 1]
            + R[1, 2] * vertices[v, 2]
        )
        w2 = (
            p[2]
            - cb[2]
            + R[2, 0] * vertices[v, 0]
            + R[2, 1] * vertices[v, 1]
            + R[2, 2] * vertices[v, 2]
        )
        for k in range(3):
            out[v - v0, k] = w0 * Rb[0, k] + w1 * Rb[1, k] + w2 * Rb[2, k]


def hull_planes(points: Array) -> tuple[Array, Array]:
    """The outward unit normals ``n`` (F, 3) of the faces of the convex hull of ``points`` (K, 3)
    and the hull's support along each, ``max_k n · points[k]`` (F,) (from the points themselves,
    so each plane bounds the hull exactly whatever the rounding of the normals)."""
    normals = np.unique(np.round(ConvexHull(points).equations[:, :3], 12), axis=0)
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    return normals, (points @ normals.T).max(axis=0)


@njit(cache=True, nogil=True)
def hull_box_clearance(
    R: Array, p: Array, normals: Array, support: Array, f0: int, f1: int, Rb: Array, cb: Array,
    half: Array, enough: float,
) -> float:  # fmt: skip
    """Lower bound on the distance from a convex hull with face planes ``normals[f0 : f1]``,
    ``support[f0 : f1]`` (:func:`hull_planes`, in a body frame posed at ``(R, p)``) to the box at
    ``cb`` with axes ``Rb`` (columns) and half sizes ``half``.

    Each face plane separates: every hull point has ``n · x <= n · p + support`` (world ``n``)
    and every box point ``n · x >= n · cb - Σ_k half_k |n · Rb_k|``, so the hull is at least the
    difference from the box; the largest difference over the faces (separating-axis theorem),
    or the first that exceeds ``enough`` (a caller asking only whether the bodies are that far
    apart needs no more).
    """
    best = -np.inf
    for f in range(f0, f1):
        n0 = R[0, 0] * normals[f, 0] + R[0, 1] * normals[f, 1] + R[0, 2] * normals[f, 2]
        n1 = R[1, 0] * normals[f, 0] + R[1, 1] * normals[f, 1] + R[1, 2] * normals[f, 2]
        n2 = R[2, 0] * normals[f, 0] + R[2, 1] * normals[f, 1] + R[2, 2] * normals[f, 2]
        gap = n0 * (cb[0] - p[0]) + n1 * (cb[1] - p[1]) + n2 * (cb[2] - p[2]) - support[f]
        for k in range(3):
            gap -= half[k] * abs(n0 * Rb[0, k] + n1 * Rb[1, k] + n2 * Rb[2, k])
        best = max(best, gap)
        if best > enough:
            break
    return float(best)


@njit(cache=True, nogil=True)
def hull_cylinder_clearance(
    R: Array, p: Array, vertices: Array, v0: int, v1: int, Rc: Array, c: Array, radius: float,
    half_length: float, scratch: Array,
) -> float:  # fmt: skip
    """Lower bound on the distance from the convex hull of ``vertices[v0 : v1]`` (in a body frame
    posed at ``(R, p)``) to the solid cylinder at ``c`` whose axis is ``Rc``'s third column.

    As :func:`cylinder_clearance` with the hull's own extents: ``|z| - h`` is bounded by the slab
    gap of the vertices' axial interval, and the radial distance ``ρ`` of every hull point by its
    projection on one radial direction ``u`` (toward the vertex nearest the axis), whose least
    value over the hull is attained at a vertex. ``scratch`` holds >= v1 - v0 rows of 3.
    """
    _to_local(R, p, vertices, v0, v1, Rc, c, scratch)
    lo, hi, nearest, ux, uy = np.inf, -np.inf, np.inf, 0.0, 0.0
    for v in range(v1 - v0):
        lo, hi = min(lo, scratch[v, 2]), max(hi, scratch[v, 2])
        rho2 = scratch[v, 0] ** 2 + scratch[v, 1] ** 2
        if rho2 < nearest:
            nearest, ux, uy = rho2, scratch[v, 0], scratch[v, 1]
    gz = _slab_gap(lo, hi, half_length)
    norm = np.sqrt(ux * ux + uy * uy)
    g_rho = 0.0
    if norm > 0.0:
        least = np.inf
        for v in range(v1 - v0):
            least = min(least, (ux * scratch[v, 0] + uy * scratch[v, 1]) / norm)
        g_rho = max(least - radius, 0.0)
    return float(np.sqrt(g_rho * g_rho + gz * gz))
