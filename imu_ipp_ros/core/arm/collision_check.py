"""Collision checks of many configurations: a capsule broad phase, coal only where it is needed.

Checking a configuration exactly (``UR5.in_collision``: Pinocchio + coal on every pair of convex
hulls, payload and obstacles) costs tens of microseconds; an edge has dozens of checkpoints. Most
pairs are far apart at most checkpoints, which cheap bounds prove:

1. Every moving or fixed robot body (a convex hull or a box) gets an enclosing capsule
   (:func:`~.capsules.enclosing_capsule`) in its joint frame, and every obstacle keeps its exact
   shape (half-space, box, cylinder).
2. For all checkpoints at once, the joint frames come from :class:`~.kinematics.SerialKinematics`
   and each pair gets a lower bound on its distance: a bounding sphere for robot-robot pairs, then
   the capsule-capsule distance where the spheres are too close; the capsule against the
   obstacle's exact solid for the others (:mod:`.capsules`). Where a capsule bound is not
   enough against a box (the payload) or a cylinder (the camera cable), the hull itself: its face
   planes as separating planes against the box, its extents against the cylinder.
3. A pair whose bound exceeds the security margin (plus ``_CUSHION`` for coal's tolerances) cannot
   be reported by coal, so only the others are handed to coal, pair by pair
   (``pin.computeCollision`` with the same requests as ``UR5.in_collision``), in checkpoint order.

A configuration is therefore reported in collision exactly when ``UR5.in_collision`` reports it,
and :meth:`CollisionChecker.first_collisions` gives exactly what ``UR5.first_collision`` gives for
each run of checkpoints (a test compares the two on ten thousand edges near obstacles).
A pair of shapes without a bound here (none in the UR5 cell) always goes to coal.
"""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin
from numba import njit
from numpy.typing import NDArray

from ..checks import Array
from .capsules import (
    box_clearance,
    capsule_clearance,
    cylinder_clearance,
    enclosing_capsule,
    hull_box_clearance,
    hull_cylinder_clearance,
    hull_planes,
)
from .kinematics import SerialKinematics

__all__ = ["CollisionChecker"]

# A bound must exceed the security margin by this much [m] before coal is skipped: far above
# coal's GJK tolerance (1e-6) and the rounding of the bounds.
_CUSHION = 1e-4


def _local_points(obj: pin.GeometryObject) -> Array | None:
    """The vertices of a convex or box geometry in its parent joint's frame, else ``None``."""
    g = obj.geometry
    if isinstance(g, coal.ConvexBase):
        P = np.array(g.points())
    elif isinstance(g, coal.Box):
        P = np.array(np.meshgrid(*[[-h, h] for h in g.halfSide], indexing="ij")).reshape(3, -1).T
    else:
        return None
    M = obj.placement
    return np.asarray(P @ np.array(M.rotation).T + np.array(M.translation))


def _turn_clearance(
    model: pin.Model, geom: pin.GeometryModel, k: int, joint: int, points: Array
) -> float:
    """A lower bound on pair ``k``'s distance over a whole turn of ``joint``, the only joint between
    its two bodies, the later body's vertices ``points`` (in ``joint``'s frame) rotating with it.

    Coal's distance on a grid of ``G`` angles; between grid angles a point at distance ``ρ`` from
    the axis moves at most ``ρ π / G``, so the least grid distance minus that bounds the rest.
    """
    G = 720
    data, geom_data = model.createData(), pin.GeometryData(geom)
    axis = "XYZ".index(model.joints[joint].shortname()[-1])
    rho = float(np.linalg.norm(np.delete(points, axis, axis=1), axis=1).max())
    q = np.zeros(model.nq)
    least = np.inf
    for angle in np.arange(G) * (2.0 * np.pi / G):
        q[joint - 1] = angle
        pin.updateGeometryPlacements(model, data, geom, geom_data, q)
        least = min(least, pin.computeDistance(geom, geom_data, k).min_distance)
    return float(least - rho * np.pi / G)


# Pair kinds of the kernel's table.
_NO_BOUND, _NEVER, _ROBOT, _HALFSPACE, _BOX, _CYLINDER = range(6)


