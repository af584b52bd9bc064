"""A plain geometric planning problem for the generic RRT*: straight-line connect, path-length cost."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from imu_ipp_ros.core.planning.belief import Edge, NodeData
from imu_ipp_ros.core.planning.validity import EdgeVerdict
from imu_ipp_ros.core.trajectories.batch import stacked
from imu_ipp_ros.core.trajectories.trajectory import Trajectory

Array = NDArray[np.float64]


class StraightLineModel:
    """Edges are straight segments at unit speed; the cost is their Euclidean length [m]."""

    def __init__(self, reject: str | None = None) -> None:
        self.filter_steps = 0
        self.reject = reject
        self.calls = 0

    def edges(
        self,
        starts: Sequence[NodeData],
        goal_p: Array,
        goal_R: Array,
        trajectories: Sequence[Trajectory | None] | None = None,
        verdicts: Sequence[EdgeVerdict | None] | None = None,
    ) -> list[Edge | str]:
        B = len(starts)
        self.calls += 1
        if self.reject is not None:
            return [self.reject] * B
        p0 = np.array([node.state.p for node in starts])
        R0 = np.array([node.state.R for node in starts])
        t0 = np.array([node.state.t for node in starts])
        length = np.linalg.norm(goal_p - p0, axis=1)
        zeros = np.zeros((B, 2, 3))
        trajs = stacked(
            np.stack([t0, t0 + np.maximum(length, 1e-9)], axis=1),
            np.stack([p0, goal_p], axis=1),
            zeros,
            zeros,
            np.stack([R0, goal_R], axis=1),
            zeros,
        )
        return [Edge(traj, float(length[i])) for i, traj in enumerate(trajs)]
