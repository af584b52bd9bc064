"""Why the arm cannot execute an edge: the rejection reasons and the error that carries one."""

from __future__ import annotations

from ..errors import KinematicsError

__all__ = ["REASONS", "JointTrajectoryError"]

REASONS = ("ik", "joint_limit", "jump", "singularity", "velocity", "acceleration", "collision")
"""Every rejection key, in the order the checks run."""


class JointTrajectoryError(KinematicsError):
    """A sampled trajectory is not executable; ``reason`` is one of :data:`REASONS`.

    Attributes:
        reason: The failed check's key.
        index: The sample (or interval start) where it failed.
    """

    def __init__(self, reason: str, index: int, message: str) -> None:
        super().__init__(f"{reason} at sample {index}: {message}")
        self.reason = reason
        self.index = index
