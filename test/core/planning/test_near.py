"""Near sets and steering of the RRT* against a brute-force sort of all node distances."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.planning.belief import Edge, NodeData
from imu_ipp_ros.core.planning.near import NearSets
from imu_ipp_ros.core.planning.sampling import pose_distance
from imu_ipp_ros.core.planning.tree import Tree
from imu_ipp_ros.core.trajectories.trajectory import KinematicState, Trajectory


def _tree(n: int, rng: np.random.Generator) -> Tree:
    """A chain of ``n`` nodes at random poses (the edges only carry the end pose)."""
    tree = Tree(n, NodeData(KinematicState.at_rest(np.zeros(3))))
    for i in range(1, n):
        p = rng.uniform(-1.0, 1.0, 3)
        R = so3.exp(rng.uniform(-1.0, 1.0, 3))
        t = np.array([0.0, 1.0])
        traj = Trajectory(
            t,
            np.stack([p, p]),
            np.zeros((2, 3)),
            np.zeros((2, 3)),
            np.stack([R, R]),
            np.zeros((2, 3)),
        )
        tree.add(i - 1, Edge(traj, 0.0), float(i))
    return tree


@pytest.mark.parametrize("gamma", [None, 0.9])
def test_near_set_is_the_k_nearest_or_those_in_the_radius_nearest_first(
    gamma: float | None,
) -> None:
    """k nearest by a full sort; with a radius, those of them inside it, and always the nearest."""
    rng = np.random.default_rng(5)
    tree = _tree(60, rng)
    near = NearSets(k=7, radius_gamma=gamma, orientation_weight=0.3, max_step=0.2, min_step=1e-3)
    radius = np.inf if gamma is None else gamma * (np.log(61) / 61) ** (1.0 / 6.0)
    dists = pose_distance(
        rng.uniform(-1, 1, (20, 3)), so3.exp(rng.uniform(-1, 1, (20, 3))), tree.p, tree.R, 0.3
    )
    for dist, got in zip(dists, near.near(tree, dists), strict=True):
        expected = np.argsort(dist, kind="stable")[:7]
        expected = expected[(dist[expected] <= radius) | (np.arange(7) == 0)]
        np.testing.assert_array_equal(got, expected)


def test_candidates_are_steered_within_max_step_and_too_close_samples_dropped() -> None:
    """Every candidate lies within max_step of the tree; a sample on a node counts as too_close."""
    rng = np.random.default_rng(6)
    tree = _tree(30, rng)
    near = NearSets(k=5, radius_gamma=None, orientation_weight=0.3, max_step=0.2, min_step=1e-3)
    ps = np.concatenate([rng.uniform(-3, 3, (10, 3)), tree.p[4:5]])
    Rs = np.concatenate([so3.exp(rng.uniform(-2, 2, (10, 3))), tree.R[4:5]])
    rejections: Counter[str] = Counter()
    out = near.candidates(tree, ps, Rs, rejections)
    assert len(out) == 10 and rejections == Counter(too_close=1)
    for p, R, idx in out:
        dist = pose_distance(p, R, tree.p[:30], tree.R[:30], 0.3)
        assert dist.min() <= 0.2 + 1e-9
        np.testing.assert_array_equal(idx, np.argsort(dist, kind="stable")[:5])


@pytest.mark.parametrize("weight", [0.0, 0.3])
def test_pose_distance_is_the_weighted_position_and_geodesic_angle(weight: float) -> None:
    """pose_distance against |Δp| and the angle |Log(R_qᵀ R_i)| from so3, for one query and a batch."""
    rng = np.random.default_rng(8)
    p_all, P = rng.uniform(-1, 1, (2, 40, 3))
    R_all, R = so3.exp(rng.uniform(-2, 2, (2, 40, 3)))
    angle = np.linalg.norm(so3.log(np.swapaxes(R, 1, 2)[:, None] @ R_all[None]), axis=2)
    expected = np.sqrt(np.sum((P[:, None] - p_all[None]) ** 2, axis=2) + (weight * angle) ** 2)
    np.testing.assert_allclose(pose_distance(P, R, p_all, R_all, weight), expected, atol=1e-7)
    np.testing.assert_allclose(
        pose_distance(P[3], R[3], p_all, R_all, weight), expected[3], atol=1e-7
    )
