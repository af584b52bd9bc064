"""The default scenario as a small belief-planning problem, and a random-motion baseline."""

from __future__ import annotations

import dataclasses

import numpy as np

from imu_ipp_ros.core.planning.belief import BeliefEdgeModel, Edge, NodeData
from imu_ipp_ros.core.planning.sampling import PoseBounds, steer
from imu_ipp_ros.core.planning.scenario import Scenario, build_edge_model, load_scenario
from imu_ipp_ros.core.planning.settings import PlannerSettings, load_planner_settings
from imu_ipp_ros.core.planning.validity import EdgeValidator

SCENARIO: Scenario = load_scenario()
SETTINGS: PlannerSettings = load_planner_settings()


def model(validator: EdgeValidator | None = None, **cost_changes: object) -> BeliefEdgeModel:
    """A fresh edge model (GP connect + forecast + cost) on the default scenario."""
    settings = SETTINGS
    if cost_changes:
        settings = dataclasses.replace(
            SETTINGS, cost=dataclasses.replace(SETTINGS.cost, **cost_changes)
        )
    return build_edge_model(SCENARIO, settings, validator)


def random_motion(
    edge_model: BeliefEdgeModel,
    start: NodeData,
    bounds: PoseBounds,
    duration: float,
    rng: np.random.Generator,
    max_step: float,
    orientation_weight: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Bias trace over time along random reachable poses (each steered toward a random sample).

    Returns:
        (times (N,), bias traces (N,)) from the start until at least ``duration`` seconds.
    """
    node = start
    times = [start.state.t]
    traces = [float(np.trace(start.P[9:15, 9:15]))]  # type: ignore[index]
    while node.state.t - start.state.t < duration:
        p, R = bounds.sample(rng, 1)
        goal_p, goal_R = steer(node.state.p, node.state.R, p[0], R[0], max_step, orientation_weight)
        (edge,) = edge_model.edges([node], goal_p[None], goal_R[None])
        assert isinstance(edge, Edge)
        times.extend(edge.trajectory.t[1:])
        traces.extend(edge.bias_trace)  # type: ignore[arg-type]
        node = edge.end
    return np.array(times), np.array(traces)


def assert_beats_random_motion(
    bias_trace_end: float, duration: float, max_step: float, orientation_weight: float
) -> None:
    """The plan's final bias trace is below that of three random reachable motions (same
    steering distance, same connector) at the same time after the start."""
    for seed in range(3):
        t, trace = random_motion(
            model(),
            SCENARIO.start_node(),
            SCENARIO.bounds,
            duration,
            np.random.default_rng(100 + seed),
            max_step,
            orientation_weight,
        )
        assert bias_trace_end < np.interp(duration, t, trace)