@njit(cache=True, nogil=True)
def _clearance_kernel(
    R: Array, p: Array, joint: NDArray[np.int64], ends: Array, radius: Array, sphere: Array,
    is_box: NDArray[np.bool_], box_R: Array, box_c: Array, box_half: Array,
    vertices: Array, vstart: NDArray[np.int64], normals: Array, support: Array,
    fstart: NDArray[np.int64], kind: NDArray[np.int64],
    first: NDArray[np.int64], second: NDArray[np.int64],
    obs_R: Array, obs_c: Array, obs_size: Array, threshold: float,
) -> Array:  # fmt: skip
    """Lower bounds (N, P) on the pairs' distances at N configurations' joint frames (R, p)."""
    N, B, P = R.shape[0], len(joint), len(kind)
    out = np.empty((N, P))
    a, b, mid = np.empty((B, 3)), np.empty((B, 3)), np.empty((B, 3))
    bR, bc = np.empty((B, 3, 3)), np.empty((B, 3))
    scratch = np.empty((np.diff(vstart).max(), 3))
    for n in range(N):
        for i in range(B):  # capsule ends (and boxes) of every body in the world
            j = joint[i]
            for r in range(3):
                a[i, r] = b[i, r] = p[n, j, r]
                for k in range(3):
                    a[i, r] += R[n, j, r, k] * ends[i, 0, k]
                    b[i, r] += R[n, j, r, k] * ends[i, 1, k]
                mid[i, r] = 0.5 * (a[i, r] + b[i, r])
            if is_box[i]:
                for r in range(3):
                    bc[i, r] = p[n, j, r]
                    for k in range(3):
                        bc[i, r] += R[n, j, r, k] * box_c[i, k]
                        bR[i, r, k] = 0.0
                        for m in range(3):
                            bR[i, r, k] += R[n, j, r, m] * box_R[i, m, k]
        for q in range(P):
            i, o = first[q], second[q]
            t = kind[q]
            if t == _NO_BOUND:
                out[n, q] = -np.inf
            elif t == _NEVER:
                out[n, q] = np.inf
            elif t == _ROBOT:  # bounding spheres, then capsules, then an exact box if any
                dm = 0.0
                for r in range(3):
                    dm += (mid[i, r] - mid[o, r]) ** 2
                d = np.sqrt(dm) - sphere[i] - sphere[o]
                if d <= threshold:
                    d = capsule_clearance(a[i], b[i], radius[i], a[o], b[o], radius[o])
                    if d <= threshold and is_box[o] != is_box[i]:
                        x, y = (i, o) if is_box[o] else (o, i)
                        d = max(d, box_clearance(a[x], b[x], radius[x], bR[y], bc[y], box_half[y]))
                        if d <= threshold:  # the hull itself, against a plane between them
                            jx = joint[x]
                            d = max(d, hull_box_clearance(
                                R[n, jx], p[n, jx], normals, support, fstart[x], fstart[x + 1],
                                bR[y], bc[y], box_half[y], threshold,
                            ))  # fmt: skip
                out[n, q] = d
            elif t == _HALFSPACE:  # {x : n . x <= d}; n in obs_R[o, :, 0], d in obs_size[o, 0]
                # The capsule's lowest end first (exact for the capsule); where that is too close,
                # the hull's lowest vertex (exact for the body).
                ha = hb = -obs_size[o, 0]
                for r in range(3):
                    ha += obs_R[o, r, 0] * a[i, r]
                    hb += obs_R[o, r, 0] * b[i, r]
                d = min(ha, hb) - radius[i]
                if d <= threshold:
                    j = joint[i]
                    nl0 = nl1 = nl2 = 0.0
                    h = -obs_size[o, 0]
                    for r in range(3):
                        nl0 += obs_R[o, r, 0] * R[n, j, r, 0]
                        nl1 += obs_R[o, r, 0] * R[n, j, r, 1]
                        nl2 += obs_R[o, r, 0] * R[n, j, r, 2]
                        h += obs_R[o, r, 0] * p[n, j, r]
                    low = np.inf
                    for v in range(vstart[i], vstart[i + 1]):
                        low = min(
                            low, nl0 * vertices[v, 0] + nl1 * vertices[v, 1] + nl2 * vertices[v, 2]
                        )
                    d = low + h
                out[n, q] = d
            elif t == _BOX:
                out[n, q] = box_clearance(a[i], b[i], radius[i], obs_R[o], obs_c[o], obs_size[o])
            else:
                d = cylinder_clearance(
                    a[i], b[i], radius[i], obs_R[o], obs_c[o], obs_size[o, 0], obs_size[o, 1]
                )
                if d <= threshold:  # the hull's own extents
                    j = joint[i]
                    d = max(d, hull_cylinder_clearance(
                        R[n, j], p[n, j], vertices, vstart[i], vstart[i + 1], obs_R[o], obs_c[o],
                        obs_size[o, 0], obs_size[o, 1], scratch,
                    ))  # fmt: skip
                out[n, q] = d
    return out


