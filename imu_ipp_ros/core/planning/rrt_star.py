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
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..checks import Array
from ..config import check_fields, param_field
from ..errors import ConfigError, PlanningError
from ..trajectories.trajectory import KinematicState, Trajectory
from .belief import Edge, EdgeModel, NodeData, check_belief_covariance, initial_traces
from .sampling import PoseBounds, PoseSampler, mixture_sampler, pose_distance, steer
from .validity import EdgeVerdict

K_RRT_6D = 1.1 * 2.0**7 * np.e * (1.0 + 1.0 / 6.0)
"""OMPL's ``k_rrt = 1.1·2^(d+1)·e·(1 + 1/d)`` for d = 6 (≈ 446): ``k = k_rrt·log n`` is the
theoretical near-set size of RRT* (Karaman & Frazzoli 2011), larger than any tree we grow."""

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
        8,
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


@dataclass
class PlanStats:
    """Counters of one planning run."""

    samples: int = 0
    nodes: int = 1
    edges_evaluated: int = 0
    rewires: int = 0
    rewires_rejected: int = 0
    repropagated_edges: int = 0
    filter_steps: int = 0
    seconds: float = 0.0
    rejections: Counter[str] = field(default_factory=Counter)


@dataclass(frozen=True)
class TreeSnapshot:
    """The tree after planning, for visualization and checks.

    Attributes:
        p: node positions, (n, 3) [m]; R: node orientations ``R_WI``, (n, 3, 3).
        parent: parent index per node, (n,), −1 for the start.
        cost: ``Cost(x)`` per node, (n,); insert_cost: the cost when the node was added, (n,).
        t: time at each node [s], (n,).
        P: covariance per node, (n, 21, 21), or ``None`` for a belief-free model.
        edges: the edge into each node (``None`` for the start).
    """

    p: Array
    R: Array
    parent: NDArray[np.int_]
    cost: Array
    insert_cost: Array
    t: Array
    P: Array | None
    edges: tuple[Edge | None, ...]

    def branch(self, i: int) -> list[int]:
        """Node indices from the start to node ``i``."""
        out = [int(i)]
        while self.parent[out[-1]] >= 0:
            out.append(int(self.parent[out[-1]]))
        return out[::-1]


@dataclass(frozen=True)
class PlanResult:
    """A plan: waypoints, the concatenated trajectory, forecast traces along it, the tree.

    Attributes:
        waypoint_positions: positions of the plan's nodes incl. the start, (M, 3) [m].
        waypoint_rotations: their orientations ``R_WI``, (M, 3, 3).
        trajectory: the concatenated trajectory through the waypoints.
        bias_trace: ``tr(P_b)`` at each trajectory sample, (N,), or ``None`` (belief-free model).
        position_trace: ``tr(P_r)`` at each trajectory sample, (N,) [m^2], or ``None``.
        cost: the plan's cost (sum of its edge costs).
        P_end: covariance at the plan's end, (21, 21), or ``None``.
        end: node data at the plan's end (where the next plan starts).
        tree: the tree (RRT*) or ``None`` (greedy).
        nodes: tree indices of the waypoints (RRT*) or ``None``.
        stats: counters.
    """

    waypoint_positions: Array
    waypoint_rotations: Array
    trajectory: Trajectory
    bias_trace: Array | None
    position_trace: Array | None
    cost: float
    P_end: Array | None
    end: NodeData
    tree: TreeSnapshot | None
    nodes: tuple[int, ...] | None
    stats: PlanStats


def assemble_plan(
    start: NodeData,
    edges: list[Edge],
    cost: float,
    stats: PlanStats,
    tree: TreeSnapshot | None = None,
    nodes: tuple[int, ...] | None = None,
) -> PlanResult:
    """Concatenate a chain of edges from ``start`` into a :class:`PlanResult`."""
    if not edges:
        raise PlanningError("a plan needs at least one edge")
    traj = Trajectory.concatenate([e.trajectory for e in edges])
    bias = pos = None
    if start.P is not None and all(e.bias_trace is not None for e in edges):
        b0, r0 = initial_traces(start.P)
        bias = np.concatenate([[b0], *[e.bias_trace for e in edges]])
        pos = np.concatenate([[r0], *[e.position_trace for e in edges]])
    states = [start.state, *[e.end.state for e in edges]]
    return PlanResult(
        waypoint_positions=np.array([s.p for s in states]),
        waypoint_rotations=np.array([s.R for s in states]),
        trajectory=traj,
        bias_trace=bias,
        position_trace=pos,
        cost=float(cost),
        P_end=edges[-1].end.P,
        end=edges[-1].end,
        tree=tree,
        nodes=nodes,
        stats=stats,
    )


