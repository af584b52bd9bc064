"""planner_node's view of the estimator's frame: aligning it, and carrying estimates into W.

``frame_alignment`` (the ``estimator_profile``'s default when ``auto``):

* ``identity``: the estimator publishes in the planning frame (``estimator_frame`` must equal
  ``world_frame``); estimates pass unchanged;
* ``static``: ``alignment.translation`` / ``alignment.rpy`` give the pose of ``estimator_frame``
  in ``world_frame``;
* ``joint_state``: estimated at start from the joint states, FK and the IMU mount while the arm is
  still (:mod:`imu_ipp_ros.core.estimation.alignment_estimate`), and estimated again when the
  estimator resets (a pose jump its velocity and covariance do not explain).

Until an alignment exists no estimate reaches the planner. Every odometry message is carried into
``world_frame`` with the alignment's uncertainty (:class:`~imu_ipp_ros.core.estimation.alignment.
FrameAlignment`), and so are a full covariance (profile ``imu_ipp``) and the landmarks.

No ROS calls: the planner node feeds the converted messages (:mod:`.msgs`) and the FK poses.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike

from ..core.checks import Array
from ..core.errors import AlignmentError, ConfigError
from ..core.estimation.alignment import FrameAlignment
from ..core.estimation.alignment_estimate import (
    AlignmentConfig,
    AlignmentWindow,
    EstimateJumpDetector,
)
from .msgs import OdometryEstimate

__all__ = ["ALIGNMENT_MODES", "PROFILE_FRAMES", "FrameAligner", "resolve_alignment"]

PROFILE_FRAMES = {
    "imu_ipp": ("base_link", "identity"),
    "rovio": ("world", "joint_state"),
    "openvins": ("global", "joint_state"),
}
"""``estimator_profile`` -> (its odometry frame, its alignment mode) when they are left at their
defaults (``estimator_frame: ""``, ``frame_alignment: auto``)."""

ALIGNMENT_MODES = ("auto", "identity", "static", "joint_state")


def resolve_alignment(
    profile: str, estimator_frame: str, frame_alignment: str, world_frame: str
) -> tuple[str, str]:
    """The estimator frame and alignment mode in force (profile defaults filled in).

    Raises:
        ConfigError: ``identity`` with an estimator frame other than ``world_frame``.
    """
    default_frame, default_mode = PROFILE_FRAMES[profile]
    frame = estimator_frame or default_frame
    mode = default_mode if frame_alignment == "auto" else frame_alignment
    if mode == "identity" and frame.lstrip("/") != world_frame.lstrip("/"):
        raise ConfigError(
            f"frame_alignment 'identity' needs estimator_frame = world_frame, got estimator_frame "
            f"'{frame}' and world_frame '{world_frame}': set frame_alignment to static (with "
            f"alignment.translation / alignment.rpy) or joint_state"
        )
    return frame, mode


class FrameAligner:
    """Aligns the estimator's frame and carries its estimates into the world frame.

    Args:
        mode: ``identity``, ``static`` or ``joint_state`` (resolved: :func:`resolve_alignment`).
        world_frame: The planning frame.
        config: The static transform and the joint-state estimate's settings.

    Attributes:
        alignment: The alignment in force, or ``None`` while waiting for one.
        refusal: Why the last joint-state alignment attempt was refused (``None`` if it was not).
        resets: Estimator resets noticed (each dropped the alignment).
    """

    def __init__(self, mode: str, world_frame: str, config: AlignmentConfig) -> None:
        self.mode, self.world_frame, self.config = mode, world_frame, config
        self.alignment: FrameAlignment | None = None
        if mode == "identity":
            self.alignment = FrameAlignment()
        elif mode == "static":
            self.alignment = FrameAlignment.static(config.translation, config.rpy)
        self.refusal: str | None = None
        self.resets = 0
        self._window = AlignmentWindow(config)
        self._jumps = EstimateJumpDetector()
        self._raw: OdometryEstimate | None = None

    def add_joints(self, t: float, q: ArrayLike, T_WI: ArrayLike) -> None:
        """A joint state and its FK IMU pose (used while a joint-state alignment is pending)."""
        if self.mode == "joint_state" and self.alignment is None:
            self._window.add_joints(t, q, T_WI)

    def add_odometry(self, odom: OdometryEstimate) -> tuple[OdometryEstimate | None, str | None]:
        """One estimate in the estimator's frame.

        Returns:
            ``(the estimate in world_frame, or None while not aligned; why the estimator was
            found reset, or None)``. A reset drops a joint-state alignment (estimated again from
            the next still window).
        """
        self._raw = odom
        reset = self._jumps.check(odom.t, odom.p, odom.R, odom.R @ odom.v, odom.omega, odom.P_pose)
        if reset is not None:
            self.resets += 1
            if self.mode == "joint_state":
                self.alignment = None
                self._window.clear()
        if self.alignment is None:
            self._window.add_estimate(odom.t, odom.p, odom.R, odom.P_pose)
            return None, reset
        return self.carry(odom), reset

    def try_align(self) -> FrameAlignment | None:
        """Estimate a pending joint-state alignment from the window; :attr:`refusal` says why not.

        Returns:
            The new alignment, or ``None`` (none needed, or refused).
        """
        if self.alignment is not None or self.mode != "joint_state":
            return None
        try:
            self.alignment = self._window.estimate()
        except AlignmentError as err:
            self.refusal = str(err)
            return None
        self.refusal = None
        return self.alignment

    def carry(self, odom: OdometryEstimate) -> OdometryEstimate:
        """An estimate in the estimator's frame, in ``world_frame`` (the alignment must exist)."""
        a = self.alignment
        assert a is not None
        if a.is_identity:
            return dataclasses.replace(odom, frame_id=self.world_frame)
        p, R = a.pose(odom.p, odom.R)
        P_pose = a.pose_covariance(odom.p, odom.R, odom.P_pose)
        # The twist is in the IMU frame (REP 105): unchanged.
        return dataclasses.replace(odom, p=p, R=R, P_pose=P_pose, frame_id=self.world_frame)

    def covariance(self, P: ArrayLike) -> Array | None:
        """A full 21×21 covariance of the latest estimate, in ``world_frame`` (``None`` before
        an alignment and an estimate exist)."""
        a, odom = self.alignment, self._raw
        if a is None or odom is None:
            return None
        if a.is_identity:
            return np.asarray(P, dtype=np.float64)
        return a.covariance(P, odom.p, odom.R @ odom.v, odom.R)

    def points(self, points: ArrayLike) -> Array | None:
        """Landmarks ``(N, 3)`` [m] in ``world_frame`` (``None`` before an alignment)."""
        return None if self.alignment is None else self.alignment.points(points)

    def describe(self) -> dict[str, str]:
        """Diagnostics values: the mode, the alignment (translation, yaw, std) or the refusal."""
        out = {"frame alignment": self.mode, "estimator resets": str(self.resets)}
        a = self.alignment
        if a is None:
            out["alignment"] = self.refusal or "waiting for a still window"
            return out
        yaw = float(np.degrees(np.arctan2(a.rotation[1, 0], a.rotation[0, 0])))
        std = np.sqrt(np.diag(a.cov))
        out["alignment translation [m]"] = str(np.round(a.translation, 4).tolist())
        out["alignment yaw [deg]"] = f"{yaw:.2f}"
        out["alignment std (position [m], rotation [rad])"] = (
            f"{float(np.max(std[:3])):.3g}, {float(np.max(std[3:])):.3g}"
        )
        return out
