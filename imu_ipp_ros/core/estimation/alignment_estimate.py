"""Estimating an estimator frame's pose in the world from a still window, and noticing its resets.

While the arm holds still for ``window`` seconds, forward kinematics and the IMU mount give the IMU
pose in ``W``, ``T_WI``, and the estimator gives the same IMU's pose in its own frame ``E``,
``T_EI``. Then ``T_WE = T_WI T_EI⁻¹`` (module :mod:`.alignment`). Two models:

* ``dof = 6``: the full pose, ``R_WE = R_WI R_EIᵀ``, ``t_WE = p_WI - R_WE p_EI``;
* ``dof = 4`` (a gravity-aligned estimator: ROVIO, OpenVINS; ``W`` z up too): only yaw and
  translation. ``R_WE = R_z(ψ)`` with ``ψ`` maximising ``tr(R_z(ψ)ᵀ R_WI R_EIᵀ)``, i.e.
  ``ψ = atan2(M₁₀ - M₀₁, M₀₀ + M₁₁)`` for ``M = R_WI R_EIᵀ``; the angle between the two frames'
  z axes, ``acos(M₂₂)``, measures how far their gravity directions disagree (a wrong mount or a
  frame that is not gravity-aligned) and is refused above ``max_tilt``.

Uncertainty, to first order in the estimator's pose error ``(δp, δθ)`` (position in ``E``, right
perturbation of ``R_EI``), with FK taken as exact (the planner's pose-disagreement gate catches a
wrong mount): ``φ = -R_WI δθ`` (for ``dof = 4`` only its z component) and
``δt = -R_WE δp + [R_WE p_EI]× φ``. The window's mean pose covariance is used, not divided by the
sample count: the estimator's errors over a still second are strongly correlated.

Refused, with the reason (an :class:`~imu_ipp_ros.core.errors.AlignmentError`): too few samples in the
window, the arm moved (joint spread above ``max_joint_spread``), the estimate is not steady
(position or rotation spread above ``max_position_spread`` / ``max_rotation_spread``), or the tilt
above. :class:`EstimateJumpDetector` notices an estimator reset (a jump of its pose beyond what its
velocity and covariance allow), after which the alignment is estimated again.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import so3
from ..checks import Array, check_array
from ..config import check_fields, param_field
from ..errors import AlignmentError, ConfigError
from .alignment import FrameAlignment

__all__ = [
    "AlignmentConfig",
    "AlignmentWindow",
    "EstimateJumpDetector",
    "estimate_alignment",
]


@dataclass(frozen=True)
class AlignmentConfig:
    """How the estimator's frame is aligned with the world frame (``alignment.*`` parameters):
    the configured transform of ``frame_alignment: static``, and how a ``joint_state`` alignment
    is estimated and when it is refused; each field's description and range: its ``param_field``."""

    translation: tuple[float, ...] = param_field(
        (0.0, 0.0, 0.0), "static: origin of the estimator frame in the world frame [m]"
    )
    rpy: tuple[float, ...] = param_field(
        (0.0, 0.0, 0.0),
        "static: orientation of the estimator frame in the world frame, roll pitch yaw [rad]",
        low=-2 * math.pi,
        high=2 * math.pi,
    )
    window: float = param_field(
        2.0, "joint_state: length of the still window [s]", low=0.1, high=60.0
    )
    dof: int = param_field(
        4,
        "joint_state: 4 = yaw and translation (a gravity-aligned estimator: ROVIO, OpenVINS), "
        "6 = the full pose",
        low=4,
        high=6,
    )
    min_samples: int = param_field(
        3, "joint_state: fewest joint states and estimates in the window", low=1, high=100000
    )
    max_joint_spread: float = param_field(
        2e-3, "joint_state: largest range of any joint over the window [rad]", low=1e-6, high=1.0
    )
    max_position_spread: float = param_field(
        0.01,
        "joint_state: largest distance of an estimated position from the window's mean [m]",
        low=1e-6,
        high=10.0,
    )
    max_rotation_spread: float = param_field(
        0.01,
        "joint_state: largest angle of an estimated orientation from the window's mean [rad]",
        low=1e-6,
        high=3.2,
    )
    max_tilt: float = param_field(
        0.05,
        "joint_state, dof 4: largest angle between the two frames' vertical axes [rad]",
        low=1e-6,
        high=3.2,
    )

    def __post_init__(self) -> None:
        check_fields(self, "alignment")
        if self.dof not in (4, 6):
            raise ConfigError(f"alignment.dof = {self.dof!r} must be 4 or 6")
        for name in ("translation", "rpy"):
            if len(getattr(self, name)) != 3:
                raise ConfigError(
                    f"alignment.{name} = {list(getattr(self, name))} must have 3 values"
                )


def _mean_rotation(R: Array) -> tuple[Array, float]:
    """Chordal mean of rotations ``(N, 3, 3)`` and the largest angle of one from it [rad]."""
    mean = so3.normalize_rotation(R.sum(axis=0))
    spread = float(np.max(np.linalg.norm(so3.log(mean.T @ R), axis=-1)))
    return mean, spread