def check_start(start: NodeData, bounds: PoseBounds) -> NodeData:
    """Validate the start node before any work: covariance SPD and finite, pose inside the bounds."""
    if not bounds.contains(start.state.p[None], start.state.R[None])[0]:
        raise PlanningError(
            f"start pose p = {np.round(start.state.p, 4).tolist()} m lies outside the bounds "
            f"[{bounds.lower.tolist()}, {bounds.upper.tolist()}] m / {bounds.max_angle:.3g} rad"
        )
    if start.P is None:
        return start
    return NodeData(start.state, check_belief_covariance(start.P), start.q)


class _Tree:
    """Preallocated node arrays plus per-node Python objects (data, edge, children)."""

    def __init__(self, capacity: int, start: NodeData) -> None:
        self.p = np.empty((capacity, 3))
        self.R = np.empty((capacity, 3, 3))
        self.cost = np.empty(capacity)
        self.insert_cost = np.empty(capacity)
        self.parent = np.full(capacity, -1, dtype=int)
        self.p[0], self.R[0] = start.state.p, start.state.R
        self.cost[0] = self.insert_cost[0] = 0.0
        self.data: list[NodeData] = [start]
        self.edges: list[Edge | None] = [None]
        self.children: list[list[int]] = [[]]
        self.n = 1

    def add(self, parent: int, edge: Edge, cost: float) -> int:
        i = self.n
        self.p[i], self.R[i] = edge.end.state.p, edge.end.state.R
        self.cost[i] = self.insert_cost[i] = cost
        self.parent[i] = parent
        self.data.append(edge.end)
        self.edges.append(edge)
        self.children.append([])
        self.children[parent].append(i)
        self.n += 1
        return i

    def ancestors(self, i: int) -> set[int]:
        out = set()
        while i >= 0:
            out.add(i)
            i = int(self.parent[i])
        return out

    def snapshot(self) -> TreeSnapshot:
        n = self.n
        Ps = [d.P for d in self.data]
        P = None if any(x is None for x in Ps) else np.stack(Ps)  # type: ignore[arg-type]
        return TreeSnapshot(
            p=self.p[:n].copy(),
            R=self.R[:n].copy(),
            parent=self.parent[:n].copy(),
            cost=self.cost[:n].copy(),
            insert_cost=self.insert_cost[:n].copy(),
            t=np.array([d.state.t for d in self.data]),
            P=P,
            edges=tuple(self.edges),
        )


class _Job(NamedTuple):
    """The rewire offers of one new node: ``new`` as the parent of each of ``targets``, evaluated
    from ``data`` (the new node's belief when the offers were made)."""

    new: int
    targets: list[int]
    data: NodeData


def _same_motion(a: KinematicState, b: KinematicState, tol: float = 1e-9) -> bool:
    """Whether two states are equal up to their time (so a trajectory from one can be re-timed)."""
    return all(
        float(np.max(np.abs(getattr(a, name) - getattr(b, name)))) <= tol
        for name in ("p", "v", "a", "R", "omega")
    )


