"""Steering and near sets of the belief RRT* in the weighted 6-D pose metric of :mod:`.sampling`.

A sample is steered toward its nearest node (at most ``max_step`` away, dropped when closer than
``min_step``); its near set is the ``k`` nearest nodes, or those inside the shrinking radius
``γ (log(n+1) / (n+1))^(1/6)`` capped at ``k``, sorted by distance (the nearest always included).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..checks import Array
from .sampling import pose_distance, steer
from .tree import Tree


@dataclass(frozen=True)
class NearSets:
    """How samples are steered and their candidate parents chosen.

    Attributes:
        k: near-set cap; ≥ 1.
        radius_gamma: ``γ`` of the shrinking radius [m, weighted metric], or ``None`` for the plain
            ``k`` nearest.
        orientation_weight: metres one radian counts for in the metric [m/rad].
        max_step: steering distance [m, weighted metric].
        min_step: samples closer than this to their nearest node are dropped [m].
    """

    k: int
    radius_gamma: float | None
    orientation_weight: float
    max_step: float
    min_step: float

    def near(self, tree: Tree, dist: Array) -> list[NDArray[np.int_]]:
        """Near sets of several samples given their distances ``dist`` (m, n) to every node:
        per sample, node indices nearest first (one partition and one sort for all of them)."""
        n = tree.n
        k = min(self.k, n)
        idx = (
            np.argpartition(dist, k - 1, axis=1)[:, :k]
            if k < n
            else np.tile(np.arange(n), (len(dist), 1))
        )
        order = np.argsort(np.take_along_axis(dist, idx, axis=1), axis=1, kind="stable")
        idx = np.take_along_axis(idx, order, axis=1)
        if self.radius_gamma is None:
            return list(idx)
        radius = self.radius_gamma * (np.log(n + 1) / (n + 1)) ** (1.0 / 6.0)
        keep = np.take_along_axis(dist, idx, axis=1) <= radius
        keep[:, 0] = True
        return [row[inside] for row, inside in zip(idx, keep, strict=True)]

    def candidates(
        self, tree: Tree, ps: Array, Rs: Array, rejections: Counter[str]
    ) -> list[tuple[Array, Array, NDArray[np.int_]]]:
        """Steered sample poses and their near sets (against the tree as it is now).

        Args:
            tree: the tree.
            ps: sample positions, (m, 3) [m].
            Rs: sample orientations ``R_WI``, (m, 3, 3).
            rejections: counts a dropped sample under ``"too_close"``.

        Returns:
            Per kept sample: the steered position (3,), orientation (3, 3) and near set.
        """
        n = tree.n
        w = self.orientation_weight
        # All samples of the batch at once: one distance matrix to steer, one for the near sets.
        dist = pose_distance(ps, Rs, tree.p[:n], tree.R[:n], w)
        nearest = np.argmin(dist, axis=1)
        keep = dist[np.arange(len(ps)), nearest] >= self.min_step
        if not keep.all():
            rejections["too_close"] += int(np.count_nonzero(~keep))
        if not keep.any():
            return []
        nearest = nearest[keep]
        p_new, R_new = steer(tree.p[nearest], tree.R[nearest], ps[keep], Rs[keep], self.max_step, w)
        dist = pose_distance(p_new, R_new, tree.p[:n], tree.R[:n], w)
        return list(zip(p_new, R_new, self.near(tree, dist), strict=True))