def estimate_alignment(
    q: ArrayLike,
    p_WI: ArrayLike,
    R_WI: ArrayLike,
    p_EI: ArrayLike,
    R_EI: ArrayLike,
    P_pose: ArrayLike,
    config: AlignmentConfig,
) -> FrameAlignment:
    """``T_WE`` from a window of joint states and estimates of a still arm (module docstring).

    Args:
        q: Joint positions over the window, (N, J) [rad].
        p_WI: IMU positions from FK at those joint states, (N, 3) [m].
        R_WI: IMU orientations from FK, (N, 3, 3).
        p_EI: Estimated IMU positions in ``E`` over the window, (M, 3) [m].
        R_EI: Estimated IMU orientations in ``E``, (M, 3, 3).
        P_pose: The estimates' covariances of ``(δp, δθ)``, (M, 6, 6).
        config: Model and refusal thresholds.

    Raises:
        AlignmentError: the window is refused; the message gives the reason and the numbers.
    """
    Q = check_array("joint window", q)
    pw, pe = check_array("FK positions", p_WI), check_array("estimated positions", p_EI)
    Rw = so3.check_rotation(R_WI, "FK orientations")
    Re = so3.check_rotation(R_EI, "estimated orientations")
    Pp = check_array("estimate covariances", P_pose)
    n, m = Q.shape[0] if Q.ndim == 2 else 0, pe.shape[0] if pe.ndim == 2 else 0
    if min(n, m) < config.min_samples:
        raise AlignmentError(
            f"too few samples in the {config.window:g} s window: {n} joint states and {m} "
            f"estimates (need {config.min_samples} of each)"
        )
    joint_spread = float(np.max(np.ptp(Q, axis=0)))
    if joint_spread > config.max_joint_spread:
        raise AlignmentError(
            f"the arm moved during the alignment window: a joint ranged over {joint_spread:.4g} rad "
            f"> alignment.max_joint_spread {config.max_joint_spread:g} rad (hold the arm still)"
        )
    pe_mean = pe.mean(axis=0)
    position_spread = float(np.max(np.linalg.norm(pe - pe_mean, axis=1)))
    Re_mean, rotation_spread = _mean_rotation(Re)
    if position_spread > config.max_position_spread or rotation_spread > config.max_rotation_spread:
        raise AlignmentError(
            f"the estimate is not steady while the arm is still: position spread "
            f"{position_spread:.4g} m (max {config.max_position_spread:g}), rotation spread "
            f"{rotation_spread:.4g} rad (max {config.max_rotation_spread:g})"
        )
    pw_mean = pw.mean(axis=0)
    Rw_mean, _ = _mean_rotation(Rw)
    M = Rw_mean @ Re_mean.T
    if config.dof == 6:
        R_WE = M
        rotation_rows = -Rw_mean
    else:
        R_WE = so3.exp([0.0, 0.0, math.atan2(M[1, 0] - M[0, 1], M[0, 0] + M[1, 1])])
        tilt = math.acos(min(1.0, max(-1.0, float(M[2, 2]))))  # angle between the z axes
        if tilt > config.max_tilt:
            raise AlignmentError(
                f"the estimator's frame is not gravity-aligned with the world frame: their "
                f"vertical axes differ by {tilt:.4g} rad > alignment.max_tilt {config.max_tilt:g} "
                f"rad (check the IMU mount in arm.yaml, or use alignment.dof 6)"
            )
        rotation_rows = -np.outer([0.0, 0.0, 1.0], [0.0, 0.0, 1.0]) @ Rw_mean
    t_WE = pw_mean - R_WE @ pe_mean
    A = np.zeros((6, 6))  # (δt, φ) from (δp, δθ)
    A[3:, 3:] = rotation_rows
    A[:3, :3] = -R_WE
    A[:3, 3:] = so3.skew(R_WE @ pe_mean) @ rotation_rows
    P_mean = Pp.reshape(m, 6, 6).mean(axis=0)
    return FrameAlignment(R_WE, t_WE, A @ P_mean @ A.T, "joint_state")


