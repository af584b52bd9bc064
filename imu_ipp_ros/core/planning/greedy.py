"""Greedy informative planner (the paper's baseline, §Results "adaptive trace method").

At each step ``K`` candidate next poses (paper: K = 5) are drawn in the reachable neighbourhood of
the current pose: a pose from the sampler (the bounds, or the arm's roadmap) is steered toward from
the current pose by at most ``max_step`` in the weighted 6-D metric of :mod:`.sampling`. Every
candidate is connected from the current full kinematic state and forecast in one batched
:meth:`EdgeModel.edges` call; the cheapest (eq. planning_cost) is executed, and the loop repeats until
the executed trajectory lasts ``duration`` seconds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..config import check_fields, param_field
from ..errors import PlanningError
from .belief import Edge, EdgeModel, NodeData
from .result import PlanResult, PlanStats, assemble_plan, check_start
from .sampling import PoseBounds, PoseSampler, mixture_sampler, steer


@dataclass(frozen=True)
class GreedyConfig:
    """Parameters of the greedy planner (each field's description and range: its ``param_field``)."""

    candidates: int = param_field(5, "K, candidate poses per step (paper: 5)", low=1, high=10_000)
    duration: float = param_field(
        600.0,
        "Stop once the plan lasts this long [s] (paper: 600 s = 12000 steps at 20 Hz)",
        low=1e-3,
        high=1e6,
    )
    max_step: float = param_field(
        0.15,
        "Largest weighted 6-D distance of a candidate from the current pose [m]",
        low=1e-6,
        high=100.0,
    )
    orientation_weight: float = param_field(
        0.3, "Metres one radian counts for in that distance [m/rad]", low=0.0, high=100.0
    )
    roadmap_probability: float = param_field(
        0.0, "Probability of drawing a candidate from the roadmap sampler [-]", low=0.0, high=1.0
    )
    max_failed_steps: int = param_field(
        20,
        "Consecutive steps whose candidates are all rejected before the planner gives up",
        low=1,
        high=1_000_000,
    )

    def __post_init__(self) -> None:
        check_fields(self, "greedy")


def plan_greedy(
    start: NodeData,
    model: EdgeModel,
    bounds: PoseBounds,
    config: GreedyConfig,
    rng: np.random.Generator,
    roadmap: PoseSampler | None = None,
) -> PlanResult:
    """Plan greedily from ``start`` for ``config.duration`` seconds.

    Raises:
        PlanningError: bad start (covariance NaN / not PD, pose outside the bounds), or every
            candidate of ``max_failed_steps`` consecutive steps was rejected (counted by reason).
    """
    t0 = time.perf_counter()
    start = check_start(start, bounds)
    sampler = mixture_sampler(bounds.sample, roadmap, config.roadmap_probability)
    stats = PlanStats()
    K = int(config.candidates)
    current = start
    chain: list[Edge] = []
    total_cost = 0.0
    failed = 0
    while current.state.t - start.state.t < config.duration:
        goals_p, goals_R = sampler(rng, K)
        stats.samples += K
        cand_p, cand_R = steer(
            current.state.p,
            current.state.R,
            goals_p,
            goals_R,
            config.max_step,
            config.orientation_weight,
        )
        results = model.edges([current] * K, cand_p, cand_R)
        stats.edges_evaluated += K
        best: Edge | None = None
        for res in results:
            if isinstance(res, str):
                stats.rejections[res] += 1
            elif best is None or res.cost < best.cost:
                best = res
        if best is None:
            failed += 1
            if failed >= config.max_failed_steps:
                raise PlanningError(
                    f"greedy planner stuck at t = {current.state.t:.3f} s: all {K} candidates "
                    f"of {failed} consecutive steps were rejected; " + stats.rejection_summary()
                )
            continue
        failed = 0
        chain.append(best)
        total_cost += best.cost
        current = best.end
    stats.nodes = len(chain) + 1
    stats.filter_steps = model.filter_steps
    stats.seconds = time.perf_counter() - t0
    return assemble_plan(start, chain, total_cost, stats)
