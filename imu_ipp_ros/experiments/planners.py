"""The informative planners of the studies: greedy and belief RRT* on the filter's belief.

Greedy plans a ``greedy.duration`` long horizon from the executed kinematic state and the ESKF's
current covariance ``P_k^+`` (paper §Covariance Propagation: "the posterior covariance is initially
obtained by the chosen estimation framework"), the horizon is flown, and it replans: closed loop.

RRT* grows a 3000-node tree without a goal and flies the branch of most information gain per second
(:func:`~imu_ipp_ros.core.planning.rrt_star.plan_rrt_star`); the next tree grows from the branch's
end. With ``study.rrt_star_path: shared`` (the default) the chain of trees is grown once per study,
from the forecast covariance at the end of the prior exploration (identical for every run), and the
resulting path is flown in every run: the paper compares "the optimal RRT* path" with greedy, and
one 3000-node tree costs as much as a whole greedy run. ``per_run`` replans from each run's filter.

Edges are GP-connected and forecast by :class:`~imu_ipp_ros.core.estimation.forecast.Forecaster` with the
run's range sensor, the filter's noise model and the same update schedule as the filter.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import TYPE_CHECKING

import numpy as np

from ..core.errors import ExperimentError
from ..core.estimation.forecast import Forecaster
from ..core.planning.belief import BeliefEdgeModel, NodeData
from ..core.planning.greedy import plan_greedy
from ..core.planning.rrt_star import plan_rrt_star
from ..core.planning.sampling import PoseBounds
from ..core.trajectories.trajectory import KinematicState, Trajectory
from .config import ExperimentConfig
from .streams import run_generator

if TYPE_CHECKING:
    from .simulate import MethodSpec, Planner, RunSimulator

__all__ = ["information_planner", "shared_rrt_star_path", "uses_shared_path"]


def _edge_model(config: ExperimentConfig, spec: MethodSpec) -> BeliefEdgeModel:
    from .simulate import filter_noise, make_connector, range_sensor

    if spec.cost_mode is None:
        raise ExperimentError(f"an informative planner needs a cost mode, got {spec}")
    return BeliefEdgeModel(
        make_connector(spec.connector, config),
        Forecaster(filter_noise(config), [range_sensor(config)]),
        dataclasses.replace(config.cost, mode=spec.cost_mode),
        extrinsics=(np.asarray(config.sensors.lever_arm_m), np.eye(3)),
        update_every=config.sensors.range_every,
    )


def _bounds(config: ExperimentConfig) -> PoseBounds:
    return PoseBounds(
        np.asarray(config.planning.bounds_min),
        np.asarray(config.planning.bounds_max),
        max_angle=config.planning.max_angle_rad,
    )


@functools.lru_cache(maxsize=4)
def shared_rrt_star_path(config: ExperimentConfig, spec: MethodSpec, seed: int) -> Trajectory:
    """The RRT* path every run of a study flies (``study.rrt_star_path: shared``).

    Trees are grown one after another, each from the end of the last one's extracted branch with
    the forecast covariance there, until the path covers ``study.duration_s``. The first starts at
    the end of the prior exploration with the covariance forecast along it from the filter's initial
    covariance. Deterministic in ``(config, seed)`` (the planner stream of run 0). The study runner
    grows it once, as one task on its executor, and hands it to every run; a direct
    :func:`.simulate.simulate_run` grows it here (cached per process).
    """
    from .simulate import initial_covariance, prior_trajectory

    model = _edge_model(config, spec)
    prior = prior_trajectory(config.prior, config.connector.rate_hz)
    P0 = model.forecaster.forecast(
        initial_covariance(config),
        [prior],
        update_every=model.update_every,
        extrinsics=model.extrinsics,
    ).P[0]
    node = NodeData(prior.final_state, P0)
    bounds, rng = _bounds(config), run_generator(seed, 0, "planner")
    parts: list[Trajectory] = []
    while node.state.t < config.study.duration_s - 1e-9:
        result = plan_rrt_star(node, model, bounds, config.rrt_star, rng)
        parts.append(result.trajectory)
        node = result.end
    return Trajectory.concatenate(parts)


def _flies_shared_path(config: ExperimentConfig, spec: MethodSpec) -> bool:
    return spec.planner == "rrt_star" and config.study.rrt_star_path == "shared"


def uses_shared_path(config: ExperimentConfig, method: str) -> bool:
    """Whether runs of ``method`` fly the study's shared RRT* path."""
    from .simulate import METHOD_SPECS

    spec = METHOD_SPECS.get(method)
    return spec is not None and _flies_shared_path(config, spec)


def information_planner(
    config: ExperimentConfig,
    spec: MethodSpec,
    seed: int,
    run_index: int,
    shared_path: Trajectory | None = None,
) -> Planner:
    """The greedy or RRT* planner of ``spec``, scoring edges with ``spec.cost_mode``; a shared
    RRT* path already grown (by the study runner, once for all runs) is passed as ``shared_path``."""
    if _flies_shared_path(config, spec):
        path = shared_path if shared_path is not None else shared_rrt_star_path(config, spec, seed)

        def fly_shared(start: KinematicState, sim: RunSimulator) -> Trajectory:
            if abs(start.t - path.t_start) > 1e-6:
                raise ExperimentError(
                    f"the shared RRT* path starts at {path.t_start:.3f} s and covers the run; "
                    f"it cannot continue at {start.t:.3f} s"
                )
            return path

        return fly_shared

    model, bounds = _edge_model(config, spec), _bounds(config)
    rng = run_generator(seed, run_index, "planner")

    def plan(start: KinematicState, sim: RunSimulator) -> Trajectory:
        node = NodeData(start, sim.filter.P)
        if spec.planner == "rrt_star":
            result = plan_rrt_star(node, model, bounds, config.rrt_star, rng)
        else:
            result = plan_greedy(node, model, bounds, config.greedy, rng)
        return result.trajectory

    return plan