class AlignmentWindow:
    """The last ``config.window`` seconds of joint states (with their FK IMU poses) and
    estimates, from which :meth:`estimate` aligns the frames.

    Args:
        config: Window length and refusal thresholds.
    """

    def __init__(self, config: AlignmentConfig) -> None:
        self.config = config
        self._joints: deque[tuple[float, Array, Array]] = deque()
        self._estimates: deque[tuple[float, Array, Array, Array]] = deque()

    def add_joints(self, t: float, q: ArrayLike, T_WI: ArrayLike) -> None:
        """A joint state ``q`` [rad] at ``t`` [s] and the IMU pose ``T_WI`` (4, 4) FK gives."""
        self._joints.append((float(t), np.array(q, dtype=np.float64), np.array(T_WI)))
        self._trim(self._joints, t)

    def add_estimate(self, t: float, p_E: ArrayLike, R_EI: ArrayLike, P_pose: ArrayLike) -> None:
        """An estimate of the IMU pose in ``E`` at ``t`` [s] with its (δp, δθ) covariance."""
        self._estimates.append(
            (float(t), np.array(p_E, dtype=np.float64), np.array(R_EI), np.array(P_pose))
        )
        self._trim(self._estimates, t)

    def _trim(self, buffer: deque[Any], t: float) -> None:
        while buffer and buffer[0][0] < t - self.config.window:
            buffer.popleft()

    def clear(self) -> None:
        """Forget everything (after a reset or a refused window that must not be reused)."""
        self._joints.clear()
        self._estimates.clear()

    def covered(self) -> bool:
        """Whether both buffers span (nearly) the whole window."""
        span = 0.9 * self.config.window
        return all(b and b[-1][0] - b[0][0] >= span for b in (self._joints, self._estimates))

    def estimate(self) -> FrameAlignment:
        """:func:`estimate_alignment` over the window.

        Raises:
            AlignmentError: the window does not cover ``config.window`` yet, or is refused.
        """
        if not self.covered():
            raise AlignmentError(
                f"collecting a {self.config.window:g} s still window of joint states and estimates"
            )
        J, E = self._joints, self._estimates
        return estimate_alignment(
            np.array([q for _, q, _ in J]),
            np.array([T[:3, 3] for _, _, T in J]),
            np.array([T[:3, :3] for _, _, T in J]),
            np.array([p for _, p, _, _ in E]),
            np.array([R for _, _, R, _ in E]),
            np.array([P for _, _, _, P in E]),
            self.config,
        )


class EstimateJumpDetector:
    """Notices an estimator reset: a pose jump its own velocity and covariance cannot explain.

    Between two estimates ``dt`` apart the position should move by about ``v_E dt`` and the
    orientation by ``ω dt``; a jump is a position residual beyond ``n_sigma`` standard deviations
    (of both estimates' largest position std) plus ``position_floor`` [m], or a rotation residual
    beyond ``n_sigma`` attitude stds plus ``rotation_floor`` [rad] (the floors cover the
    acceleration between two estimates sampled at the planner's tick).

    Args:
        n_sigma: Standard deviations of the estimates a residual may reach.
        position_floor: Allowed position residual regardless of the covariance [m].
        rotation_floor: Allowed rotation residual regardless of the covariance [rad].
    """

    def __init__(
        self, n_sigma: float = 6.0, position_floor: float = 0.05, rotation_floor: float = 0.1
    ) -> None:
        self.n_sigma, self.position_floor, self.rotation_floor = (
            n_sigma,
            position_floor,
            rotation_floor,
        )
        self._last: tuple[float, Array, Array, Array, Array, Array] | None = None

    def reset(self) -> None:
        """Forget the previous estimate."""
        self._last = None

    def check(
        self,
        t: float,
        p_E: ArrayLike,
        R_EI: ArrayLike,
        v_E: ArrayLike,
        omega_I: ArrayLike,
        P_pose: ArrayLike,
    ) -> str | None:
        """Feed one estimate; returns why it jumped from the previous one, or ``None``.

        Args:
            t: Stamp [s].
            p_E: Position in ``E`` [m], (3,).
            R_EI: Orientation, (3, 3).
            v_E: Velocity in ``E`` [m/s], (3,).
            omega_I: Angular velocity in the IMU frame [rad/s], (3,).
            P_pose: Covariance of ``(δp, δθ)``, (6, 6).
        """
        p, R = np.asarray(p_E, dtype=float), np.asarray(R_EI, dtype=float)
        v, w, P = np.asarray(v_E, dtype=float), np.asarray(omega_I, dtype=float), np.asarray(P_pose)
        last, self._last = self._last, (float(t), p, R, v, w, P)
        if last is None or t <= last[0]:
            return None
        t0, p0, R0, v0, w0, P0 = last
        dt = t - t0
        dp = float(np.linalg.norm(p - (p0 + 0.5 * (v0 + v) * dt)))
        sigma_p = math.sqrt(max(np.linalg.eigvalsh(P0[:3, :3])[-1], 0.0)
                            + max(np.linalg.eigvalsh(P[:3, :3])[-1], 0.0))  # fmt: skip
        if dp > self.n_sigma * sigma_p + self.position_floor:
            return (
                f"the estimate jumped by {dp:.3g} m in {dt:.3g} s (its velocity explains "
                f"{float(np.linalg.norm(0.5 * (v0 + v) * dt)):.3g} m, its covariance "
                f"{sigma_p:.3g} m per sigma): the estimator was reset"
            )
        dth = float(np.linalg.norm(so3.log((R0 @ so3.exp(0.5 * (w0 + w) * dt)).T @ R)))
        sigma_th = math.sqrt(max(np.linalg.eigvalsh(P0[3:, 3:])[-1], 0.0)
                             + max(np.linalg.eigvalsh(P[3:, 3:])[-1], 0.0))  # fmt: skip
        if dth > self.n_sigma * sigma_th + self.rotation_floor:
            return (
                f"the estimated orientation jumped by {dth:.3g} rad in {dt:.3g} s (covariance "
                f"{sigma_th:.3g} rad per sigma): the estimator was reset"
            )
        return None
