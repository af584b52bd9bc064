"""The belief RRT*'s node storage: poses, costs, parents, children and each node's belief."""

from __future__ import annotations

import numpy as np

from .belief import Edge, NodeData
from .result import TreeSnapshot


class Tree:
    """Preallocated node arrays plus per-node Python objects (data, edge, children).

    Node 0 is the start. ``p``, ``R``, ``cost``, ``insert_cost`` and ``parent`` are valid for the
    first ``n`` rows; ``children`` mirrors ``parent`` so that a subtree can be walked downwards.

    Args:
        capacity: the node budget (rows preallocated).
        start: the start node.
    """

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
        """Append the end of ``edge`` as a child of ``parent`` with ``Cost = cost``; its index."""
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
        """Node ``i`` and every node on its branch up to the start."""
        parent = self.parent
        out = set()
        while i >= 0:
            out.add(i)
            i = parent.item(i)  # a Python int, without a numpy scalar per step
        return out

    def snapshot(self) -> TreeSnapshot:
        """A copy of the first ``n`` nodes, detached from further growth."""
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
