"""The planners of the studies: greedy and belief RRT* on the filter's belief, and waypoints.

Greedy plans a ``greedy.duration`` long horizon from the executed kinematic state and the ESKF's
current covariance ``P_k^+`` (paper §Covariance Propagation: "the posterior covariance is initially
obtained by the chosen estimation framework"), the horizon is flown, and it replans: closed loop.

RRT* grows a 3000-node tree without a goal and flies the branch of most information gain per second
(:func:`~imu_ipp_ros.core.planning.rrt_star.plan_rrt_star`); the next tree grows from the branch's
end. With ``study.rrt_star_path: shared`` (the default) the chain of trees is grown once per study,
from the forecast covariance at the end of the prior exploration (identical for every run), and the
resulting path is flown in every run: the paper compares "the optimal RRT* path" with greedy, and
one 3000-node tree costs as much as a whole greedy run. ``per_run`` replans from each run's filter.

Edges are connected and forecast by the core's edge model and planner
(:mod:`imu_ipp_ros.core.planning.settings`) with the run's range sensor, the filter's noise model
and the same update schedule as the filter. The GP-vs-min-snap study connects a random waypoint
sequence instead (:func:`waypoint_planner`).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ..core import so3
from ..core.checks import Array
from ..core.errors import ExperimentError
from ..core.estimation.forecast import Forecaster
from ..core.planning.belief import BeliefEdgeModel, EdgeModel, NodeData
from ..core.planning.cost import CostConfig, Mode
from ..core.planning.settings import PlanFunction, make_edge_model, make_planner
from ..core.trajectories.peak_timing import peak_matched_duration
from ..core.trajectories.trajectory import KinematicState, Trajectory
from .config import ExperimentConfig, PlanningConfig
from .diagnostics import DecisionLog, DecisionRecorder
from .methods import (
    METHOD_SPECS,
    MethodSpec,
    Planner,
    filter_noise,
    initial_covariance,
    method_spec,
    planner_settings,
    pose_bounds,
    prior_trajectory,
    range_sensor,
    study_connector,
)
from .streams import run_generator

__all__ = [
    "compared_costs",
    "information_planner",
    "method_planner",
    "next_waypoint",
    "shared_rrt_star_path",
    "uses_shared_path",
    "waypoint_planner",
]


def _edge_model(
    config: ExperimentConfig, spec: MethodSpec, decision_log: DecisionLog | None = None
) -> tuple[BeliefEdgeModel, PlanFunction]:
    """The edge model and the planner of an informative method (built by the core); with a
    ``decision_log`` the planner sees the model through a :class:`.diagnostics.DecisionRecorder`."""
    settings = planner_settings(config, spec)
    model = make_edge_model(
        settings,
        # One thread: a study's parallelism is its runs (one per worker process); a forecast on
        # every core in each worker only oversubscribes them (the plan does not depend on it).
        Forecaster(filter_noise(config), [range_sensor(config)], threads=1),
        (np.asarray(config.sensors.lever_arm_m), np.eye(3)),
        connector=study_connector(spec.connector, config),
    )
    seen: EdgeModel = model if decision_log is None else DecisionRecorder(model, decision_log)
    return model, make_planner(settings, seen, pose_bounds(config))


def compared_costs(config: ExperimentConfig) -> dict[str, CostConfig] | None:
    """The costs a study's greedy methods differ in (by mode), or ``None`` when they share one.

    A study whose greedy methods score edges with different costs (adaptive vs position trace)
    records, at every greedy decision, which candidate each of those costs would choose.
    """
    modes: list[Mode] = []
    for method in config.study.methods:
        spec = METHOD_SPECS[method]
        if spec.planner == "greedy" and spec.cost_mode is not None and spec.cost_mode not in modes:
            modes.append(spec.cost_mode)
    if len(modes) < 2:
        return None
    return {mode: dataclasses.replace(config.cost, mode=mode) for mode in modes}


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
    model, plan = _edge_model(config, spec)
    prior = prior_trajectory(config.prior, config.connector.rate_hz)
    P0 = model.forecaster.forecast(
        initial_covariance(config),
        [prior],
        update_every=model.update_every,
        extrinsics=model.extrinsics,
    ).P[0]
    node = NodeData(prior.final_state, P0)
    rng = run_generator(seed, 0, "planner")
    parts: list[Trajectory] = []
    while node.state.t < config.study.duration_s - 1e-9:
        result = plan(node, rng)
        parts.append(result.trajectory)
        node = result.end
    return Trajectory.concatenate(parts)


def _flies_shared_path(config: ExperimentConfig, spec: MethodSpec) -> bool:
    return spec.planner == "rrt_star" and config.study.rrt_star_path == "shared"


def uses_shared_path(config: ExperimentConfig, method: str) -> bool:
    """Whether runs of ``method`` fly the study's shared RRT* path."""
    spec = METHOD_SPECS.get(method)
    return spec is not None and _flies_shared_path(config, spec)


