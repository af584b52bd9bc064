"""A simulated UR5 with an IMU and a landmark sensor on its flange (ROS-free core of arm_sim_node).

:class:`FlangeSimulator` executes timed joint motions as the UR driver does (a new trajectory
replaces the current one from its start time on; between waypoints the quintic of
:class:`~.joint_motion.JointMotion`; the last waypoint is held), and steps time forward:

* joint states at the driver's rate (125 Hz) — the executed ``q``, ``q̇``;
* IMU samples at ``ImuNoise.rate_hz``: the executed joint motion → the IMU frame's trajectory through
  the arm's kinematics (:func:`~.joint_motion.imu_motion`, exact ``v``, ``a``, ``ω``) →
  :func:`~.imu.simulate_imu` (eqs. 3-4 with random-walk biases, eqs. 8-9), chained across steps so
  the bias random walk is continuous;
* measurements of the landmarks at ``range_rate_hz`` through the extrinsics ``(c, R_IS)``
  (``measure`` of the sensor: ranges to the scenario's beacons for arm_sim_node, the pixels of the
  features in view for the arm study's camera), and the true IMU pose for ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..checks import Array
from ..errors import ConfigError, InputError
from ..estimation.imu import ImuNoise, ImuSamples, simulate_imu
from ..estimation.sensors import LandmarkSensor, Measurement
from .joint_motion import JointMotion, KinematicArm, imu_motion

__all__ = ["FlangeSimulator", "SimStep"]


@dataclass(frozen=True)
class SimStep:
    """What one :meth:`FlangeSimulator.step` produced.

    Attributes:
        t: Time reached [s].
        t_joints: Driver ticks in ``(t_prev, t]``, (K,) [s] (K may be 0).
        q: Executed joint positions at those ticks, (K, J) [rad]; qd: velocities, (K, J) [rad/s].
        imu: New IMU samples in ``(t_prev, t]`` (with their true biases), or ``None``.
        ranges: New landmark measurements ``(t_k, Measurement)`` in ``(t_prev, t]``.
        p: True IMU position at ``t``, (3,) [m]; R: true ``R_WI``, (3, 3).
    """

    t: float
    t_joints: Array
    q: Array
    qd: Array
    imu: ImuSamples | None
    ranges: list[tuple[float, Measurement]]
    p: Array
    R: Array


class FlangeSimulator:
    """The simulated arm and flange sensors (module docstring).

    Args:
        arm: Kinematics of the IMU frame.
        noise: IMU noise; ``noise.rate_hz`` is the IMU rate.
        sensor: Landmark sensor over the map (range sensor or camera).
        extrinsics: ``(c (3,) [m], R_IS (3, 3))`` of that sensor in the IMU frame.
        rng: Random generator (IMU noise, bias walk, and the measurement noise unless
            ``measurement_rng`` is given).
        q0: Initial configuration, (J,) [rad].
        t0: Initial time [s].
        accel_bias0: True initial accelerometer bias, (3,) [m/s^2].
        gyro_bias0: True initial gyroscope bias, (3,) [rad/s].
        range_rate_hz: Rate of the landmark measurements [Hz], > 0.
        joint_rate_hz: Rate of the joint states (the driver's) [Hz], > 0.
        measurement_rng: Random generator of the measurement noise (``None``: ``rng``); a
            separate one keeps the IMU noise independent of how many landmarks were measured.
    """

    def __init__(
        self,
        arm: KinematicArm,
        noise: ImuNoise,
        sensor: LandmarkSensor,
        extrinsics: tuple[ArrayLike, ArrayLike],
        rng: np.random.Generator,
        q0: ArrayLike,
        *,
        t0: float = 0.0,
        accel_bias0: ArrayLike = (0.0, 0.0, 0.0),
        gyro_bias0: ArrayLike = (0.0, 0.0, 0.0),
        range_rate_hz: float = 20.0,
        joint_rate_hz: float = 125.0,
        measurement_rng: np.random.Generator | None = None,
    ) -> None:
        for name, value in (("range_rate_hz", range_rate_hz), ("joint_rate_hz", joint_rate_hz)):
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be > 0 [Hz], got {value!r}")
        self.joint_rate_hz = float(joint_rate_hz)
        self.arm = arm
        self.noise = noise
        self.sensor = sensor
        self.c = np.asarray(extrinsics[0], dtype=np.float64)
        self.R_IS = np.asarray(extrinsics[1], dtype=np.float64)
        self.rng = rng
        self.measurement_rng = rng if measurement_rng is None else measurement_rng
        self.range_rate_hz = float(range_rate_hz)
        self.t = float(t0)
        # (switch time, motion): each motion runs from its switch time until the next one's.
        self._motions: list[tuple[float, JointMotion]] = [(self.t, JointMotion.at_rest(self.t, q0))]
        self._imu_k = int(np.floor(self.t * noise.rate_hz + 1e-9))
        self._range_k = int(np.floor(self.t * self.range_rate_hz + 1e-9))
        self._joint_k = int(np.floor(self.t * self.joint_rate_hz + 1e-9))
        self.accel_bias = np.asarray(accel_bias0, dtype=np.float64).copy()
        self.gyro_bias = np.asarray(gyro_bias0, dtype=np.float64).copy()

    @property
    def motion(self) -> JointMotion:
        """The motion being executed."""
        return self._motions[-1][1]

    def execute(self, motion: JointMotion) -> None:
        """Replace the current motion from ``max(motion start, now)`` on (the driver's behaviour)."""
        start = max(motion.t_start, self.t)
        self._motions = [m for m in self._motions if m[0] < start]
        self._motions.append((start, motion))
        # Motions replaced well before now are never evaluated again.
        while len(self._motions) > 2 and self._motions[1][0] <= self.t - 1.0:
            self._motions.pop(0)

    def joints(self, times: ArrayLike) -> tuple[Array, Array, Array]:
        """Executed ``(q, qd, qdd)`` at ``times`` (M,) [s], each (M, J)."""
        ts = np.asarray(times, dtype=np.float64).reshape(-1)
        starts = np.array([m[0] for m in self._motions])
        which = np.clip(np.searchsorted(starts, ts, side="right") - 1, 0, len(starts) - 1)
        J = self.motion.q.shape[1]
        out = [np.empty((ts.size, J)) for _ in range(3)]
        for i in np.unique(which):
            sel = which == i
            for k, x in enumerate(self._motions[i][1].evaluate(ts[sel])):
                out[k][sel] = x
        return out[0], out[1], out[2]

    def _executed(self, times: Array) -> JointMotion:
        q, qd, qdd = self.joints(times)
        return JointMotion(times, q, qd, qdd)

    def step(self, t: float) -> SimStep:
        """Advance to time ``t`` [s] (> the current time) and return what the sensors produced."""
        if not t > self.t:
            raise InputError(f"simulation time must advance: {t:.9f} s <= {self.t:.9f} s")
        rate = self.noise.rate_hz
        k_new = int(np.floor(t * rate + 1e-9))
        imu = None
        if k_new > self._imu_k:
            times = self._imu_k / rate + np.arange(k_new - self._imu_k + 1) / rate
            truth = imu_motion(self.arm, self._executed(times), times)
            samples = simulate_imu(
                truth,
                self.noise,
                self.rng,
                accel_bias0=self.accel_bias,
                gyro_bias0=self.gyro_bias,
            )
            imu = ImuSamples(
                *(
                    x[1:]
                    for x in (
                        samples.t,
                        samples.accel,
                        samples.gyro,
                        samples.accel_bias,
                        samples.gyro_bias,
                    )
                )
            )
            self.accel_bias, self.gyro_bias = (
                samples.accel_bias[-1].copy(),
                samples.gyro_bias[-1].copy(),
            )
            self._imu_k = k_new
        ranges: list[tuple[float, Measurement]] = []
        r_new = int(np.floor(t * self.range_rate_hz + 1e-9))
        if r_new > self._range_k:
            times = np.arange(self._range_k + 1, r_new + 1) / self.range_rate_hz
            poses = [self.arm.fk(q) for q in self.joints(times)[0]]
            for tk, T in zip(times, poses, strict=True):
                ranges.append(
                    (
                        float(tk),
                        self.sensor.measure(
                            T[:3, 3], T[:3, :3], self.c, self.R_IS, self.measurement_rng
                        ),
                    )
                )
            self._range_k = r_new
        j_new = int(np.floor(t * self.joint_rate_hz + 1e-9))
        t_joints = np.arange(self._joint_k + 1, j_new + 1) / self.joint_rate_hz
        self._joint_k = j_new
        q, qd, _ = self.joints(t_joints)
        self.t = float(t)
        T = self.arm.fk(self.joints([t])[0][0])
        return SimStep(self.t, t_joints, q, qd, imu, ranges, T[:3, 3].copy(), T[:3, :3].copy())
