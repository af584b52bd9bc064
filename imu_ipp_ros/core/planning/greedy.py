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

from ..errors import ConfigError, PlanningError
from .belief import Edge, EdgeModel, NodeData
from .result import PlanResult, PlanStats, assemble_plan, check_start
from .sampling import PoseBounds, PoseSampler, mixture_sampler, steer


@dataclass(frozen=True)
class GreedyConfig:
    """Parameters of the greedy planner.

    Attributes:
        candidates: ``K``, candidate poses per step (paper: 5); ≥ 1.
        duration: stop once the plan lasts this long [s] (paper: 600 s = 12000 steps at 20 Hz); > 0.
        max_step: largest weighted 6-D distance of a candidate from the current pose [m]; > 0.
        orientation_weight: metres one radian counts for in that distance [m/rad]; ≥ 0.
        roadmap_probability: probability of drawing a candidate from the roadmap sampler, [0, 1].
        max_failed_steps: consecutive steps whose candidates are all rejected before the planner
            gives up with :class:`PlanningError`; ≥ 1.
    """

    candidates: int = 5
    duration: float = 600.0
    max_step: float = 0.15
    orientation_weight: float = 0.3
    roadmap_probability: float = 0.0
    max_failed_steps: int = 20

    def __post_init__(self) -> None:
        checks: list[tuple[str, object, bool, str]] = [
            ("candidates", self.candidates, int(self.candidates) >= 1, "an integer ≥ 1"),
            ("duration", self.duration, self.duration > 0, "> 0 s"),
            ("max_step", self.max_step, self.max_step > 0, "> 0 m"),
            ("orientation_weight", self.orientation_weight, self.orientation_weight >= 0, "≥ 0"),
            (
                "roadmap_probability",
                self.roadmap_probability,
                0.0 <= self.roadmap_probability <= 1.0,
                "in [0, 1]",
            ),
            ("max_failed_steps", self.max_failed_steps, self.max_failed_steps >= 1, "≥ 1"),
        ]
        for name, value, ok, allowed in checks:
            if not ok:
                raise ConfigError(f"greedy.{name} must be {allowed}, got {value!r}")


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
