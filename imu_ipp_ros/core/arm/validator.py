"""The planner's validity hook for the UR5: accept an SE(3) edge only if the arm can execute it.

:class:`ArmEdgeValidator` implements ``planning.validity.EdgeValidator``: it converts each sampled
edge with :func:`joint_trajectory.to_joint_trajectory` and counts the rejections by reason, so the
planner can report how many sampled trajectories it discarded and why (the paper's "in practice a
majority of trajectories were within the subspace").
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np

from imu_ipp_ros.core.planning.validity import EdgeVerdict
from imu_ipp_ros.core.trajectories.trajectory import Trajectory

from .config import JointTrajectoryConfig
from .joint_motion import JointMotion
from .joint_trajectory import to_joint_trajectories, to_joint_trajectory
from .rejection import REASONS, JointTrajectoryError
from .ur5 import UR5


class ArmEdgeValidator:
    """Checks edges against the UR5 and keeps a tally of the verdicts.

    Args:
        ur5: The arm.
        config: Joint trajectory checks (retiming is off for planning: the edge's timing is what
            the covariance forecast assumed). Defaults when ``None``.
    """

    def __init__(self, ur5: UR5, config: JointTrajectoryConfig | None = None) -> None:
        self.ur5 = ur5
        self.config = JointTrajectoryConfig() if config is None else config
        self.counts: Counter[str] = Counter()

    def __call__(self, traj: Trajectory, q_start: np.ndarray | None) -> EdgeVerdict:
        """Check one edge; ``q_end`` of an accepted edge is the configuration at its last sample."""
        try:
            joint = to_joint_trajectory(self.ur5, traj, q_start, self.config)
        except JointTrajectoryError as err:
            return self._verdict(err)
        return self._verdict(joint)

    def validate_many(
        self, trajs: Sequence[Trajectory], q_starts: Sequence[np.ndarray | None]
    ) -> list[EdgeVerdict]:
        """:meth:`__call__` of a batch of edges (one IK call for all their samples); same verdicts."""
        verdicts = []
        for out in to_joint_trajectories(self.ur5, trajs, q_starts, self.config):
            verdicts.append(self._verdict(out))
        return verdicts

    def _verdict(self, out: JointMotion | JointTrajectoryError) -> EdgeVerdict:
        if isinstance(out, JointTrajectoryError):
            self.counts[out.reason] += 1
            return EdgeVerdict(out.reason)
        self.counts["ok"] += 1
        q_end = out.q[-1].copy()
        q_end.setflags(write=False)
        return EdgeVerdict(None, q_end)

    @property
    def checked(self) -> int:
        """Edges checked since the last :meth:`reset`."""
        return sum(self.counts.values())

    @property
    def rejected(self) -> int:
        """Edges rejected since the last :meth:`reset`."""
        return self.checked - self.counts["ok"]

    def summary(self) -> dict[str, int]:
        """Counts per verdict: ``ok`` and every rejection reason (zeros included)."""
        return {key: self.counts[key] for key in ("ok", *REASONS)}

    def reset(self) -> None:
        """Forget the tally."""
        self.counts.clear()
