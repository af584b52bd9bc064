"""The planner's edge validity hook: a verdict type and the validator protocol.

An edge validator decides whether a sampled SE(3) trajectory (one tree edge) is executable, e.g. by
the UR5 (``core.arm.validator``). The planner stores the arm configuration at the end of each accepted
edge on its node and passes it as ``q_start`` to the edges that leave that node.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from imu_ipp_ros.core.trajectories.trajectory import Trajectory

__all__ = ["EdgeValidator", "EdgeVerdict"]


@dataclass(frozen=True)
class EdgeVerdict:
    """The outcome of checking one edge.

    Attributes:
        reason: ``None`` when the edge is valid, else a short key saying why it was rejected
            (``"ik"``, ``"joint_limit"``, ``"collision"``, ``"jump"``, ``"velocity"``,
            ``"acceleration"``, ...).
        q_end: The arm configuration at the edge end, shape (n_joints,) [rad], or ``None`` when the
            edge is rejected or the validator has no configuration to report.
    """

    reason: str | None
    q_end: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        """Whether the edge was accepted."""
        return self.reason is None


class EdgeValidator(Protocol):
    """A callable that checks whether an SE(3) trajectory is executable from ``q_start``."""

    def __call__(self, traj: Trajectory, q_start: np.ndarray | None) -> EdgeVerdict:
        """Check ``traj`` starting from configuration ``q_start``.

        Args:
            traj: The edge's sampled IMU trajectory (poses ``p``, ``R`` in ``W``).
            q_start: The arm configuration at the edge start, shape (n_joints,) [rad], or ``None``
                when unknown (the validator then seeds from its own default).

        Returns:
            The verdict; ``q_end`` set when the edge is accepted.
        """
        ...
