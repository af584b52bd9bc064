"""The capsule broad phase never changes a collision verdict: on 10 000 random edges near the
obstacles and the arm itself, ``first_collisions`` (capsule bounds, coal only where a bound is not
conclusive) finds exactly the first colliding configuration that coal finds checking every
configuration in order (``first_collision``), so it can neither accept an edge coal rejects nor
reject one coal accepts."""

from __future__ import annotations

import numpy as np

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
