"""Re-propagation of rewired subtrees: every edge below a new parent is re-timed or re-connected,
re-forecast and re-scored, and a rewire is kept only if no node of its subtree gets worse.

An edge's trajectory starts from its parent's full kinematic state and its covariance from the
parent's covariance, so both depend on the whole branch. When a node is offered a cheaper parent,
its subtree is walked level by level (one batched :meth:`EdgeModel.edges` call per depth level for
all offers together): an edge whose start state is unchanged up to time is re-timed (and keeps its
validity verdict when the arm starts it from the same configuration), any other is re-connected.
The recomputed costs decide, never the stale ones.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..checks import Array
from ..trajectories.trajectory import KinematicState, Trajectory
from .belief import Edge, EdgeModel, NodeData
from .result import PlanStats
from .tree import Tree
from .validity import EdgeVerdict

_COST_TOL = 1e-12  # relative: a recomputed cost this close to the old one is not "worse"


def _same_motion(a: KinematicState, b: KinematicState, tol: float = 1e-9) -> bool:
    """Whether two states are equal up to their time (so a trajectory from one can be re-timed):
    every component within ``tol`` (a NaN never is)."""
    return _within(a.p, a.v, a.a, a.omega, a.R, b.p, b.v, b.a, b.omega, b.R, tol)


@njit(cache=True)
def _within(
    p: Array, v: Array, a: Array, w: Array, R: Array, p2: Array, v2: Array, a2: Array,
    w2: Array, R2: Array, tol: float,
) -> bool:  # fmt: skip
    """:func:`_same_motion` compiled: a tenth of the numpy reductions' cost (one per re-propagated
    edge)."""
    for x, y in ((p, p2), (v, v2), (a, a2), (w, w2)):
        for i in range(3):
            if not abs(x[i] - y[i]) <= tol:
                return False
    for i in range(3):
        for j in range(3):
            if not abs(R[i, j] - R2[i, j]) <= tol:
                return False
    return True


def _same_q(a: Array | None, b: Array | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return bool(np.allclose(a, b, atol=1e-12, rtol=0))


def repropagate_rewires(
    tree: Tree,
    offers: list[tuple[int, int, Edge]],
    model: EdgeModel,
    stats: PlanStats,
) -> None:
    """Re-parent each ``target`` under ``new`` unless a node of its subtree would get worse.

    Args:
        tree: the tree, changed in place for the accepted offers.
        offers: ``(new, target, edge)``: the evaluated edge from ``new`` to ``target``. The offers
            are independent (disjoint subtrees, no offering node inside another's subtree), so
            their subtrees are re-propagated together; each is accepted or refused on its own.
        model: evaluates the re-propagated edges.
        stats: counts rewires, refusals (by reason), re-propagated and evaluated edges.
    """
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
        results = model.edges(starts, tree.p[kids], tree.R[kids], trajs, known)
        stats.edges_evaluated += len(kids)
        stats.repropagated_edges += len(kids)
        for c, res in zip(kids, results, strict=True):
            if group[c] in failed:
                continue
            if isinstance(res, str):
                stats.rejections[f"rewire_breaks_{res}"] += 1
                failed.add(group[c])
                continue
            cost[c] = cost[int(tree.parent[c])] + res.cost
            if cost[c] > tree.cost[c] + _COST_TOL * (1.0 + abs(tree.cost[c])):
                stats.rejections["rewire_worsens_descendant"] += 1
                failed.add(group[c])
                continue
            data[c], edges[c] = res.end, res
        frontier = kids
    for g, (new, target, _) in enumerate(offers):
        if g in failed:
            stats.rewires_rejected += 1
            continue
        stats.rewires += 1
        tree.children[int(tree.parent[target])].remove(target)
        tree.children[new].append(target)
        tree.parent[target] = new
    for i, c_i in cost.items():
        if group[i] not in failed:
            tree.cost[i] = c_i
            tree.data[i] = data[i]
            tree.edges[i] = edges[i]
