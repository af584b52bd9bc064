"""The capsule broad phase never changes a collision verdict: on 10 000 random edges near the
obstacles and the arm itself, ``first_collisions`` (capsule bounds, coal only where a bound is not
conclusive) finds exactly the first colliding configuration that coal finds checking every
configuration in order (``first_collision``), so it can neither accept an edge coal rejects nor
reject one coal accepts."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from imu_ipp_ros.core.arm.ur5 import UR5

EDGES = 10_000
POINTS = 6  # configurations per edge, along a straight joint-space line


def _edges_near_contact(arm: UR5, rng: np.random.Generator) -> np.ndarray:
    """(EDGES, POINTS, 6) joint-space segments from a collision-free configuration (uniform inside
    the limits: 85 % of those collide, so free ones lie close to the table, the obstacles or the
    arm itself) by a random step of ~0.4 rad per joint."""
    starts = np.zeros((0, 6))
    while len(starts) < EDGES:
        Q = rng.uniform(arm.lower, arm.upper, (4 * EDGES, 6))
        starts = np.vstack([starts, Q[~arm.in_collision_many(Q)]])
    q0 = starts[:EDGES]
    q1 = np.clip(q0 + rng.normal(0.0, 0.4, (EDGES, 6)), arm.lower, arm.upper)
    s = np.linspace(0.0, 1.0, POINTS)[None, :, None]
    return q0[:, None] + s * (q1 - q0)[:, None]


def test_broad_phase_finds_exactly_the_first_collision_coal_finds(arm: UR5) -> None:
    runs = _edges_near_contact(arm, np.random.default_rng(11))
    exact = [arm.first_collision(run) for run in runs]
    fast = arm.first_collisions(runs.reshape(-1, 6), np.arange(EDGES) * POINTS)
    assert fast == exact
    # Near contact: every edge starts free and a good share runs into a collision on the way
    # (its configurations come arbitrarily close to touching before the first hit).
    hits = np.array([h is not None for h in exact])
    assert all(h is None or h > 0 for h in exact)
    assert 0.2 < hits.mean() < 0.6, hits.mean()


def test_colliding_pairs_are_every_pair_coal_reports(arm: UR5) -> None:
    """``colliding_pairs`` (coal only on the pairs the broad phase cannot clear) names exactly the
    pairs coal finds checking all of them, at configurations that collide in many ways."""
    rng = np.random.default_rng(5)
    Q = rng.uniform(arm.lower, arm.upper, (400, 6))
    objs, pairs = arm.geom.geometryObjects, arm.geom.collisionPairs
    several = 0
    for q in Q:
        pin.computeCollisions(arm.model, arm.data, arm.geom, arm.geom_data, q, False)
        exact = [
            (objs[p.first].name, objs[p.second].name)
            for k, p in enumerate(pairs)
            if arm.geom_data.collisionResults[k].isCollision()
        ]
        assert arm.colliding_pairs(q) == exact
        several += len(exact) > 1
    assert several > 50, several  # not only free or single-contact configurations


def test_every_broad_phase_bound_is_below_coals_distance(arm: UR5) -> None:
    """Each pair's bound (sphere, capsule, hull planes against boxes, hull extents against
    cylinders) never exceeds coal's exact distance, at configurations near contact; and the hull
    bounds are tight enough to clear most pairs that are in fact clear (else coal is asked)."""
    starts = _edges_near_contact(arm, np.random.default_rng(12))[:300]
    Q = starts.reshape(-1, 6)
    bounds = arm._checker.clearances(Q)
    finite = np.isfinite(bounds)
    threshold = arm.config.collision_margin + 1e-4
    clear = cleared = 0
    for q, row, ok in zip(Q, bounds, finite, strict=True):
        pin.updateGeometryPlacements(arm.model, arm.data, arm.geom, arm.geom_data, q)
        for k in np.flatnonzero(ok):
            exact = pin.computeDistance(arm.geom, arm.geom_data, int(k)).min_distance
            assert row[k] <= max(exact, 0.0) + 1e-6, (k, row[k], exact)
            clear += exact > 2.0 * threshold
            cleared += exact > 2.0 * threshold and row[k] > threshold
    assert cleared > 0.9 * clear, (cleared, clear)
