"""IMU measurement model (paper eqs. 3-4, 8-9) and the strapdown integrator the filter uses.

The accelerometer measures the specific force and the gyroscope the body rate, both corrupted by
an additive bias and white noise (eqs. 3-4)::

    f~ = R_WIᵀ (a - g) + b_f + η_f          ω~ = ω + b_ω + η_ω

and the biases follow Brownian motion (eqs. 8-9), ``ḃ_f = η_bf``, ``ḃ_ω = η_bω``.

The strapdown step (:func:`strapdown_step`) integrates the kinematics (eqs. 5-7) over one sample
interval with the inputs interpolated linearly between two consecutive samples: the rotation uses the
mean body rate, ``R' = R Exp(((ω0 + ω1)/2 - b_ω) dt)``, and velocity and position integrate the
resulting world acceleration exactly as if it were linear in time,
``v' = v + (a0 + a1) dt / 2``, ``r' = r + v dt + (a0/3 + a1/6) dt²``. The scheme is second order:
its global error falls as ``dt²`` (tested against a closed-form trajectory).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import so3
from ..checks import Array
from ..config import check_fields, param_field
from ..errors import ConfigError, NonFiniteError, TrajectoryError
from ..trajectories.trajectory import GRAVITY_W, ContinuousTrajectory


@dataclass(frozen=True)
class ImuNoise:
    """IMU noise parameters (each field's description and range: its ``param_field``).

    The per-sample stds refer to ``rate_hz``; the white-noise densities are ``std / √rate_hz``.
    """

    accel_noise_std: float = param_field(
        0.0196, "Accelerometer white noise, std per sample [m/s^2] (paper: 0.0196)", low=0.0
    )
    gyro_noise_std: float = param_field(
        0.0017, "Gyroscope white noise, std per sample [rad/s] (paper: 0.0017)", low=0.0
    )
    accel_bias_rw_std: float = param_field(
        1e-4, "Accelerometer bias random-walk density [m/s^2/sqrt(s)] (eq. 8)", low=0.0
    )
    gyro_bias_rw_std: float = param_field(
        1e-5, "Gyroscope bias random-walk density [rad/s/sqrt(s)] (eq. 9)", low=0.0
    )
    rate_hz: float = param_field(200.0, "IMU rate the per-sample stds refer to [Hz]", low=1e-3)

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def accel_density(self) -> float:
        """Accelerometer white-noise density ``accel_noise_std / √rate_hz`` [m/s^2/√Hz]."""
        return self.accel_noise_std / np.sqrt(self.rate_hz)

    @property
    def gyro_density(self) -> float:
        """Gyroscope white-noise density ``gyro_noise_std / √rate_hz`` [rad/s/√Hz]."""
        return self.gyro_noise_std / np.sqrt(self.rate_hz)


@dataclass(frozen=True)
class ImuSamples:
    """Simulated IMU samples with the true biases that corrupted them.

    Attributes:
        t: sample times, (N,) [s].
        accel: accelerometer readings (specific force + bias + noise), (N, 3) [m/s^2].
        gyro: gyroscope readings (body rate + bias + noise), (N, 3) [rad/s].
        accel_bias: true accelerometer bias at each sample, (N, 3) [m/s^2].
        gyro_bias: true gyroscope bias at each sample, (N, 3) [rad/s].
    """

    t: Array
    accel: Array
    gyro: Array
    accel_bias: Array
    gyro_bias: Array

    def __len__(self) -> int:
        return int(self.t.size)


def simulate_imu(
    traj: ContinuousTrajectory,
    noise: ImuNoise,
    rng: np.random.Generator,
    *,
    accel_bias0: ArrayLike = (0.0, 0.0, 0.0),
    gyro_bias0: ArrayLike = (0.0, 0.0, 0.0),
    rate_hz: float | None = None,
) -> ImuSamples:
    """Sample accelerometer and gyroscope along a trajectory (eqs. 3-4 with biases of eqs. 8-9).

    Samples are taken at ``t_start + k / rate_hz`` for every such time inside the trajectory. The
    biases start at ``accel_bias0`` / ``gyro_bias0`` and random-walk with the densities of
    ``noise`` (increments of std ``density · √dt``); the white noise has the per-sample stds of
    ``noise`` (scaled by ``√(rate_hz / noise.rate_hz)`` when sampling at another rate, so the
    density stays the same).

    Args:
        traj: the true motion of the IMU frame.
        noise: noise parameters.
        rng: random generator.
        accel_bias0: initial accelerometer bias, (3,) [m/s^2].
        gyro_bias0: initial gyroscope bias, (3,) [rad/s].
        rate_hz: sample rate [Hz]; ``noise.rate_hz`` when omitted.

    Returns:
        The samples and the true biases.
    """
    rate = noise.rate_hz if rate_hz is None else float(rate_hz)
    if not (np.isfinite(rate) and rate > 0):
        raise ConfigError(f"rate_hz must be a finite number > 0 [Hz], got {rate_hz!r}")
    b_f0 = _vector3(accel_bias0, "accel_bias0")
    b_w0 = _vector3(gyro_bias0, "gyro_bias0")
    duration = traj.t_end - traj.t_start
    n = int(np.floor(duration * rate + 1e-9)) + 1
    if n < 2:
        raise TrajectoryError(
            f"trajectory of {duration:.6g} s is too short for one IMU interval at {rate:g} Hz"
        )
    times = traj.t_start + np.arange(n) / rate
    truth = traj.evaluate(times)
    dt = 1.0 / rate
    scale = np.sqrt(rate / noise.rate_hz)
    accel_bias = b_f0 + _random_walk(rng, n, noise.accel_bias_rw_std * np.sqrt(dt))
    gyro_bias = b_w0 + _random_walk(rng, n, noise.gyro_bias_rw_std * np.sqrt(dt))
    accel = (
        truth.specific_force()
        + accel_bias
        + rng.standard_normal((n, 3)) * (noise.accel_noise_std * scale)
    )
    gyro = truth.omega + gyro_bias + rng.standard_normal((n, 3)) * (noise.gyro_noise_std * scale)
    return ImuSamples(times, accel, gyro, accel_bias, gyro_bias)


def range_violation(
    accel: ArrayLike, gyro: ArrayLike, accel_range: float, gyro_range: float
) -> tuple[str, str] | None:
    """Which sensor (``"accel"`` or ``"gyro"``) of one IMU sample reads beyond its measuring
    range and why, or ``None`` if neither does.

    A real accelerometer saturates at its range (the D455's BMI055: ±2..16 g, ±125..2000 °/s), so a
    reading beyond it on any axis is a corrupted sample, not a motion: integrating one 1e6 m/s²
    sample puts the estimate kilometres off.

    Args:
        accel: Specific force [m/s^2], (3,).
        gyro: Angular velocity [rad/s], (3,).
        accel_range: Largest magnitude per axis [m/s^2].
        gyro_range: Largest magnitude per axis [rad/s].
    """
    a, w = np.abs(np.asarray(accel, dtype=np.float64)), np.abs(np.asarray(gyro, dtype=np.float64))
    if np.any(a > accel_range):
        return "accel", (
            f"linear_acceleration {np.asarray(accel).tolist()} m/s^2 is beyond the sensor's range "
            f"+-{accel_range:g} m/s^2 (accel_range)"
        )
    if np.any(w > gyro_range):
        return "gyro", (
            f"angular_velocity {np.asarray(gyro).tolist()} rad/s is beyond the sensor's range "
            f"+-{gyro_range:g} rad/s (gyro_range)"
        )
    return None


def _random_walk(rng: np.random.Generator, n: int, step_std: float) -> Array:
    steps = rng.standard_normal((n, 3)) * step_std
    steps[0] = 0.0
    return np.cumsum(steps, axis=0)


def _vector3(x: ArrayLike, name: str) -> Array:
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape != (3,):
        raise ConfigError(f"{name} must have shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def strapdown_step(
    r: Array,
    v: Array,
    R: Array,
    f0: Array,
    w0: Array,
    f1: Array,
    w1: Array,
    dt: float | Array,
) -> tuple[Array, Array, Array]:
    """One second-order strapdown step over ``[t, t + dt]`` (eqs. 5-7), batched over leading dims.

    The inputs are bias-corrected IMU readings at both ends of the interval, interpolated linearly.

    Args:
        r: position in W, (..., 3) [m].
        v: velocity in W, (..., 3) [m/s].
        R: orientation ``R_WI``, (..., 3, 3).
        f0: specific force in I at ``t``, (..., 3) [m/s^2].
        w0: body rate in I at ``t``, (..., 3) [rad/s].
        f1: specific force in I at ``t + dt``, (..., 3) [m/s^2].
        w1: body rate in I at ``t + dt``, (..., 3) [rad/s].
        dt: interval [s], scalar or (...,).

    Returns:
        ``(r', v', R')`` at ``t + dt``.
    """
    dt_arr = np.asarray(dt, dtype=np.float64)
    R1 = R @ so3.exp(0.5 * (w0 + w1) * dt_arr[..., None])
    r1, v1 = strapdown_translation(r, v, R, R1, f0, f1, dt_arr)
    return r1, v1, R1


def strapdown_translation(
    r: Array, v: Array, R0: Array, R1: Array, f0: Array, f1: Array, dt: float | Array
) -> tuple[Array, Array]:
    """Position and velocity part of :func:`strapdown_step` given both orientations.

    The world acceleration ``a = R f + g`` is taken linear in time between its values at the ends.

    Returns:
        ``(r', v')``, (..., 3) each.
    """
    dt3 = np.asarray(dt, dtype=np.float64)[..., None]
    a0 = (R0 @ f0[..., None])[..., 0] + GRAVITY_W
    a1 = (R1 @ f1[..., None])[..., 0] + GRAVITY_W
    v1 = v + 0.5 * (a0 + a1) * dt3
    r1 = r + v * dt3 + (a0 / 3.0 + a1 / 6.0) * dt3 * dt3
    return r1, v1


def integrate_imu(
    t: ArrayLike,
    accel: ArrayLike,
    gyro: ArrayLike,
    r0: ArrayLike,
    v0: ArrayLike,
    R0: ArrayLike,
    *,
    accel_bias: ArrayLike = (0.0, 0.0, 0.0),
    gyro_bias: ArrayLike = (0.0, 0.0, 0.0),
) -> tuple[Array, Array, Array]:
    """Dead-reckon IMU samples from an initial state with :func:`strapdown_step`.

    Args:
        t: sample times, (N,) [s].
        accel: accelerometer readings, (N, 3) [m/s^2].
        gyro: gyroscope readings, (N, 3) [rad/s].
        r0: initial position in W, (3,) [m].
        v0: initial velocity in W, (3,) [m/s].
        R0: initial orientation ``R_WI``, (3, 3).
        accel_bias: constant accelerometer bias subtracted from ``accel``, (3,) [m/s^2].
        gyro_bias: constant gyroscope bias subtracted from ``gyro``, (3,) [rad/s].

    Returns:
        ``(r (N, 3), v (N, 3), R (N, 3, 3))`` at the sample times.
    """
    t = np.asarray(t, dtype=np.float64)
    f = np.asarray(accel, dtype=np.float64) - np.asarray(accel_bias, dtype=np.float64)
    w = np.asarray(gyro, dtype=np.float64) - np.asarray(gyro_bias, dtype=np.float64)
    n = t.size
    r = np.empty((n, 3))
    v = np.empty((n, 3))
    R = np.empty((n, 3, 3))
    r[0], v[0], R[0] = r0, v0, so3.check_rotation(R0, "R0")
    dts = np.diff(t)
    for k in range(n - 1):
        r[k + 1], v[k + 1], R[k + 1] = strapdown_step(
            r[k], v[k], R[k], f[k], w[k], f[k + 1], w[k + 1], dts[k]
        )
    return r, v, R
