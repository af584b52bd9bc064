"""The greedy planner (paper baseline, K = 5) on the default scenario."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from belief_problem import SCENARIO, SETTINGS, model, random_motion

from imu_ipp_ros.core.cost import bias_uncertainty
from imu_ipp_ros.core.errors import ConfigError, PlanningError
from imu_ipp_ros.core.planning.belief import NodeData
from imu_ipp_ros.core.planning.greedy import GreedyConfig, plan_greedy
from imu_ipp_ros.core.planning.validity import EdgeVerdict
from imu_ipp_ros.core.trajectory import Trajectory

CONFIG = dataclasses.replace(SETTINGS.greedy, duration=8.0)


def _plan(seed: int = 0, config: GreedyConfig = CONFIG, **cost_changes: object):
    return plan_greedy(
        SCENARIO.start_node(),
        model(**cost_changes),
        SCENARIO.bounds,
        config,
        np.random.default_rng(seed),
    )


def test_greedy_reduces_the_bias_trace_faster_than_random_reachable_motion() -> None:
    """Choosing the best of 5 candidates by Δtr(P_b) ends with a smaller bias trace than random
    reachable poses (same steering distance, same connector) at the same time."""
    result = _plan(mode="bias")
    T = result.trajectory.duration
    for seed in range(3):
        t, trace = random_motion(
            model(),
            SCENARIO.start_node(),
            SCENARIO.bounds,
            T,
            np.random.default_rng(100 + seed),
            CONFIG.max_step,
            CONFIG.orientation_weight,
        )
        assert result.bias_trace[-1] < np.interp(T, t, trace)


def test_adaptive_greedy_switches_to_the_position_trace_after_convergence() -> None:
    """Once δ < λ the adaptive planner minimizes the position trace: over the same horizon it
    ends with a smaller tr(P_r) than the bias-only planner, which keeps chasing tr(P_b)."""
    config = dataclasses.replace(CONFIG, duration=12.0)
    adaptive = _plan(config=config)
    bias_only = _plan(config=config, mode="bias")
    assert bias_uncertainty(adaptive.P_end)[0] < SETTINGS.cost.threshold
    assert adaptive.position_trace[-1] < bias_only.position_trace[-1]
    assert bias_only.bias_trace[-1] < adaptive.bias_trace[-1]


def test_greedy_plan_lasts_the_duration_and_is_seeded() -> None:
    """The plan covers the configured duration by at most one segment; seeds repeat plans."""
    a, b, c = _plan(5), _plan(5), _plan(6)
    assert CONFIG.duration <= a.trajectory.duration < CONFIG.duration + 5.0
    np.testing.assert_array_equal(a.trajectory.p, b.trajectory.p)
    assert not np.allclose(a.waypoint_positions[1], c.waypoint_positions[1])
    assert a.stats.edges_evaluated == CONFIG.candidates * (len(a.waypoint_positions) - 1)
    assert a.bias_trace.shape == (len(a.trajectory),)


def test_greedy_with_everything_rejected_raises_with_the_counts() -> None:
    """A validator that rejects all candidates stops the planner with the reasons counted."""

    def reject(traj: Trajectory, q_start: np.ndarray | None) -> EdgeVerdict:
        return EdgeVerdict("joint_limit")

    config = dataclasses.replace(CONFIG, max_failed_steps=3)
    with pytest.raises(
        PlanningError,
        match=r"all 5 candidates of 3 consecutive steps were rejected; 15 of 15 edges rejected "
        r"\(joint_limit: 15\)",
    ):
        plan_greedy(
            SCENARIO.start_node(), model(reject), SCENARIO.bounds, config, np.random.default_rng(0)
        )


def test_greedy_refuses_a_bad_start_and_bad_config() -> None:
    """A NaN start covariance and out-of-range parameters raise named errors."""
    P = SCENARIO.prior.covariance()
    P[0, 0] = np.nan
    with pytest.raises(PlanningError, match="start covariance holds 1 NaN/inf"):
        plan_greedy(
            NodeData(SCENARIO.start_node().state, P),
            model(),
            SCENARIO.bounds,
            CONFIG,
            np.random.default_rng(0),
        )
    with pytest.raises(ConfigError, match=r"greedy.candidates must be an integer ≥ 1, got 0"):
        GreedyConfig(candidates=0)
    with pytest.raises(ConfigError, match=r"greedy.duration must be > 0 s, got -1"):
        GreedyConfig(duration=-1)
