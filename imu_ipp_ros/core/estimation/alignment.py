"""The pose of an estimator's frame in the planning frame, and estimates carried through it.

An estimator publishes its odometry and landmarks in a frame of its own, ``E``: ROVIO in ``world``,
OpenVINS in ``global``, both gravity-aligned and fixed where the estimator started. The planner
plans in ``W`` (the UR5's ``base_link``). A :class:`FrameAlignment` is the pose of ``E`` in ``W``,
``T_WE = (R_WE, t_WE)``, with its uncertainty: a 6×6 covariance of ``(δt, φ)``, the translation
error [m] and a *left* (world-frame) rotation error [rad],

    ``t_WE = t̂_WE + δt``,  ``R_WE = Exp(φ) R̂_WE``.

Carrying an estimate of the IMU, ``(p_E, R_EI, v_E)`` with the error state of
``core.estimation.eskf`` (``δr`` in ``E``, right perturbation ``R_EI = R̂_EI Exp(δθ)``), into ``W``:

    ``p_W = R_WE p_E + t_WE``,  ``R_WI = R_WE R_EI``,  ``v_W = R_WE v_E``,

and to first order the errors in ``W`` are

    ``δr_W = R̂_WE δr_E + δt - [p̂_W - t̂_WE]× φ``,
    ``δv_W = R̂_WE δv_E - [v̂_W]× φ``,
    ``δθ_W = δθ_E + R̂_WIᵀ φ``,

biases and extrinsics (IMU-frame quantities) unchanged. So ``P_W = J P_E Jᵀ + G Σ Gᵀ`` with ``J``
rotating the ``δr`` and ``δv`` blocks and ``G`` (21×6) the alignment columns above; the alignment
error is taken as independent of the estimator's (it is estimated once, at start).

Nothing here knows ROS or the arm: poses are arrays, the planner node supplies them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .. import so3
from ..checks import Array, check_array, check_covariance
from ..errors import InputError
from .state import ATTITUDE, POSITION, STATE_DIM, VELOCITY

__all__ = ["FrameAlignment", "pose_disagreement", "rotation_from_rpy"]


def rotation_from_rpy(rpy: ArrayLike) -> Array:
    """``R = R_z(yaw) R_y(pitch) R_x(roll)`` (URDF / tf ``rpy``) from ``(roll, pitch, yaw)`` [rad]."""
    r, p, y = check_array("rpy", rpy, (3,))
    return so3.exp([0.0, 0.0, y]) @ so3.exp([0.0, p, 0.0]) @ so3.exp([r, 0.0, 0.0])


def pose_disagreement(
    p_a: ArrayLike, R_a: ArrayLike, p_b: ArrayLike, R_b: ArrayLike
) -> tuple[float, float]:
    """Distance [m] and rotation angle [rad] between two poses of the same frame."""
    dp = float(
        np.linalg.norm(check_array("position", p_a, (3,)) - check_array("position", p_b, (3,)))
    )
    dR = np.asarray(R_a, dtype=np.float64).T @ np.asarray(R_b, dtype=np.float64)
    return dp, float(np.linalg.norm(so3.log(dR)))


@dataclass(frozen=True)
class FrameAlignment:
    """Pose of an estimator frame ``E`` in the world frame ``W``, with its uncertainty.

    Attributes:
        rotation: ``R_WE``, the orientation of ``E`` in ``W``, (3, 3).
        translation: ``t_WE``, the origin of ``E`` in ``W``, (3,) [m].
        cov: Covariance of ``(δt [m], φ [rad])`` (module docstring), (6, 6); zeros for an exact
            (identity or configured) alignment.
        source: How it was obtained (``identity``, ``static``, ``joint_state``).
    """

    rotation: Array = field(default_factory=lambda: np.eye(3))
    translation: Array = field(default_factory=lambda: np.zeros(3))
    cov: Array = field(default_factory=lambda: np.zeros((6, 6)))
    source: str = "identity"

    def __post_init__(self) -> None:
        R = so3.check_rotation(np.array(self.rotation, dtype=np.float64), "alignment rotation")
        t = check_array("alignment translation", self.translation, (3,))
        cov = check_covariance("alignment covariance", self.cov, 6, definite=False)
        for name, value in (("rotation", R), ("translation", t), ("cov", cov)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @classmethod
    def static(cls, translation: ArrayLike, rpy: ArrayLike) -> FrameAlignment:
        """A configured (exact) alignment: ``E``'s origin ``translation`` [m] and orientation
        ``rpy`` [rad] in ``W``."""
        t = check_array("alignment.translation", translation, (3,))
        return cls(rotation_from_rpy(rpy), t, np.zeros((6, 6)), "static")

    @property
    def is_identity(self) -> bool:
        """Whether points and poses pass through unchanged (and exactly)."""
        return bool(
            np.array_equal(self.rotation, np.eye(3))
            and not self.translation.any()
            and not self.cov.any()
        )

    # -- points, poses, velocities ---------------------------------------------------------
    def points(self, points_E: ArrayLike) -> Array:
        """Points ``(N, 3)`` [m] in ``E`` -> ``W``."""
        P = check_array("points", points_E)
        if P.ndim != 2 or P.shape[1] != 3:
            raise InputError(f"points must have shape (N, 3), got {P.shape}")
        return P @ self.rotation.T + self.translation

    def pose(self, p_E: ArrayLike, R_EI: ArrayLike) -> tuple[Array, Array]:
        """The IMU pose ``(p_W (3,), R_WI (3, 3))`` of an estimate ``(p_E, R_EI)``."""
        p = check_array("estimate position", p_E, (3,))
        R = so3.check_rotation(R_EI, "estimate orientation")
        return self.rotation @ p + self.translation, self.rotation @ R

    def _alignment_columns(self, p_W: Array, v_W: Array, R_WI: Array) -> Array:
        """``G`` (21, 6): how ``(δt, φ)`` enters ``(δr, δv, δθ)`` in ``W`` (module docstring)."""
        G = np.zeros((STATE_DIM, 6))
        G[POSITION, 0:3] = np.eye(3)
        G[POSITION, 3:6] = -so3.skew(p_W - self.translation)
        G[VELOCITY, 3:6] = -so3.skew(v_W)
        G[ATTITUDE, 3:6] = R_WI.T
        return G

    def pose_covariance(self, p_E: ArrayLike, R_EI: ArrayLike, P_pose: ArrayLike) -> Array:
        """The covariance of ``(δr, δθ)``, (6, 6), of an estimate in ``E`` carried into ``W``,
        with the alignment's own uncertainty added."""
        P6 = check_covariance("pose covariance", P_pose, 6, definite=False, rtol=1e-6)
        p_W, R_WI = self.pose(p_E, R_EI)
        J = np.eye(6)
        J[:3, :3] = self.rotation
        G = self._alignment_columns(p_W, np.zeros(3), R_WI)[np.r_[POSITION, ATTITUDE]]
        return _symmetric(J @ P6 @ J.T + G @ self.cov @ G.T)

    def covariance(self, P_E: ArrayLike, p_E: ArrayLike, v_E: ArrayLike, R_EI: ArrayLike) -> Array:
        """A full 21×21 error-state covariance in ``E`` carried into ``W`` (module docstring).

        Args:
            P_E: The estimator's covariance, (21, 21), order ``δr, δv, δθ, δb_f, δb_w, δc, δz``.
            p_E: Estimated IMU position in ``E``, (3,) [m].
            v_E: Estimated IMU velocity in ``E``, (3,) [m/s].
            R_EI: Estimated IMU orientation in ``E``, (3, 3).
        """
        P = check_covariance("estimator covariance", P_E, STATE_DIM, definite=False, rtol=1e-6)
        v = check_array("estimate velocity", v_E, (3,))
        p_W, R_WI = self.pose(p_E, R_EI)
        J = np.eye(STATE_DIM)
        J[POSITION, POSITION] = J[VELOCITY, VELOCITY] = self.rotation
        G = self._alignment_columns(p_W, self.rotation @ v, R_WI)
        return _symmetric(J @ P @ J.T + G @ self.cov @ G.T)


def _symmetric(P: Array) -> Array:
    return 0.5 * (P + P.T)
