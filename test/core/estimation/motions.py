"""Closed-form test trajectories implementing ``ContinuousTrajectory`` (independent of any spline)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.trajectories.trajectory import Trajectory


@dataclass(frozen=True)
class LissajousTrajectory:
    """Lissajous position and a rotation ``R(t) = R0 Exp(φ(t))`` with sinusoidal ``φ``.

    Position ``p_i(t) = c_i + A_i sin(w_i t + s_i)``; rotation vector
    ``φ_i(t) = B_i sin(u_i t + q_i)`` (kept below π), whose body rate is the closed form
    ``ω = J_r(φ) φ̇`` (Solà et al. 2018, eq. 143).
    """

    amplitude: tuple[float, float, float] = (0.4, 0.3, 0.2)
    freq: tuple[float, float, float] = (1.1, 1.7, 2.3)
    phase: tuple[float, float, float] = (0.0, 0.5, 1.0)
    center: tuple[float, float, float] = (0.5, 0.0, 0.6)
    rot_amplitude: tuple[float, float, float] = (0.6, 0.5, 0.8)
    rot_freq: tuple[float, float, float] = (1.3, 0.9, 1.9)
    rot_phase: tuple[float, float, float] = (0.3, 1.2, 0.0)
    duration: float = 10.0

    @property
    def t_start(self) -> float:
        return 0.0

    @property
    def t_end(self) -> float:
        return self.duration

    def evaluate(self, times: ArrayLike) -> Trajectory:
        t = np.asarray(times, dtype=np.float64).reshape(-1, 1)
        A, w, s = np.array(self.amplitude), np.array(self.freq), np.array(self.phase)
        p = np.array(self.center) + A * np.sin(w * t + s)
        v = A * w * np.cos(w * t + s)
        a = -A * w**2 * np.sin(w * t + s)
        B, u, q = np.array(self.rot_amplitude), np.array(self.rot_freq), np.array(self.rot_phase)
        phi = B * np.sin(u * t + q)
        dphi = B * u * np.cos(u * t + q)
        R = so3.exp(phi)
        omega = np.einsum("nij,nj->ni", so3.right_jacobian(phi), dphi)
        return Trajectory(t[:, 0], p, v, a, R, omega)


def still(
    duration: float, p: ArrayLike = (0.5, 0.0, 0.6), R: ArrayLike | None = None
) -> Trajectory:
    """A motionless IMU, sampled at 1 kHz (exact under any interpolation)."""
    return Trajectory.stationary(np.linspace(0.0, duration, int(duration * 1000) + 1), p, R)
