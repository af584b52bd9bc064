"""Belief RRT* without a goal (paper §Path Planning), with exact re-propagation after rewiring.

The tree grows over 6-D poses (position and orientation, :mod:`.sampling`) from the start node. A new
sample is steered toward its nearest node, its near set is the ``k`` nearest nodes (or those inside a
shrinking radius, capped at ``k``) in the weighted metric ``sqrt(|Δp|² + (w·angle)²)``, and it joins
the tree under the candidate parent of least ``Cost(parent) + c(Connect(parent, x))`` (eq. before
§Covariance Propagation). The candidate edges of a batch of samples and the rewire offers of the
batch before are evaluated in one :meth:`EdgeModel.edges` call (one batched connect, one batched
forecast): near sets depend only on node poses, which rewiring never moves, so this reorders the
work without changing the result (a candidate whose parent a rewire re-propagated is re-evaluated).

Rewiring. An edge's trajectory starts from its parent's full kinematic state and its covariance from
the parent's covariance, so both depend on the whole branch; the paper's additive cost ignores that.
Here, when ``x_new`` offers a near node ``x`` a cheaper edge, the whole subtree of ``x`` is
re-propagated, level by level (one batched call per depth level): trajectories whose start state is
unchanged up to time are re-timed, others re-connected, every edge is re-forecast and re-scored (and
re-validated when the arm configuration at its start changed). The rewire is accepted only if no
node of the subtree ends with a higher recomputed cost and every edge stays valid — the recomputed
costs decide, never the stale ones. This keeps one belief per node with the property RRBT (Bry & Roy
2011) enforces by belief dominance: a rewire never makes any node worse, and every stored covariance
equals a fresh forecast along the node's current branch.

This module holds the configuration and the main loop; the pieces live by job: :mod:`.tree` (node
storage), :mod:`.near` (steering and near sets), :mod:`.rewire` (offers and which are applied),
:mod:`.repropagate` (subtree re-propagation) and :mod:`.result` (what a plan returns).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..checks import Array
from ..config import check_fields, param_field
from ..errors import ConfigError, PlanningError
from ..trajectories.trajectory import Trajectory
from .belief import Edge, EdgeModel, NodeData
from .near import NearSets
from .result import PlanResult, PlanStats, TreeSnapshot, assemble_plan, check_start
from .rewire import RewireOffers, apply_rewire_offers, rewire_offers
from .sampling import PoseBounds, PoseSampler, mixture_sampler
from .tree import Tree
from .validity import EdgeVerdict

Extraction = Literal["info_rate", "lowest_cost_leaf"]


@dataclass(frozen=True)
class RRTStarConfig:
    """Parameters of the belief RRT* (each field's description and range: its ``param_field``)."""

    max_nodes: int = param_field(
        3000, "Node budget including the start (paper: 3000)", low=2, high=1_000_000
    )
    near: Literal["k_nearest", "radius"] = param_field(
        "k_nearest",
        "Near set: k_nearest, or radius (shrinking gamma (log n / n)^(1/6), capped at k)",
    )
    k: int = param_field(
        6,
        "Near-set cap (the theoretical k_rrt log n makes every node a neighbour)",
        low=1,
        high=10_000,
    )
    radius_gamma: float = param_field(
        1.0, "gamma of the shrinking radius [m, weighted metric]", low=1e-9, high=1e6
    )
    orientation_weight: float = param_field(
        0.3,
        "Metres one radian of orientation counts for in the metric [m/rad]",
        low=0.0,
        high=100.0,
    )
    max_step: float = param_field(
        0.15,
        "Steering distance: samples farther than this from their nearest node are pulled in to "
        "it [m, weighted metric]",
        low=1e-6,
        high=100.0,
    )
    min_step: float = param_field(
        1e-3,
        "Samples closer than this to their nearest node are dropped [m]; below max_step",
        low=0.0,
        high=100.0,
    )
    roadmap_probability: float = param_field(
        0.0, "Probability of drawing a sample from the roadmap sampler [-]", low=0.0, high=1.0
    )
    rewire: bool = param_field(True, "Rewire (false gives a belief RRT with best-parent choice)")
    extraction: Extraction = param_field(
        "info_rate",
        "info_rate: the branch maximizing information gain per unit time with duration <= budget "
        "(paper eq. ipp); or lowest_cost_leaf",
    )
    budget: float = param_field(
        30.0, "The duration budget B of eq. (ipp) [s]", low=1e-3, high=3600.0
    )
    min_duration: float = param_field(
        10.0,
        "info_rate only considers branches lasting at least this long [s] (or the longest within "
        "the budget when none does); below budget. The information rate is largest on the first "
        "segments (the bias trace falls fastest at first), so without it eq. (ipp) returns a "
        "one-edge plan",
        low=0.0,
        high=3600.0,
    )
    max_failed_samples: int = param_field(
        200,
        "Consecutive samples that add no node before planning stops (and, when the tree is still "
        "only the start, raises PlanningError)",
        low=1,
        high=1_000_000,
    )
    max_samples_factor: float = param_field(
        10.0, "At most factor x max_nodes samples are drawn [-]", low=1.0, high=1e6
    )
    batch: int = param_field(
        32,
        "Samples evaluated together (one batched forecast for all their candidate parents and the "
        "previous batch's rewire offers); their near sets come from the tree before the batch, so "
        "a sample cannot take another of its batch as parent. 1 is the sequential RRT*; the batch "
        "grows to this size as n / 8 once the tree has a few nodes",
        low=1,
        high=10_000,
    )

    def __post_init__(self) -> None:
        # Fewer than two nodes is no plan at all: a planning error, as for an empty tree.
        if isinstance(self.max_nodes, int) and self.max_nodes < 2:
            raise PlanningError(
                f"rrt_star.max_nodes must be an integer ≥ 2, got {self.max_nodes!r}"
            )
        check_fields(self, "rrt_star")
        if self.min_step >= self.max_step:
            raise ConfigError(
                f"rrt_star.min_step = {self.min_step!r} must be below rrt_star.max_step = "
                f"{self.max_step!r}"
            )
        if self.min_duration >= self.budget:
            raise ConfigError(
                f"rrt_star.min_duration = {self.min_duration!r} must be below rrt_star.budget = "
                f"{self.budget!r}"
            )


class BeliefRRTStar:
    """The belief RRT*; one instance plans once (:meth:`plan`).

    Args:
        model: scores edges (:class:`~.belief.BeliefEdgeModel`, or any :class:`EdgeModel`).
        bounds: sampled region.
        config: parameters.
        roadmap: optional pose sampler to bias samples toward (used with
            ``config.roadmap_probability``).
    """

    def __init__(
        self,
        model: EdgeModel,
        bounds: PoseBounds,
        config: RRTStarConfig,
        roadmap: PoseSampler | None = None,
    ) -> None:
        self.model = model
        self.bounds = bounds
        self.config = config
        self.sampler = mixture_sampler(bounds.sample, roadmap, config.roadmap_probability)
        self.stats = PlanStats()
        self.near_sets = NearSets(
            k=int(config.k),
            radius_gamma=config.radius_gamma if config.near == "radius" else None,
            orientation_weight=config.orientation_weight,
            max_step=config.max_step,
            min_step=config.min_step,
        )

    def _evaluate(
        self,
        starts: list[NodeData],
        goal_p: Array,
        goal_R: Array,
        trajectories: Sequence[Trajectory | None] | None = None,
        verdicts: Sequence[EdgeVerdict | None] | None = None,
    ) -> list[Edge | str]:
        """:meth:`EdgeModel.edges`, counted in ``stats.edges_evaluated``."""
        out = self.model.edges(starts, goal_p, goal_R, trajectories, verdicts)
        self.stats.edges_evaluated += len(starts)
        return out

    def _evaluate_offers_and(
        self,
        tree: Tree,
        offers: list[RewireOffers],
        starts: list[NodeData],
        goal_p: Array | None,
        goal_R: Array | None,
    ) -> list[Edge | str]:
        """One call for the rewire ``offers`` (first, one edge per target) and the edges from
        ``starts`` to ``(goal_p, goal_R)``."""
        targets = [t for job in offers for t in job.targets]
        all_starts = [job.data for job in offers for _ in job.targets] + starts
        if not all_starts:
            return []
        ps = [tree.p[targets]] + ([] if goal_p is None else [goal_p])
        Rs = [tree.R[targets]] + ([] if goal_R is None else [goal_R])
        return self._evaluate(all_starts, np.concatenate(ps), np.concatenate(Rs))

    def plan(
        self,
        start: NodeData,
        rng: np.random.Generator,
        progress: Callable[[int], None] | None = None,
    ) -> PlanResult:
        """Grow the tree from ``start`` up to the node budget and extract the plan.

        ``progress`` (optional) is called with the node count before every batch and once at the
        end (for a progress bar; it must not touch the planner).

        Samples are processed in batches of up to ``config.batch``: their near sets are taken in
        the tree as it is before the batch, all their candidate edges are evaluated in one call
        together with the previous batch's rewire offers, those rewires are applied, then the
        samples are inserted in order (their own offers wait for the next call).

        Raises:
            PlanningError: bad start (covariance NaN / not PD, pose outside the bounds), or no edge
                could be added (the message counts the rejections by reason).
        """
        t0 = time.perf_counter()
        cfg = self.config
        start = check_start(start, self.bounds)
        tree = Tree(cfg.max_nodes, start)
        failed = 0
        max_samples = int(cfg.max_samples_factor * cfg.max_nodes)
        offers: list[RewireOffers] = []  # rewires of the last batch, evaluated with the next batch
        while (
            tree.n < cfg.max_nodes
            and self.stats.samples < max_samples
            and (failed < cfg.max_failed_samples)
        ):
            if progress is not None:
                progress(tree.n)
            m = min(cfg.batch, max(1, tree.n // 8), cfg.max_nodes - tree.n)
            ps, Rs = self.sampler(rng, m)
            self.stats.samples += m
            # Near sets depend on the node poses only, which rewiring does not move: they may be
            # taken before the last batch's rewires are applied, and both evaluated in one call.
            jobs = self.near_sets.candidates(tree, ps, Rs, self.stats.rejections)
            parents = [int(i) for _, _, near in jobs for i in near]
            used = [tree.data[i] for i in parents]
            goal_p = goal_R = None
            if jobs:
                goal_p = np.concatenate([np.broadcast_to(p, (nr.size, 3)) for p, _, nr in jobs])
                goal_R = np.concatenate([np.broadcast_to(R, (nr.size, 3, 3)) for _, R, nr in jobs])
            n_offers = sum(len(job.targets) for job in offers)
            results = self._evaluate_offers_and(tree, offers, used, goal_p, goal_R)
            if offers:
                apply_rewire_offers(tree, offers, results[:n_offers], self.model, self.stats)
                offers = []
            if goal_p is None or goal_R is None:
                failed += m
                continue
            results = results[n_offers:]
            # A candidate parent re-propagated by those rewires has a new belief: re-evaluate.
            stale = [j for j, i in enumerate(parents) if tree.data[i] is not used[j]]
            if stale:
                fresh = self._evaluate(
                    [tree.data[parents[j]] for j in stale], goal_p[stale], goal_R[stale]
                )
                for j, res in zip(stale, fresh, strict=True):
                    results[j] = res
            added = []
            offset = 0
            for _p, _R, near in jobs:
                chunk = results[offset : offset + near.size]
                offset += near.size
                best, best_cost, best_edge = -1, np.inf, None
                for i, res in zip(near, chunk, strict=True):
                    if isinstance(res, str):
                        self.stats.rejections[res] += 1
                        continue
                    c = tree.cost[int(i)] + res.cost
                    if c < best_cost:
                        best, best_cost, best_edge = int(i), c, res
                if best_edge is None:
                    failed += 1
                    continue
                failed = 0
                added.append((tree.add(best, best_edge, best_cost), near))
            if cfg.rewire and added:
                offers = rewire_offers(tree, added)
        if offers:
            results = self._evaluate_offers_and(tree, offers, [], None, None)
            apply_rewire_offers(tree, offers, results, self.model, self.stats)
        if progress is not None:
            progress(tree.n)
        if tree.n == 1:
            raise PlanningError(
                f"no edge could be added to the tree after {self.stats.samples} samples: "
                + self.stats.rejection_summary()
            )
        self.stats.nodes = tree.n
        self.stats.filter_steps = self.model.filter_steps
        snap = tree.snapshot()
        end = self._extract(snap)
        branch = snap.branch(end)
        chain = [snap.edges[i] for i in branch[1:]]
        self.stats.seconds = time.perf_counter() - t0
        return assemble_plan(
            start,
            chain,  # type: ignore[arg-type]
            float(snap.cost[end]),
            self.stats,
            tree=snap,
            nodes=tuple(branch),
        )

    def _extract(self, snap: TreeSnapshot) -> int:
        """Index of the plan's end node (see :attr:`RRTStarConfig.extraction`)."""
        if self.config.extraction == "lowest_cost_leaf":
            leaves = np.setdiff1d(np.arange(1, snap.p.shape[0]), snap.parent)
            return int(leaves[np.argmin(snap.cost[leaves])])
        duration = snap.t - snap.t[0]
        within = (duration > 0) & (duration <= self.config.budget)
        if not within.any():
            raise PlanningError(
                f"no branch fits the budget of {self.config.budget} s "
                f"(the shortest lasts {float(duration[1:].min()):.3g} s)"
            )
        lo = min(self.config.min_duration, float(duration[within].max()))
        ok = within & (duration >= lo)
        rate = np.where(ok, -snap.cost / np.where(ok, duration, 1.0), -np.inf)
        return int(np.argmax(rate))


def plan_rrt_star(
    start: NodeData,
    model: EdgeModel,
    bounds: PoseBounds,
    config: RRTStarConfig,
    rng: np.random.Generator,
    roadmap: PoseSampler | None = None,
    progress: Callable[[int], None] | None = None,
) -> PlanResult:
    """Plan once with :class:`BeliefRRTStar` (see there; ``progress`` gets the node count)."""
    return BeliefRRTStar(model, bounds, config, roadmap).plan(start, rng, progress)
