"""Rewiring of the belief RRT*: the offers a new node makes to its near nodes, and which of the
evaluated offers are applied (:func:`.repropagate.repropagate_rewires` checks each one's subtree).

A new node offers itself as the parent of each near node that is not its ancestor. The offers of a
batch are evaluated together with the next batch's candidate edges; those that improve their target
are applied in rounds of independent offers, largest gain first. An offer is dropped once its
offering node's belief is no longer the one it was evaluated with (an earlier rewire re-propagated
it), when the target has become an ancestor of the offering node (a cycle), or when it no longer
improves the target.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .belief import Edge, EdgeModel, NodeData
from .repropagate import repropagate_rewires
from .result import PlanStats
from .tree import Tree


class RewireOffers(NamedTuple):
    """The rewire offers of one new node: ``new`` as the parent of each of ``targets``, evaluated
    from ``data`` (the new node's belief when the offers were made)."""

    new: int
    targets: list[int]
    data: NodeData


def rewire_offers(tree: Tree, added: list[tuple[int, NDArray[np.int_]]]) -> list[RewireOffers]:
    """The offers of the nodes just added (``(index, near set)``): each to its near nodes except
    its ancestors."""
    jobs = []
    for new, near in added:
        banned = tree.ancestors(new)
        targets = [int(i) for i in near if int(i) not in banned]
        if targets:
            jobs.append(RewireOffers(new, targets, tree.data[new]))
    return jobs


def apply_rewire_offers(
    tree: Tree,
    jobs: list[RewireOffers],
    results: list[Edge | str],
    model: EdgeModel,
    stats: PlanStats,
) -> None:
    """Apply the evaluated offers ``results`` of ``jobs`` (in job order, one per target).

    Args:
        tree: the tree, changed in place.
        jobs: the offers.
        results: their evaluated edges or rejection reasons, flattened in job order.
        model: evaluates the edges of the re-propagation.
        stats: counts rejections by reason and the rewires.
    """
    pending: list[tuple[float, int, int, Edge, NodeData]] = []
    offset = 0
    for new, targets, data in jobs:
        chunk = results[offset : offset + len(targets)]
        offset += len(targets)
        for i, res in zip(targets, chunk, strict=True):
            if isinstance(res, str):
                stats.rejections[res] += 1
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
                stats.rejections["rewire_stale"] += 1
                continue
            lineage_new = tree.ancestors(new)
            if target in lineage_new:
                stats.rejections["rewire_cycle"] += 1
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
            repropagate_rewires(tree, chosen, model, stats)
        pending = later
