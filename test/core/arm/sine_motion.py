"""A smooth joint-space motion and the IMU trajectory it produces: the truth for joint trajectories."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.trajectories.trajectory import Trajectory


class SineMotion:
    """A smooth joint motion ``q(t) = q0 + amp sin(w t)`` and the IMU trajectory it produces.

    The SE(3) trajectory is built from FK alone (positions and rotations), with velocity,
    acceleration and body rate from central differences, independent of the Jacobians under test.
    """

    def __init__(self, arm: UR5, q0: np.ndarray, amp: np.ndarray, w: np.ndarray) -> None:
        self.arm, self.q0, self.amp, self.w = arm, q0, amp, w

    def q(self, t: np.ndarray) -> np.ndarray:
        return self.q0 + self.amp * np.sin(self.w * t[:, None])

    def qd(self, t: np.ndarray) -> np.ndarray:
        return self.amp * self.w * np.cos(self.w * t[:, None])

    def qdd(self, t: np.ndarray) -> np.ndarray:
        return -self.amp * self.w**2 * np.sin(self.w * t[:, None])

    def trajectory(self, t: np.ndarray) -> Trajectory:
        eps = 1e-4
        T0, Tp, Tm = (self.arm.fk_many(self.q(t + d)) for d in (0.0, eps, -eps))
        p = T0[:, :3, 3]
        v = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * eps)
        a = (Tp[:, :3, 3] - 2 * p + Tm[:, :3, 3]) / eps**2
        R = T0[:, :3, :3]
        omega = np.stack(
            [
                pin.log3(R[i].T @ Tp[i, :3, :3]) - pin.log3(R[i].T @ Tm[i, :3, :3])
                for i in range(len(t))
            ]
        ) / (2 * eps)
        return Trajectory(t, p, v, a, R, omega)