class CollisionChecker:
    """Exact collision verdicts of a UR5 model for batches of configurations (module docstring).

    Args:
        model, data: The kinematic model and a Data of it (used for the narrow phase).
        geom, geom_data: The collision model and its data (requests with the security margin).
        kinematics: Batched kinematics of ``model``.
        margin: The security margin of every pair [m].
    """

    def __init__(
        self,
        model: pin.Model,
        data: pin.Data,
        geom: pin.GeometryModel,
        geom_data: pin.GeometryData,
        kinematics: SerialKinematics,
        margin: float,
    ) -> None:
        self._model, self._data, self._geom, self._geom_data = model, data, geom, geom_data
        self._kin = kinematics
        self._threshold = margin + _CUSHION
        objs = geom.geometryObjects
        # Robot bodies: everything with vertices; obstacles: fixed half-spaces, boxes, cylinders.
        is_obstacle = [
            o.parentJoint == 0 and isinstance(o.geometry, coal.Halfspace | coal.Box | coal.Cylinder)
            for o in objs
        ]
        body_of: dict[int, int] = {}
        vertices: list[Array] = []  # each body's hull vertices in its joint frame
        for i, o in enumerate(objs):
            pts = None if is_obstacle[i] else _local_points(o)
            if pts is not None:
                body_of[i] = len(vertices)
                vertices.append(pts)
        B = len(vertices)
        capsules = [enclosing_capsule(v) for v in vertices]
        self._joint = np.array([objs[i].parentJoint for i in body_of], dtype=np.int64)
        self._ends = np.array([(a, b) for a, b, _ in capsules]).reshape(B, 2, 3)
        self._radius = np.array([r for _, _, r in capsules])
        # Bounding spheres of the capsules: the midpoint, half the length plus the radius.
        self._sphere = 0.5 * np.linalg.norm(self._ends[:, 1] - self._ends[:, 0], axis=1)
        self._sphere += self._radius
        self._vertices = np.concatenate(vertices) if vertices else np.zeros((0, 3))
        self._vstart = np.concatenate([[0], np.cumsum([len(v) for v in vertices])]).astype(np.int64)
        # Each body's hull face planes (separating planes against boxes).
        planes = [hull_planes(v) for v in vertices]
        self._normals = np.concatenate([n for n, _ in planes]) if planes else np.zeros((0, 3))
        self._support = np.concatenate([h for _, h in planes]) if planes else np.zeros(0)
        self._fstart = np.concatenate([[0], np.cumsum([len(h) for _, h in planes])]).astype(
            np.int64
        )
        # Box bodies (ee link, payload) are also kept exact, against capsules.
        self._is_box = np.zeros(B, dtype=bool)
        self._box_R, self._box_c, self._box_half = (
            np.zeros((B, 3, 3)),
            np.zeros((B, 3)),
            np.zeros((B, 3)),
        )
        for i, bi in body_of.items():
            if isinstance(objs[i].geometry, coal.Box):
                M = objs[i].placement
                self._is_box[bi] = True
                self._box_R[bi], self._box_c[bi] = np.array(M.rotation), np.array(M.translation)
                self._box_half[bi] = objs[i].geometry.halfSide
        P = len(geom.collisionPairs)
        self._kind = np.full(P, _NO_BOUND, dtype=np.int64)  # no bound: coal always decides
        self._first, self._second = np.zeros(P, dtype=np.int64), np.zeros(P, dtype=np.int64)
        self._obs_R, self._obs_c, self._obs_size = (
            np.zeros((P, 3, 3)),
            np.zeros((P, 3)),
            np.zeros((P, 3)),
        )
        for k, pair in enumerate(geom.collisionPairs):
            i, j = pair.first, pair.second
            if i in body_of and j in body_of:
                bi, bj = sorted((body_of[i], body_of[j]), key=lambda b: self._joint[b])
                later = int(self._joint[bj])
                self._first[k], self._second[k] = bi, bj
                self._kind[k] = _ROBOT
                if later == self._joint[bi] + 1 and _turn_clearance(
                    model, geom, k, later, vertices[bj]
                ) > self._threshold:  # fmt: skip
                    self._kind[k] = _NEVER
                continue
            if j in body_of:
                i, j = j, i
            if i not in body_of or not is_obstacle[j]:
                continue
            g, M = objs[j].geometry, objs[j].placement
            R, c = np.array(M.rotation), np.array(M.translation)
            self._first[k], self._second[k] = body_of[i], k  # obstacle data stored per pair
            self._obs_R[k], self._obs_c[k] = R, c
            if isinstance(g, coal.Halfspace):  # {x : n . x <= d} in its frame, placed by (R, c)
                n = R @ np.array(g.n)
                self._obs_R[k, :, 0], self._obs_size[k, 0] = n, float(g.d + n @ c)
                self._kind[k] = _HALFSPACE
            elif isinstance(g, coal.Box):
                self._obs_size[k] = g.halfSide
                self._kind[k] = _BOX
            else:
                self._obs_size[k, :2] = (float(g.radius), float(g.halfLength))
                self._kind[k] = _CYLINDER

    def clearances(self, Q: Array) -> Array:
        """Lower bounds on every pair's distance at each configuration, (N, P) [m].

        ``-inf`` for pairs without a bound, ``inf`` for pairs that stay clear over the joints'
        whole range; a robot pair whose bounding spheres are clear of the threshold keeps the
        sphere bound (the capsule distance is not computed).
        """
        R, p = self._kin.joint_frames(Q)
        return np.asarray(_clearance_kernel(
            R, p, self._joint, self._ends, self._radius, self._sphere, self._is_box, self._box_R,
            self._box_c, self._box_half, self._vertices, self._vstart, self._normals,
            self._support, self._fstart, self._kind, self._first,
            self._second, self._obs_R, self._obs_c, self._obs_size, self._threshold,
        ))  # fmt: skip

    def uncertain(self, Q: Array) -> NDArray[np.bool_]:
        """Which pairs coal must decide at each configuration, (N, P)."""
        return np.asarray(self.clearances(Q) <= self._threshold)

    def colliding_pairs(self, q: Array) -> list[int]:
        """The pairs (indices into ``geom.collisionPairs``) in collision at ``q`` (6,): coal on the
        pairs the broad phase cannot clear, which are the only ones coal can report."""
        (unsure,) = np.nonzero(self.uncertain(q[None])[0])
        pin.updateGeometryPlacements(self._model, self._data, self._geom, self._geom_data, q)
        return [k for k in unsure.tolist() if pin.computeCollision(self._geom, self._geom_data, k)]

    def _collides(self, q: Array, pairs: list[int]) -> bool:
        pin.updateGeometryPlacements(self._model, self._data, self._geom, self._geom_data, q)
        return any(pin.computeCollision(self._geom, self._geom_data, k) for k in pairs)

    def first_collisions(
        self, Q: Array, starts: Sequence[int] | NDArray[np.int_]
    ) -> list[int | None]:
        """For each run ``Q[starts[e] : starts[e + 1]]`` (the last to the end), the index within
        the run of its first configuration in collision, ``None`` when the run is free.

        Args:
            Q: Configurations (N, 6) [rad], the runs one after the other, each in check order.
            starts: Where each run begins, increasing, ``starts[0] = 0``.
        """
        rows, cols = np.nonzero(self.uncertain(Q))
        cut = np.flatnonzero(np.diff(rows)) + 1
        group = [0, *cut.tolist(), len(rows)]  # the uncertain pairs of row rows[group[g]]
        unsure_rows = rows[group[:-1]].tolist() if len(rows) else []
        pairs = cols.tolist()
        bounds = [*np.asarray(starts).tolist(), len(Q)]
        out: list[int | None] = []
        for lo, hi in itertools.pairwise(bounds):
            hit = None
            for g in range(
                bisect.bisect_left(unsure_rows, lo), bisect.bisect_left(unsure_rows, hi)
            ):
                r = unsure_rows[g]
                if self._collides(Q[r], pairs[group[g] : group[g + 1]]):
                    hit = r - lo
                    break
            out.append(hit)
        return out
