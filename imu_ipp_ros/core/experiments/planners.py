"""The closed-loop informative planners of the studies: greedy and belief RRT* on the filter's belief.

Each call plans from the executed kinematic state and the ESKF's current covariance ``P_k^+`` (paper
§Covariance Propagation: "the posterior covariance is initially obtained by the chosen estimation
framework") with :func:`~imu_ipp_ros.core.planning.greedy.plan_greedy` (a ``greedy.duration`` long
horizon) or :func:`~imu_ipp_ros.core.planning.rrt_star.plan_rrt_star` (a 3000-node tree without a
goal; the extracted branch is flown, then the planner runs again: receding horizon). Edges are
GP-connected and forecast by :class:`~imu_ipp_ros.core.forecast.Forecaster` with the run's range
sensor, the filter's noise model and the same update schedule as the filter.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ExperimentError
from ..forecast import Forecaster
from ..planning.belief import BeliefEdgeModel, NodeData
from ..planning.greedy import plan_greedy
from ..planning.rrt_star import plan_rrt_star
from ..planning.sampling import PoseBounds
from ..trajectory import KinematicState, Trajectory
from .config import ExperimentConfig
from .streams import run_generator

if TYPE_CHECKING:
    from .simulate import MethodSpec, Planner, RunSimulator

__all__ = ["information_planner"]


def information_planner(
    config: ExperimentConfig, spec: MethodSpec, seed: int, run_index: int
) -> Planner:
    """The greedy or RRT* planner of ``spec``, scoring edges with ``spec.cost_mode``."""
    from .simulate import filter_noise, make_connector, range_sensor

    if spec.cost_mode is None:
        raise ExperimentError(f"an informative planner needs a cost mode, got {spec}")
    cost = dataclasses.replace(config.cost, mode=spec.cost_mode)
    model = BeliefEdgeModel(
        make_connector(spec.connector, config),
        Forecaster(filter_noise(config), [range_sensor(config)]),
        cost,
        extrinsics=(np.asarray(config.sensors.lever_arm_m), np.eye(3)),
        update_every=config.sensors.range_every,
    )
    bounds = PoseBounds(
        np.asarray(config.planning.bounds_min),
        np.asarray(config.planning.bounds_max),
        max_angle=config.planning.max_angle_rad,
    )
    rng = run_generator(seed, run_index, "planner")

    def plan(start: KinematicState, sim: RunSimulator) -> Trajectory:
        node = NodeData(start, sim.filter.P)
        if spec.planner == "rrt_star":
            result = plan_rrt_star(node, model, bounds, config.rrt_star, rng)
        else:
            result = plan_greedy(node, model, bounds, config.greedy, rng)
        return result.trajectory

    return plan
