"""The greedy planner (paper baseline, K = 5) on the default scenario."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from belief_problem import SCENARIO, SETTINGS, assert_beats_random_motion, model

from imu_ipp_ros.core.errors import ConfigError, PlanningError
from imu_ipp_ros.core.planning.belief import NodeData
from imu_ipp_ros.core.planning.cost import bias_uncertainty
from imu_ipp_ros.core.planning.greedy import GreedyConfig, plan_greedy
from imu_ipp_ros.core.planning.validity import EdgeVerdict
from imu_ipp_ros.core.trajectories.trajectory import Trajectory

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
    assert result.bias_trace is not None
    assert_beats_random_motion(
        float(result.bias_trace[-1]),
        result.trajectory.duration,
        CONFIG.max_step,
        CONFIG.orientation_weight,
    )


class _Recorder:
    """Wraps an edge model and records each step's start node and candidate edges."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.steps: list[tuple[NodeData, list]] = []

    @property
    def filter_steps(self) -> int:
        return self.inner.filter_steps

    def edges(self, starts, goal_p, goal_R, trajectories=None, verdicts=None):
        out = self.inner.edges(starts, goal_p, goal_R, trajectories, verdicts)
        self.steps.append((starts[0], out))
        return out


def test_adaptive_greedy_takes_the_bias_trace_until_delta_falls_below_lambda() -> None:
    """Each executed step is the candidate with the smallest end tr(P_b) while δ ≥ λ at its
    start, and the smallest end tr(P_r) after; both phases occur in a 12 s plan."""
    recorder = _Recorder(model())
    config = dataclasses.replace(CONFIG, duration=12.0)
    result = plan_greedy(
        SCENARIO.start_node(), recorder, SCENARIO.bounds, config, np.random.default_rng(0)
    )
    phases = []
    for k, (start, candidates) in enumerate(recorder.steps):
        P_ends = np.stack([c.P_end for c in candidates])
        in_bias = bias_uncertainty(start.P)[0] >= SETTINGS.cost.threshold
        block = slice(9, 15) if in_bias else slice(0, 3)
        best = int(np.argmin([np.trace(P[block, block]) for P in P_ends]))
        np.testing.assert_array_equal(
            result.waypoint_positions[k + 1], candidates[best].end.state.p
        )
        phases.append(in_bias)
    assert phases[0] and not phases[-1]
    assert phases == sorted(phases, reverse=True)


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
        match=r"all 5 candidates of 3 consecutive steps were rejected; "
        r"15 of 15 edges evaluated were rejected "
        r"\(joint_limit: 15\)",
    ):
        plan_greedy(
            SCENARIO.start_node(), model(reject), SCENARIO.bounds, config, np.random.default_rng(0)
        )


def test_greedy_refuses_a_bad_start_and_bad_config() -> None:
    """A NaN start covariance and out-of-range parameters raise named errors."""
    P = SCENARIO.prior.covariance()
    P[0, 0] = np.nan
    with pytest.raises(PlanningError, match=r"start covariance contains NaN or inf \(1 entries\)"):
        plan_greedy(
            NodeData(SCENARIO.start_node().state, P),
            model(),
            SCENARIO.bounds,
            CONFIG,
            np.random.default_rng(0),
        )
    with pytest.raises(
        ConfigError, match=r"greedy.candidates = 0 is out of range: allowed \[1, 10000\]"
    ):
        GreedyConfig(candidates=0)
    with pytest.raises(
        ConfigError,
        match=r"greedy.duration = -1.0 is out of range: allowed \[0.001, 1e\+06\] \(.*\[s\]",
    ):
        GreedyConfig(duration=-1)