def _same_q(a: Array | None, b: Array | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return bool(np.allclose(a, b, atol=1e-12, rtol=0))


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

    # -- helpers ---------------------------------------------------------------------------
    def _evaluate(
        self,
        starts: list[NodeData],
        goal_p: Array,
        goal_R: Array,
        trajectories: list[Trajectory | None] | None = None,
        verdicts: list[EdgeVerdict | None] | None = None,
    ) -> list[Edge | str]:
        out = self.model.edges(starts, goal_p, goal_R, trajectories, verdicts)
        self.stats.edges_evaluated += len(starts)
        return out

    def _evaluate_offers_and(
        self,
        tree: _Tree,
        offers: list[_Job],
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

    def _near(self, tree: _Tree, dist: Array) -> NDArray[np.int_]:
        """Indices of the near set (sorted by distance; the nearest is always included)."""
        n = tree.n
        k = min(self.config.k, n)
        idx = np.argpartition(dist, k - 1)[:k] if k < n else np.arange(n)
        idx = idx[np.argsort(dist[idx], kind="stable")]
        if self.config.near == "radius":
            radius = self.config.radius_gamma * (np.log(n + 1) / (n + 1)) ** (1.0 / 6.0)
            keep = dist[idx] <= radius
            keep[0] = True
            idx = idx[keep]
        return idx

    # -- rewiring --------------------------------------------------------------------------
    def _apply_rewires(self, tree: _Tree, offers: list[tuple[int, int, Edge]]) -> None:
        """Re-parent each ``target`` under ``new`` unless a node of its subtree would get worse.

        The offers are independent (disjoint subtrees, no offering node inside another's
        subtree), so their subtrees are re-propagated together, one batched call per depth level;
        each is accepted or refused on its own recomputed costs (see the module docstring).
        """
        tol = 1e-12
        group: dict[int, int] = {}
        cost: dict[int, float] = {}
        data: dict[int, NodeData] = {}
        edges: dict[int, Edge] = {}
        failed: set[int] = set()
        for g, (new, target, edge) in enumerate(offers):
            group[target] = g
            cost[target] = float(tree.cost[new] + edge.cost)
            data[target], edges[target] = edge.end, edge
        frontier = [target for _, target, _ in offers]
        while frontier:
            kids = [c for f in frontier if group[f] not in failed for c in tree.children[f]]
            if not kids:
                break
            starts: list[NodeData] = []
            trajs: list[Trajectory | None] = []
            known: list[EdgeVerdict | None] = []
            for c in kids:
                parent = int(tree.parent[c])
                group[c] = group[parent]
                old_start, new_start = tree.data[parent], data[parent]
                old_edge = tree.edges[c]
                assert old_edge is not None
                if _same_motion(old_start.state, new_start.state):
                    # Time-invariant connect: the same edge, re-timed; its verdict still holds
                    # when the arm starts it from the same configuration.
                    trajs.append(old_edge.trajectory.shifted(new_start.state.t - old_start.state.t))
                    same = _same_q(old_start.q, new_start.q)
                    known.append(EdgeVerdict(None, old_edge.q_end) if same else None)
                else:
                    trajs.append(None)
                    known.append(None)
                starts.append(new_start)
            results = self._evaluate(starts, tree.p[kids], tree.R[kids], trajs, known)
            self.stats.repropagated_edges += len(kids)
            for c, res in zip(kids, results, strict=True):
                if group[c] in failed:
                    continue
                if isinstance(res, str):
                    self.stats.rejections[f"rewire_breaks_{res}"] += 1
                    failed.add(group[c])
                    continue
                cost[c] = cost[int(tree.parent[c])] + res.cost
                if cost[c] > tree.cost[c] + tol * (1.0 + abs(tree.cost[c])):
                    self.stats.rejections["rewire_worsens_descendant"] += 1
                    failed.add(group[c])
                    continue
                data[c], edges[c] = res.end, res
            frontier = kids
        for g, (new, target, _) in enumerate(offers):
            if g in failed:
                self.stats.rewires_rejected += 1
                continue
            self.stats.rewires += 1
            tree.children[int(tree.parent[target])].remove(target)
            tree.children[new].append(target)
            tree.parent[target] = new
        for i, c_i in cost.items():
            if group[i] not in failed:
                tree.cost[i] = c_i
                tree.data[i] = data[i]
                tree.edges[i] = edges[i]

    def _rewire_jobs(self, tree: _Tree, added: list[tuple[int, NDArray[np.int_]]]) -> list[_Job]:
        """The rewire offers of the nodes just added: each to its near nodes except its ancestors."""
        jobs = []
        for new, near in added:
            banned = tree.ancestors(new)
            targets = [int(i) for i in near if int(i) not in banned]
            if targets:
                jobs.append(_Job(new, targets, tree.data[new]))
        return jobs

    def _rewire(self, tree: _Tree, jobs: list[_Job], results: list[Edge | str]) -> None:
        """Apply the evaluated offers ``results`` of ``jobs`` (in job order, one per target).

        Offers that improve their target are applied in rounds of independent offers (largest
        gain first). An offer is dropped once its offering node's belief is no longer the one it
        was evaluated with (an earlier rewire re-propagated it), when the target has become an
        ancestor of the offering node (a cycle), or when it no longer improves the target.
        """
        pending: list[tuple[float, int, int, Edge, NodeData]] = []
        offset = 0
        for new, targets, data in jobs:
            chunk = results[offset : offset + len(targets)]
            offset += len(targets)
            for i, res in zip(targets, chunk, strict=True):
                if isinstance(res, str):
                    self.stats.rejections[res] += 1
                elif tree.cost[new] + res.cost < tree.cost[i]:
                    pending.append((tree.cost[new] + res.cost - tree.cost[i], i, new, res, data))
        pending.sort(key=lambda o: (o[0], o[1], o[2]))
        while pending:
            chosen: list[tuple[int, int, Edge]] = []
            # Offers conflict when a target lies in another's subtree, or an offering node in a
            # target's subtree: checked on ancestor chains (O(depth), not O(subtree)).
            chosen_targets: set[int] = set()
            chosen_lineage: set[int] = set()
            later = []
            for offer in pending:
                _gain, target, new, res, data = offer
                if tree.data[new] is not data:
                    self.stats.rejections["rewire_stale"] += 1
                    continue
                lineage_new = tree.ancestors(new)
                if target in lineage_new:
                    self.stats.rejections["rewire_cycle"] += 1
                    continue
                if not tree.cost[new] + res.cost < tree.cost[target]:
                    continue
                lineage = tree.ancestors(target) | lineage_new
                if target in chosen_lineage or not chosen_targets.isdisjoint(lineage):
                    later.append(offer)
                    continue
                chosen.append((new, target, res))
                chosen_targets.add(target)
                chosen_lineage |= lineage
            if chosen:
                self._apply_rewires(tree, chosen)
            pending = later

    # -- main loop -------------------------------------------------------------------------
    def _candidates(
        self, tree: _Tree, ps: Array, Rs: Array
    ) -> list[tuple[Array, Array, NDArray[np.int_]]]:
        """Steered sample poses and their near sets (against the tree as it is now)."""
        cfg = self.config
        n = tree.n
        jobs = []
        for ps_j, Rs_j in zip(ps, Rs, strict=True):
            dist = pose_distance(ps_j, Rs_j, tree.p[:n], tree.R[:n], cfg.orientation_weight)
            nearest = int(np.argmin(dist))
            if dist[nearest] < cfg.min_step:
                self.stats.rejections["too_close"] += 1
                continue
            p_new, R_new = steer(
                tree.p[nearest], tree.R[nearest], ps_j, Rs_j, cfg.max_step, cfg.orientation_weight
            )
            dist = pose_distance(p_new, R_new, tree.p[:n], tree.R[:n], cfg.orientation_weight)
            jobs.append((p_new, R_new, self._near(tree, dist)))
        return jobs

    def plan(self, start: NodeData, rng: np.random.Generator) -> PlanResult:
        """Grow the tree from ``start`` up to the node budget and extract the plan.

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
        tree = _Tree(cfg.max_nodes, start)
        failed = 0
        max_samples = int(cfg.max_samples_factor * cfg.max_nodes)
        offers: list[_Job] = []  # rewires of the last batch, evaluated with the next batch
        while (
            tree.n < cfg.max_nodes
            and self.stats.samples < max_samples
            and (failed < cfg.max_failed_samples)
        ):
            m = min(cfg.batch, max(1, tree.n // 8), cfg.max_nodes - tree.n)
            ps, Rs = self.sampler(rng, m)
            self.stats.samples += m
            # Near sets depend on the node poses only, which rewiring does not move: they may be
            # taken before the last batch's rewires are applied, and both evaluated in one call.
            jobs = self._candidates(tree, ps, Rs)
            parents = [int(i) for _, _, near in jobs for i in near]
            used = [tree.data[i] for i in parents]
            goal_p = goal_R = None
            if jobs:
                goal_p = np.concatenate([np.broadcast_to(p, (nr.size, 3)) for p, _, nr in jobs])
                goal_R = np.concatenate([np.broadcast_to(R, (nr.size, 3, 3)) for _, R, nr in jobs])
            n_offers = sum(len(job.targets) for job in offers)
            results = self._evaluate_offers_and(tree, offers, used, goal_p, goal_R)
            if offers:
                self._rewire(tree, offers, results[:n_offers])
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
                offers = self._rewire_jobs(tree, added)
        if offers:
            self._rewire(tree, offers, self._evaluate_offers_and(tree, offers, [], None, None))
        if tree.n == 1:
            raise PlanningError(self._rejection_message(self.stats.samples))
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

    def _rejection_message(self, samples: int) -> str:
        total = sum(self.stats.rejections.values())
        reasons = ", ".join(f"{k}: {v}" for k, v in self.stats.rejections.most_common())
        return (
            f"no edge could be added to the tree after {samples} samples: {total} of "
            f"{self.stats.edges_evaluated} edges evaluated were rejected ({reasons or 'none'})"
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
) -> PlanResult:
    """Plan once with :class:`BeliefRRTStar` (see there)."""
    return BeliefRRTStar(model, bounds, config, roadmap).plan(start, rng)
