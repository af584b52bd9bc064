"""The samples of a batch of edges laid end to end, and per-edge reductions over them.

The validator checks all edges of a planner batch with one NumPy pass per stage: sample-wise
quantities are concatenated, (M, ...) for M samples in all, and reduced per edge here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["EdgeBatch"]


@dataclass(frozen=True)
class EdgeBatch:
    """Where each of E edges' samples lie among the M concatenated ones.

    Attributes:
        lengths: Samples per edge (E,).
        starts: Index of each edge's first sample (E,).
        edge: The edge of every sample (M,).
        local: Every sample's index within its edge (M,).
    """

    lengths: NDArray[np.int_]
    starts: NDArray[np.int_]
    edge: NDArray[np.int_]
    local: NDArray[np.int_]

    @staticmethod
    def of(lengths: NDArray[np.int_] | list[int]) -> EdgeBatch:
        """The layout of edges with these sample counts, in order."""
        n = np.asarray(lengths, dtype=int)
        starts = np.concatenate([[0], np.cumsum(n)[:-1]]).astype(int)
        edge = np.repeat(np.arange(len(n)), n)
        return EdgeBatch(n, starts, edge, np.arange(int(n.sum())) - starts[edge])

    @property
    def ends(self) -> NDArray[np.int_]:
        """One past each edge's last sample (E,)."""
        return self.starts + self.lengths

    def first(self, mask: NDArray[np.bool_]) -> NDArray[np.int_]:
        """Per edge, the local index of its first sample where ``mask`` (M,) holds, or its length
        when none does, (E,)."""
        hits = np.append(np.flatnonzero(mask), len(mask))  # a sentinel past every edge
        h = hits[np.searchsorted(hits, self.starts)]
        return np.where(h < self.ends, h - self.starts, self.lengths)

    def pad(self, x: NDArray[np.generic], fill: float) -> NDArray[np.generic]:
        """``x`` (M, ...) as (E, max length, ...), ``fill`` after each edge's end."""
        out = np.full((len(self.lengths), int(self.lengths.max(initial=0)), *x.shape[1:]), fill,
                      dtype=x.dtype)  # fmt: skip
        out[self.edge, self.local] = x
        return out
