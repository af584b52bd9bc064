"""The generic RRT* core on a plain geometric problem: straight-line connect, path-length cost."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from geometric_problem import StraightLineModel

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import ConfigError, PlanningError
from imu_ipp_ros.core.planning.belief import NodeData
from imu_ipp_ros.core.planning.rrt_star import RRTStarConfig, plan_rrt_star
from imu_ipp_ros.core.planning.sampling import PoseBounds, mixture_sampler, rotation_angle, steer
from imu_ipp_ros.core.trajectories.trajectory import KinematicState

# A thin slab: effectively 2-D, so a few hundred nodes cover it densely.
BOUNDS = PoseBounds(np.zeros(3), np.array([1.0, 1.0, 0.02]))
START = NodeData(KinematicState.at_rest([0.05, 0.05, 0.01]))
GOAL = np.array([0.95, 0.95, 0.01])
OPTIMUM = float(np.linalg.norm(GOAL - START.state.p))
CONFIG = RRTStarConfig(
    max_nodes=100,
    orientation_weight=0.0,
    max_step=0.1,
    k=12,
    extraction="lowest_cost_leaf",
    min_step=1e-4,
)


def _plan(n: int, seed: int = 0, **changes: object):
    config = dataclasses.replace(CONFIG, max_nodes=n, **changes)
    return plan_rrt_star(START, StraightLineModel(), BOUNDS, config, np.random.default_rng(seed))


def _cost_to_goal(tree) -> float:
    """Cheapest cost of reaching the goal through a node within 0.1 m of it."""
    d = np.linalg.norm(tree.p - GOAL, axis=1)
    return float(np.min(np.where(d < 0.1, tree.cost + d, np.inf)))


def test_best_cost_decreases_with_nodes_and_approaches_the_straight_line() -> None:
    """More nodes give a cheaper path to the goal, within 3 % of the straight line at 1500."""
    costs = [_cost_to_goal(_plan(n).tree) for n in (150, 500, 1500)]
    assert costs[0] >= costs[1] >= costs[2]
    assert costs[0] > costs[2]
    assert costs[2] < 1.03 * OPTIMUM


def _mean_excess(tree) -> float:
    """Mean over nodes of cost minus the straight-line distance from the start (≥ 0)."""
    return float(np.mean(tree.cost - np.linalg.norm(tree.p - START.state.p, axis=1)))


def test_rewiring_beats_the_same_tree_without_rewiring() -> None:
    """At equal node count RRT* (rewire) puts its nodes on shorter branches than best-parent RRT."""
    with_rewire, without = (
        _mean_excess(_plan(400).tree),
        _mean_excess(_plan(400, rewire=False).tree),
    )
    assert 0 <= with_rewire < 0.8 * without


def test_rewiring_never_increases_a_node_cost_and_costs_are_branch_lengths() -> None:
    """Every node's final cost ≤ its cost when inserted, and equals its branch's path length."""
    result = _plan(400)
    tree = result.tree
    assert result.stats.rewires > 0
    assert np.all(tree.cost <= tree.insert_cost + 1e-12)
    for i in range(1, tree.p.shape[0]):
        branch = tree.branch(i)
        length = np.sum(np.linalg.norm(np.diff(tree.p[branch], axis=0), axis=1))
        assert tree.cost[i] == pytest.approx(length, abs=1e-12)
        edge = tree.edges[i]
        assert edge is not None
        np.testing.assert_allclose(edge.trajectory.p[0], tree.p[tree.parent[i]])
        assert edge.trajectory.t[0] == pytest.approx(tree.t[tree.parent[i]])


def test_lowest_cost_leaf_extraction_returns_a_leaf_branch_from_the_start() -> None:
    """The plan ends at the cheapest leaf, starts at the start pose and is time-continuous."""
    result = _plan(200)
    tree = result.tree
    leaves = np.setdiff1d(np.arange(1, tree.p.shape[0]), tree.parent)
    assert result.nodes is not None
    assert result.nodes[-1] in leaves
    assert result.cost == pytest.approx(tree.cost[leaves].min())
    np.testing.assert_allclose(result.trajectory.p[0], START.state.p)
    assert result.waypoint_positions.shape == (len(result.nodes), 3)


def test_radius_near_set_plans_too() -> None:
    """The shrinking-radius near set (capped at k) grows a tree whose costs are branch lengths."""
    tree = _plan(200, near="radius", radius_gamma=0.5).tree
    assert tree.p.shape[0] == 200
    assert np.all(tree.cost <= tree.insert_cost + 1e-12)


def test_same_seed_same_plan_different_seed_different_tree() -> None:
    """Planning is deterministic given the seed; another seed grows another tree."""
    a, b, c = _plan(150, seed=3), _plan(150, seed=3), _plan(150, seed=4)
    np.testing.assert_array_equal(a.tree.p, b.tree.p)
    np.testing.assert_array_equal(a.tree.parent, b.tree.parent)
    np.testing.assert_array_equal(a.trajectory.p, b.trajectory.p)
    assert not np.allclose(a.tree.p, c.tree.p)


def test_samples_stay_in_the_box_and_the_orientation_ball() -> None:
    """Uniform samples lie in the bounds; with max_angle = π their angle CDF is (θ − sin θ)/π."""
    rng = np.random.default_rng(0)
    bounds = PoseBounds([0, 0, 0], [1, 2, 3], so3.exp([0.3, 0, 0]), 0.7)
    p, R = bounds.sample(rng, 4000)
    assert np.all(bounds.contains(p, R))
    assert rotation_angle(bounds.R_ref, R).max() > 0.6
    full = PoseBounds([0, 0, 0], [1, 1, 1])
    _, R = full.sample(rng, 20000)
    theta = np.sort(rotation_angle(np.eye(3), R))
    haar = (theta - np.sin(theta)) / np.pi
    assert np.max(np.abs(haar - np.arange(1, theta.size + 1) / theta.size)) < 0.015


def test_steer_moves_at_most_max_step_along_the_geodesic() -> None:
    """A far pose is pulled in to distance max_step; a near one is kept."""
    p0, R0 = np.zeros(3), np.eye(3)
    p1, R1 = np.array([1.0, 0, 0]), so3.exp([0, 0, 1.0])
    p, R = steer(p0, R0, p1, R1, 0.5, orientation_weight=1.0)
    d = np.sqrt(np.sum(p**2) + rotation_angle(R0, R) ** 2)
    assert d == pytest.approx(0.5)
    np.testing.assert_allclose(so3.log(R), [0, 0, 0.5 / np.sqrt(2)], atol=1e-12)
    q, _ = steer(p0, R0, p1 * 0.1, R0, 0.5, orientation_weight=1.0)
    np.testing.assert_array_equal(q, p1 * 0.1)


def test_roadmap_mixture_draws_from_the_roadmap_with_its_probability() -> None:
    """With probability 0.3 a sample comes from the roadmap (a fixed pose here)."""
    pose_p = np.array([0.5, 0.5, 0.5])

    def roadmap(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        return np.tile(pose_p, (n, 1)), np.tile(np.eye(3), (n, 1, 1))

    sampler = mixture_sampler(BOUNDS.sample, roadmap, 0.3)
    p, _ = sampler(np.random.default_rng(0), 5000)
    share = np.mean(np.all(p == pose_p, axis=1))
    assert share == pytest.approx(0.3, abs=0.03)
    with pytest.raises(ConfigError, match="no roadmap sampler was given"):
        mixture_sampler(BOUNDS.sample, None, 0.5)


def test_bad_bounds_and_node_budget_raise_planning_errors() -> None:
    """Inverted or empty bounds and a node budget below 2 are refused before any work."""
    with pytest.raises(
        PlanningError, match=r"empty or inverted on axis y: lower 1 m must be < upper 0"
    ):
        PoseBounds([0, 1, 0], [1, 0, 1])
    with pytest.raises(PlanningError, match="empty or inverted on axis z"):
        PoseBounds([0, 0, 0.5], [1, 1, 0.5])
    with pytest.raises(PlanningError, match=r"rrt_star.max_nodes must be an integer ≥ 2, got 1"):
        RRTStarConfig(max_nodes=1)
    with pytest.raises(ConfigError, match=r"rrt_star.k = 0 is out of range: allowed \[1, 10000\]"):
        RRTStarConfig(k=0)
    outside = NodeData(KinematicState.at_rest([2.0, 0.5, 0.01]))
    model = StraightLineModel()
    with pytest.raises(PlanningError, match=r"start pose .* lies outside the bounds"):
        plan_rrt_star(outside, model, BOUNDS, CONFIG, np.random.default_rng(0))
    assert model.calls == 0


def test_a_model_that_rejects_everything_raises_with_the_counts() -> None:
    """Every edge rejected: PlanningError naming the reason and how many, after max_failed_samples."""
    model = StraightLineModel(reject="collision")
    config = dataclasses.replace(CONFIG, max_failed_samples=25)
    with pytest.raises(
        PlanningError,
        match=r"after 25 samples: 25 of 25 edges evaluated were rejected \(collision: 25\)",
    ):
        plan_rrt_star(START, model, BOUNDS, config, np.random.default_rng(0))