def information_planner(
    config: ExperimentConfig,
    spec: MethodSpec,
    seed: int,
    run_index: int,
    shared_path: Trajectory | None = None,
    decision_log: DecisionLog | None = None,
) -> Planner:
    """The greedy or RRT* planner of ``spec``, scoring edges with ``spec.cost_mode``; a shared
    RRT* path already grown (by the study runner, once for all runs) is passed as ``shared_path``;
    a greedy planner records its decisions in ``decision_log`` when given."""
    if _flies_shared_path(config, spec):
        path = shared_path if shared_path is not None else shared_rrt_star_path(config, spec, seed)

        def fly_shared(start: KinematicState, P: Array) -> Trajectory:
            if abs(start.t - path.t_start) > 1e-6:
                raise ExperimentError(
                    f"the shared RRT* path starts at {path.t_start:.3f} s and covers the run; "
                    f"it cannot continue at {start.t:.3f} s"
                )
            return path

        return fly_shared

    _, plan_once = _edge_model(config, spec, decision_log if spec.planner == "greedy" else None)
    rng = run_generator(seed, run_index, "planner")

    def plan(start: KinematicState, P: Array) -> Trajectory:
        return plan_once(NodeData(start, P), rng).trajectory

    return plan


def next_waypoint(
    rng: np.random.Generator, p: Array, R: Array, cfg: PlanningConfig
) -> tuple[Array, Array]:
    """A pose within ``step_radius_m`` and ``rotation_step_rad`` of ``(p, R)``, inside the bounds."""
    direction = rng.standard_normal(3)
    direction /= np.linalg.norm(direction)
    step = direction * cfg.step_radius_m * rng.uniform(0.5, 1.0)
    goal_p = np.clip(p + step, cfg.bounds_min, cfg.bounds_max)
    goal_R = R @ so3.random_rotations(rng, 1, cfg.rotation_step_rad)[0]
    return goal_p, goal_R


def waypoint_planner(
    config: ExperimentConfig, spec: MethodSpec, seed: int, run_index: int
) -> Planner:
    """The GP-vs-min-snap study: connect a fixed random waypoint sequence (same for every method).

    Each segment is conditioned on the state the previous one was meant to end in (the waypoint,
    at rest), as the paper chains them ("matching the linear position, velocity, acceleration ...
    at the end of a trajectory segment with those at the start of a subsequent one"); for the
    exact GP and minimum snap that is where they end (to 1e-9), the block form misses it
    (:mod:`~imu_ipp_ros.core.trajectories.gp_block`). Durations follow
    ``planning.waypoint_timing``.
    """
    connector = study_connector(spec.connector, config)
    rng = run_generator(seed, run_index, "waypoints")
    pose: list[Array] = []
    peak_timing = config.planning.waypoint_timing == "peak_acceleration"

    def plan(start: KinematicState, P: Array) -> Trajectory:
        # Waypoints follow the previous waypoint, not the flown state, so they are identical for
        # every connector; the first leaves from the prior's end.
        p, R = (start.p, start.R) if not pose else (pose[0], pose[1])
        parts = []
        # A later stretch, like every later segment, is conditioned on the state the last one was
        # meant to end in (its waypoint, at rest), not on the flown end: for the exact GP and
        # minimum snap the two agree to 1e-9, but the block form's last sample carries its end
        # pulse, and an initial acceleration of Δv/dt above a_max is one no duration can meet.
        state = start if not pose else KinematicState.at_rest(p, R, start.t)
        for _ in range(config.planning.waypoint_segments):
            p, R = next_waypoint(rng, p, R, config.planning)
            duration = (
                peak_matched_duration(connector, state, p, R, config.connector.a_max)
                if peak_timing
                else None
            )
            seg = connector.connect(state, p, R, duration)
            parts.append(seg)
            state = KinematicState.at_rest(p, R, seg.t_end)
        pose[:] = [p, R]
        return Trajectory.concatenate(parts)

    return plan


def method_planner(
    config: ExperimentConfig,
    method: str,
    seed: int,
    run_index: int,
    shared_path: Trajectory | None = None,
    decision_log: DecisionLog | None = None,
) -> Planner:
    """The planner of ``method``; ``shared_path`` is the study's RRT* path when already grown
    (:func:`shared_rrt_star_path`, which grows it otherwise); a greedy method records its
    decisions in ``decision_log`` (:func:`compared_costs`).

    Raises:
        ExperimentError: for an unknown method name.
    """
    spec = method_spec(method)
    if spec.planner == "waypoints":
        return waypoint_planner(config, spec, seed, run_index)
    return information_planner(config, spec, seed, run_index, shared_path, decision_log)
