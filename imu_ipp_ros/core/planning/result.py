"""What a planner returns (:class:`PlanResult`: waypoints, trajectory, traces, tree, counters) and
the two steps every planner shares: validating the start (:func:`check_start`) and concatenating the
chosen chain of edges into a result (:func:`assemble_plan`)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..checks import Array
from ..errors import PlanningError
from ..trajectories.trajectory import Trajectory
from .belief import Edge, NodeData, check_belief_covariance, initial_traces
from .sampling import PoseBounds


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

    def rejection_summary(self) -> str:
        """``"r of e edges evaluated were rejected (reason: count, ...)"``, for error messages."""
        total = sum(self.rejections.values())
        reasons = ", ".join(f"{k}: {v}" for k, v in self.rejections.most_common())
        return (
            f"{total} of {self.edges_evaluated} edges evaluated were rejected ({reasons or 'none'})"
        )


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
