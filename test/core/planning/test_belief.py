"""Belief RRT* on the default scenario: re-propagation invariant, validity hook, bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from belief_problem import SCENARIO, SETTINGS, assert_beats_random_motion, model

from imu_ipp_ros.core.errors import PlanningError
from imu_ipp_ros.core.planning.belief import NodeData
from imu_ipp_ros.core.planning.cost import edge_cost
from imu_ipp_ros.core.planning.rrt_star import plan_rrt_star
from imu_ipp_ros.core.planning.validity import EdgeVerdict
from imu_ipp_ros.core.trajectories.trajectory import Trajectory

CONFIG = dataclasses.replace(
    SETTINGS.rrt_star, max_nodes=30, k=6, budget=1000.0, min_duration=0.0, batch=4
)


@pytest.fixture(scope="module")
def planned():
    """A 30-node belief RRT* on the default scenario, with its edge model."""
    edge_model = model()
    result = plan_rrt_star(
        SCENARIO.start_node(), edge_model, SCENARIO.bounds, CONFIG, np.random.default_rng(0)
    )
    return edge_model, result


def test_every_node_covariance_equals_a_fresh_forecast_along_its_current_branch(planned) -> None:
    """Re-propagation invariant: re-connecting and re-forecasting each branch from the start
    reproduces every stored covariance, trajectory and cost (after rewires moved subtrees)."""
    edge_model, result = planned
    tree = result.tree
    assert result.stats.rewires > 0 and result.stats.repropagated_edges > 0
    start = SCENARIO.start_node()
    for i in range(1, tree.p.shape[0]):
        node, total = start, 0.0
        for j in tree.branch(i)[1:]:
            traj = edge_model.connector.connect(node.state, tree.p[j], tree.R[j])
            fc = edge_model.forecaster.forecast(node.P, [traj], extrinsics=SCENARIO.extrinsics)
            total += float(edge_cost(node.P, fc.P, SETTINGS.cost)[0])
            node = NodeData(traj.final_state, fc.P[0])
        np.testing.assert_allclose(tree.P[i], node.P, rtol=1e-9, atol=1e-15)
        assert tree.cost[i] == pytest.approx(total, rel=1e-9, abs=1e-15)
        assert tree.t[i] == pytest.approx(node.state.t, abs=1e-9)
        edge = tree.edges[i]
        np.testing.assert_allclose(edge.trajectory.p, traj.p, atol=1e-12)


def test_rewiring_never_increases_a_node_cost_on_the_belief_tree(planned) -> None:
    """With branch-dependent beliefs every node still ends no costlier than when inserted."""
    tree = planned[1].tree
    assert np.all(tree.cost <= tree.insert_cost + 1e-12 * (1 + np.abs(tree.insert_cost)))


def test_plan_is_continuous_and_carries_traces_and_the_tree(planned) -> None:
    """The plan's trajectory starts at the start state, its traces match its samples and its
    last covariance is the end node's; the tree has node poses and parent indices."""
    result = planned[1]
    assert result.trajectory.t[0] == 0.0
    assert result.bias_trace.shape == (len(result.trajectory),)
    assert result.bias_trace[0] == pytest.approx(np.trace(SCENARIO.prior.covariance()[9:15, 9:15]))
    np.testing.assert_allclose(result.P_end, result.tree.P[result.nodes[-1]])
    assert result.bias_trace[-1] == pytest.approx(np.trace(result.P_end[9:15, 9:15]))
    assert result.tree.parent[0] == -1 and np.all(result.tree.parent[1:] >= 0)


def test_rrt_plan_reduces_the_bias_trace_faster_than_random_reachable_motion() -> None:
    """At the plan's end time its bias trace is below that of random motions of equal duration."""
    config = dataclasses.replace(CONFIG, max_nodes=40, budget=12.0, min_duration=6.0)
    result = plan_rrt_star(
        SCENARIO.start_node(), model(), SCENARIO.bounds, config, np.random.default_rng(1)
    )
    assert result.bias_trace is not None
    assert_beats_random_motion(
        float(result.bias_trace[-1]),
        result.trajectory.duration,
        config.max_step,
        config.orientation_weight,
    )


class _FakeArm:
    """Rejects edges that rise above z = 0.5 m; q_end encodes the edge's end position."""

    def __init__(self) -> None:
        self.q_start_errors: list[float] = []

    def __call__(self, traj: Trajectory, q_start: np.ndarray | None) -> EdgeVerdict:
        if q_start is not None:
            self.q_start_errors.append(float(np.abs(q_start[:3] - traj.p[0]).max()))
        if traj.p[:, 2].max() > 0.5:
            return EdgeVerdict("collision")
        return EdgeVerdict(None, np.concatenate([traj.p[-1], np.zeros(3)]))


def test_validity_hook_rejects_edges_counts_reasons_and_chains_arm_configurations() -> None:
    """Rejected edges never enter the tree, are counted by reason, and each edge gets its start
    node's stored arm configuration as q_start."""
    arm = _FakeArm()
    start = SCENARIO.start_node(q=np.concatenate([SCENARIO.start_position, np.zeros(3)]))
    config = dataclasses.replace(CONFIG, max_nodes=25)
    result = plan_rrt_star(start, model(arm), SCENARIO.bounds, config, np.random.default_rng(2))
    assert result.stats.rejections["collision"] > 0
    for edge in result.tree.edges[1:]:
        assert edge.trajectory.p[:, 2].max() <= 0.5
    assert arm.q_start_errors and max(arm.q_start_errors) < 1e-9


def test_a_validator_that_rejects_everything_raises_with_counts_before_more_work() -> None:
    """All edges rejected: PlanningError saying how many were rejected and why, after
    max_failed_samples samples rather than the whole sample budget."""

    def reject(traj: Trajectory, q_start: np.ndarray | None) -> EdgeVerdict:
        return EdgeVerdict("ik")

    edge_model = model(reject)
    config = dataclasses.replace(CONFIG, max_failed_samples=10)
    with pytest.raises(
        PlanningError, match=r"after 10 samples: 10 of 10 edges evaluated were rejected \(ik: 10\)"
    ):
        plan_rrt_star(
            SCENARIO.start_node(), edge_model, SCENARIO.bounds, config, np.random.default_rng(0)
        )
    assert edge_model.filter_steps == 0


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({(3, 3): np.nan}, r"start covariance contains NaN or inf \(1 entries\)"),
        ({(9, 9): -1.0}, "start covariance is not positive definite: smallest eigenvalue -1"),
        ({(0, 1): 1e-3}, "start covariance is not symmetric"),
    ],
)
def test_bad_start_covariance_is_refused_before_any_edge(change, message) -> None:
    """A NaN, indefinite or asymmetric start covariance raises PlanningError up front."""
    P = SCENARIO.prior.covariance()
    for index, value in change.items():
        P[index] = value
    start = NodeData(SCENARIO.start_node().state, P)
    edge_model = model()
    with pytest.raises(PlanningError, match=message):
        plan_rrt_star(start, edge_model, SCENARIO.bounds, CONFIG, np.random.default_rng(0))
    assert edge_model.filter_steps == 0
