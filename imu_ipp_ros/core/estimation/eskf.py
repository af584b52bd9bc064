"""Error-state Kalman filter over the 21-dim error state (Solà 2017, "Quaternion kinematics for the
error-state Kalman filter", §5-7), with the paper's kinematics (eqs. 5-9) and static initialisation.

Nominal state ``x = (r, v, R, b_f, b_w, c, R_IS)`` (``R = R_WI``); error state
``δx = (δr, δv, δθ, δb_f, δb_w, δc, δz)`` with right perturbations ``R = R̂ Exp(δθ)``,
``R_IS = R̂_IS Exp(δz)``.

Prediction (eq. 15). The nominal state follows :func:`imu.strapdown_step` between two consecutive
IMU readings (bias-corrected, linearly interpolated). ``F`` is the exact Jacobian of that discrete
step w.r.t. the error state, and ``G`` its Jacobian w.r.t. the noise
``ε = (η_f, η_ω, Δb_f, Δb_ω)``: the accelerometer and gyroscope white noise averaged over the step and
the bias random-walk increments. Discretisation: the averaged white noise has covariance
``σ² / (rate · dt)`` (per-sample std ``σ`` at ``rate``, i.e. density ``σ/√rate``), the bias increments
``σ_rw² dt``; ``Q = G Σ_ε Gᵀ``. The extrinsics are constant (no process noise).

Update (eq. 16, Joseph form) with any :class:`sensors.Sensor`, then error injection and the reset
Jacobian ``G_reset = diag(I, I, I - ½[δθ]×, I, I, I, I - ½[δz]×)`` (Solà eq. 287).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from .. import so3
from ..checks import Array, check_covariance
from ..errors import (
    ConfigError,
    EstimationError,
    InputError,
    NonFiniteError,
    TimestampError,
)
from .imu import ImuNoise, strapdown_translation
from .sensors import STATE_DIM, Measurement, Sensor

NOISE_DIM = 12


@dataclass(frozen=True)
class NominalState:
    """The filter's mean (nominal) state.

    Attributes:
        r: IMU position in W, (3,) [m].
        v: IMU velocity in W, (3,) [m/s].
        R: orientation ``R_WI``, (3, 3).
        b_f: accelerometer bias, (3,) [m/s^2].
        b_w: gyroscope bias, (3,) [rad/s].
        c: sensor position in I, (3,) [m].
        R_IS: sensor rotation (sensor axes in I), (3, 3).
    """

    r: Array
    v: Array
    R: Array
    b_f: Array = field(default_factory=lambda: np.zeros(3))
    b_w: Array = field(default_factory=lambda: np.zeros(3))
    c: Array = field(default_factory=lambda: np.zeros(3))
    R_IS: Array = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        for name in ("r", "v", "b_f", "b_w", "c"):
            value = np.array(getattr(self, name), dtype=np.float64)
            if value.shape != (3,):
                raise InputError(f"state.{name} must have shape (3,), got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise NonFiniteError(f"state.{name} = {value.tolist()} (expected finite)")
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        for name in ("R", "R_IS"):
            value = so3.check_rotation(np.array(getattr(self, name), dtype=np.float64), name)
            value = value.copy()
            value.setflags(write=False)
            object.__setattr__(self, name, value)


def _orthonormalize(R: Array) -> Array:
    """One Newton-Schulz polar step: removes the rounding drift of products of rotations (a full
    SVD projection is not needed for matrices already orthonormal to ~1e-15)."""
    return R @ (1.5 * np.eye(3) - 0.5 * (R.T @ R))


def _trusted(state: NominalState, **changes: Array) -> NominalState:
    """``state`` with ``changes`` applied, skipping validation (the filter's own finite results)."""
    out = object.__new__(NominalState)
    for f in fields(NominalState):
        value = changes.get(f.name, getattr(state, f.name))
        value.setflags(write=False)
        object.__setattr__(out, f.name, value)
    return out


@dataclass(frozen=True)
class EskfConfig:
    """Filter settings.

    Attributes:
        max_dt: longest IMU interval the filter integrates [s]; a longer gap raises
            ``TimestampError`` (dead-reckoning across a dropout would be silently wrong).
        symmetry_tol: relative asymmetry of ``P`` above which it is rejected.
    """

    max_dt: float = 0.1
    symmetry_tol: float = 1e-9

    def __post_init__(self) -> None:
        if not (np.isfinite(self.max_dt) and self.max_dt > 0):
            raise ConfigError(f"max_dt must be a finite number > 0 [s], got {self.max_dt!r}")
        if not (np.isfinite(self.symmetry_tol) and self.symmetry_tol >= 0):
            raise ConfigError(f"symmetry_tol must be >= 0, got {self.symmetry_tol!r}")


@dataclass(frozen=True)
class UpdateResult:
    """Outcome of one update.

    Attributes:
        innovation: measured minus predicted, (m,).
        S: innovation covariance, (m, m).
        nis: normalised innovation squared ``yᵀ S⁻¹ y``.
    """

    innovation: Array
    S: Array
    nis: float


@dataclass(frozen=True)
class TransitionBlocks:
    """Non-identity blocks of ``F`` and ``G`` of one prediction step, batched over leading dims.

    With ``Φ = Exp(φ)``, ``φ = ω̄ dt``, ``J = J_r(φ)``, ``R1 = R Φ``, ``A0 = -R [f0]×``,
    ``M1 = -R1 [f1]× Φᵀ``, ``N1 = -R1 [f1]× J dt`` (``f``, ``ω`` bias-corrected)::

        F[r, v]  = dt I    F[r, θ] = dt² (A0/3 + M1/6)   F[r, b_f] = -dt² (R/3 + R1/6)   F[r, b_ω] = -dt² N1/6
                           F[v, θ] = dt (A0 + M1)/2      F[v, b_f] = -dt (R + R1)/2      F[v, b_ω] = -dt N1/2
                           F[θ, θ] = Φᵀ                                                  F[θ, b_ω] = -J dt

    ``G`` repeats the ``b_f`` columns for ``η_f`` and the ``b_ω`` columns for ``η_ω`` and has
    identities for the bias increments.

    Attributes:
        top: rows ``δr, δv, δθ`` of ``F`` over columns ``δr .. δb_ω``, (..., 9, 15).
        R1: orientation after the step, (..., 3, 3).
    """

    top: Array
    R1: Array


# The constant part of TransitionBlocks.top: identities over δr, δv and zeros.
_TOP_CONSTANT = np.hstack([np.eye(9, 6), np.zeros((9, 9))])


def transition_blocks(
    R: Array,
    f0: Array,
    w0: Array,
    f1: Array,
    w1: Array,
    dt: Array,
    *,
    Phi: Array | None = None,
) -> TransitionBlocks:
    """The non-identity part of ``F`` (see :class:`TransitionBlocks`), batched.

    Args:
        R: orientation ``R_WI`` at the step start, (..., 3, 3).
        f0, f1: bias-corrected specific force at both ends, (..., 3) [m/s^2].
        w0, w1: bias-corrected body rate at both ends, (..., 3) [rad/s].
        dt: step length, (...,) [s].
        Phi: ``Exp(φ)`` with ``φ = (w0 + w1) dt / 2`` when the caller already has it, (..., 3, 3).
    """
    dt = np.asarray(dt, dtype=np.float64)
    d = dt[..., None]
    d1 = d[..., None]
    phi = 0.5 * (w0 + w1) * d
    if Phi is None:
        Phi = so3.exp(phi)
    J = so3.right_jacobian(phi)
    R1 = R @ Phi
    # M1 = -R1 [f1]× Φᵀ = -R [Φ f1]×, so A0 + M1 = -R [f0 + Φ f1]× and 2 A0 + M1 = -R [2 f0 + Φ f1]×.
    g = (Phi @ f1[..., None])[..., 0]
    C = R1 @ so3.skew(f1) @ J  # = -N1 / dt
    top = np.empty((*dt.shape, 9, 15))
    top[...] = _TOP_CONSTANT  # identities and zeros; then the dt diagonal of F[r, v]
    for i in range(3):
        top[..., i, 3 + i] = dt
    d2 = d1 * d1
    np.matmul(R, so3.skew((2.0 * f0 + g) * (-d * d / 6.0)), out=top[..., 0:3, 6:9])
    np.multiply(2.0 * R + R1, -d2 / 6.0, out=top[..., 0:3, 9:12])
    np.multiply(C, d2 * d1 / 6.0, out=top[..., 0:3, 12:15])
    np.matmul(R, so3.skew((f0 + g) * (-0.5 * d)), out=top[..., 3:6, 6:9])
    np.multiply(R + R1, -0.5 * d1, out=top[..., 3:6, 9:12])
    np.multiply(C, 0.5 * d2, out=top[..., 3:6, 12:15])
    top[..., 6:9, 6:9] = np.swapaxes(Phi, -1, -2)
    np.multiply(J, -d1, out=top[..., 6:9, 12:15])
    return TransitionBlocks(top, R1)


def noise_covariance(noise: ImuNoise, dt: float | Array) -> Array:
    """Diagonal of ``Σ_ε`` for a step of ``dt`` [s], (..., 12): η_f, η_ω, Δb_f, Δb_ω (see module)."""
    dt = np.asarray(dt, dtype=np.float64)[..., None]
    white = np.repeat([noise.accel_density**2, noise.gyro_density**2], 3)
    walk = np.repeat([noise.accel_bias_rw_std**2, noise.gyro_bias_rw_std**2], 3)
    return np.concatenate(np.broadcast_arrays(white / dt, walk * dt), axis=-1)


def transition_matrix(blocks: TransitionBlocks) -> Array:
    """Dense ``F``, (..., 21, 21), from its blocks."""
    shape = blocks.top.shape[:-2]
    F = np.broadcast_to(np.eye(STATE_DIM), (*shape, STATE_DIM, STATE_DIM)).copy()
    F[..., 0:9, 0:15] = blocks.top
    return F


def noise_jacobian(blocks: TransitionBlocks) -> Array:
    """Dense ``G``, (..., 21, 12): columns η_f, η_ω, Δb_f, Δb_ω."""
    shape = blocks.top.shape[:-2]
    G = np.zeros((*shape, STATE_DIM, NOISE_DIM))
    G[..., 0:9, 0:3] = blocks.top[..., :, 9:12]
    G[..., 0:9, 3:6] = blocks.top[..., :, 12:15]
    G[..., 9:12, 6:9] = np.eye(3)
    G[..., 12:15, 9:12] = np.eye(3)
    return G


def _finite_vector(x: ArrayLike, name: str) -> Array:
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape != (3,):
        raise InputError(f"{name} must have shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} = {arr.tolist()} (expected finite)")
    return arr


class ESKF:
    """Error-state Kalman filter (see the module docstring for the model).

    Args:
        state: initial nominal state.
        P: initial error-state covariance, (21, 21), symmetric positive definite.
        noise: IMU noise parameters.
        config: filter settings.
        imu0: the IMU reading ``(accel (3,), gyro (3,))`` at the initial time; when omitted the first
            :meth:`predict` holds its reading constant over its interval.
        t0: initial time [s] (used by :meth:`predict_to`).
    """

    def __init__(
        self,
        state: NominalState,
        P: ArrayLike,
        noise: ImuNoise,
        config: EskfConfig | None = None,
        *,
        imu0: tuple[ArrayLike, ArrayLike] | None = None,
        t0: float = 0.0,
    ) -> None:
        self.config = EskfConfig() if config is None else config
        self.noise = noise
        self._state = state
        self._P = check_covariance("P", P, STATE_DIM, rtol=self.config.symmetry_tol)
        self._last: tuple[Array, Array] | None = None
        if imu0 is not None:
            self._last = (_finite_vector(imu0[0], "accel"), _finite_vector(imu0[1], "gyro"))
        if not np.isfinite(t0):
            raise NonFiniteError(f"t0 = {t0} (expected finite)")
        self.t = float(t0)

    @property
    def state(self) -> NominalState:
        """The current nominal state."""
        return self._state

    @property
    def P(self) -> Array:
        """A copy of the current error-state covariance, (21, 21)."""
        return self._P.copy()

    def predict_to(self, t: float, accel: ArrayLike, gyro: ArrayLike) -> None:
        """Propagate to time ``t`` [s] with the IMU reading taken at ``t``.

        Raises:
            TimestampError: when ``t`` repeats or goes back from the filter's time, or the gap
                exceeds ``config.max_dt``.
        """
        if not np.isfinite(t):
            raise NonFiniteError(f"IMU timestamp t = {t} (expected finite)")
        dt = float(t) - self.t
        if dt == 0.0:
            raise TimestampError(f"IMU timestamp t = {t:.9f} s repeats the previous one")
        if dt < 0.0:
            raise TimestampError(
                f"IMU timestamp t = {t:.9f} s goes backwards from {self.t:.9f} s by {-dt:.3g} s"
            )
        self.predict(accel, gyro, dt)

    def predict(self, accel: ArrayLike, gyro: ArrayLike, dt: float) -> None:
        """Propagate by ``dt`` [s]; ``accel`` [m/s^2] and ``gyro`` [rad/s] are the raw readings at the
        end of the interval (the previous reading is kept for the start).

        Raises:
            NonFiniteError: for a NaN or inf reading or ``dt``.
            TimestampError: for ``dt <= 0`` or ``dt > config.max_dt``.
        """
        f1 = _finite_vector(accel, "accel")
        w1 = _finite_vector(gyro, "gyro")
        if not np.isfinite(dt):
            raise NonFiniteError(f"dt = {dt} (expected finite)")
        if dt <= 0.0:
            raise TimestampError(f"dt = {dt:.6g} s: IMU timestamps must strictly increase")
        if dt > self.config.max_dt:
            raise TimestampError(
                f"dt = {dt:.6g} s: IMU gap longer than max_dt = {self.config.max_dt:g} s"
            )
        f0, w0 = (f1, w1) if self._last is None else self._last
        self._propagate(f0, w0, f1, w1, dt)
        self._last = (f1, w1)
        self.t += dt

    def bridge_gap(self, t: float, accel: ArrayLike, gyro: ArrayLike) -> float:
        """Cross an IMU dropout (a gap longer than ``config.max_dt``) to time ``t`` [s].

        What happened during the gap is unknown, so the filter does not pretend to know it: one
        prediction step over the whole gap holds the last reading (the motion continues as it was
        measured last) and grows the covariance by the IMU noise over the gap and through the
        error dynamics (``F P Fᵀ + Q(dt)``: velocity random walk ``σ_f² dt / rate``, angle random
        walk, bias uncertainty times the gap), instead of keeping it as if nothing had been
        missed. The reading at ``t`` then starts the next interval.

        Returns:
            The gap's length [s].

        Raises:
            NonFiniteError, TimestampError: a bad reading or a time not after the filter's.
        """
        f1 = _finite_vector(accel, "accel")
        w1 = _finite_vector(gyro, "gyro")
        if not np.isfinite(t):
            raise NonFiniteError(f"IMU timestamp t = {t} (expected finite)")
        dt = float(t) - self.t
        if dt <= 0.0:
            raise TimestampError(f"IMU timestamp t = {t:.9f} s is not after {self.t:.9f} s")
        f0, w0 = (f1, w1) if self._last is None else self._last
        self._propagate(f0, w0, f0, w0, dt)
        self._last = (f1, w1)
        self.t = float(t)
        return dt

    def _propagate(self, f0: Array, w0: Array, f1: Array, w1: Array, dt: float) -> None:
        """Mean and covariance over one step of ``dt`` [s] between raw readings 0 and 1."""
        s = self._state
        blocks = transition_blocks(
            s.R, f0 - s.b_f, w0 - s.b_w, f1 - s.b_f, w1 - s.b_w, np.asarray(dt)
        )
        F = transition_matrix(blocks)
        G = noise_jacobian(blocks)
        Q = (G * noise_covariance(self.noise, dt)) @ G.T
        P = F @ self._P @ F.T + Q
        r1, v1 = strapdown_translation(s.r, s.v, s.R, blocks.R1, f0 - s.b_f, f1 - s.b_f, dt)
        self._commit(_trusted(s, r=r1, v=v1, R=_orthonormalize(blocks.R1)), P)

    def update(self, sensor: Sensor, measurement: Measurement) -> UpdateResult:
        """Correct with a measurement of ``sensor`` (Joseph form), inject the error and reset.

        Raises:
            SensorError: for a landmark id the sensor does not know.
            EstimationError: when the innovation covariance is not positive definite or the update
                would produce a non-finite state.
        """
        s = self._state
        idx = sensor.select(measurement.ids)
        z_pred, H_all, _ = sensor.model(s.r[None], s.R[None], s.c, s.R_IS)
        H = H_all[0, idx].reshape(-1, STATE_DIM)
        y = (measurement.z - z_pred[0, idx]).reshape(-1)
        noise_var = sensor.noise_var.reshape(-1, sensor.dim)[idx].reshape(-1)
        if y.size == 0:
            return UpdateResult(y, np.zeros((0, 0)), 0.0)
        P = self._P
        PHt = P @ H.T
        S = H @ PHt + np.diag(noise_var)
        try:
            cho = scipy.linalg.cho_factor(S, lower=True)
        except np.linalg.LinAlgError:
            raise EstimationError(
                f"innovation covariance of {y.size} rows is not positive definite"
            ) from None
        K = scipy.linalg.cho_solve(cho, PHt.T).T
        dx = K @ y
        IKH = np.eye(STATE_DIM) - K @ H
        P = IKH @ P @ IKH.T + (K * noise_var) @ K.T
        nis = float(y @ scipy.linalg.cho_solve(cho, y))
        self._inject(dx, P)
        return UpdateResult(y, S, nis)

    def _inject(self, dx: Array, P: Array) -> None:
        """Error injection into the nominal state and the covariance reset (Solà §7.2)."""
        if not np.all(np.isfinite(dx)):
            raise EstimationError(f"update produced a non-finite correction {dx.tolist()}")
        s = self._state
        state = _trusted(
            s,
            r=s.r + dx[0:3],
            v=s.v + dx[3:6],
            R=_orthonormalize(s.R @ so3.exp(dx[6:9])),
            b_f=s.b_f + dx[9:12],
            b_w=s.b_w + dx[12:15],
            c=s.c + dx[15:18],
            R_IS=_orthonormalize(s.R_IS @ so3.exp(dx[18:21])),
        )
        G = np.eye(STATE_DIM)
        G[6:9, 6:9] -= 0.5 * so3.skew(dx[6:9])
        G[18:21, 18:21] -= 0.5 * so3.skew(dx[18:21])
        self._commit(state, G @ P @ G.T)

    def _commit(self, state: NominalState, P: Array) -> None:
        P = 0.5 * (P + P.T)
        if not np.all(np.isfinite(P)):
            raise EstimationError("covariance became non-finite; the filter state is kept")
        self._state = state
        self._P = P


@dataclass(frozen=True)
class StaticInit:
    """Result of :func:`static_initialization`.

    Attributes:
        R: orientation ``R_WI`` with the measured roll and pitch and zero yaw, (3, 3).
        gyro_bias: mean gyroscope reading over the still period, (3,) [rad/s].
        roll: rotation about the IMU x axis [rad].
        pitch: rotation about the IMU y axis [rad].
        accel_mean: mean accelerometer reading, (3,) [m/s^2].
    """

    R: Array
    gyro_bias: Array
    roll: float
    pitch: float
    accel_mean: Array


def static_initialization(
    accel: ArrayLike, gyro: ArrayLike, *, gravity: float = 9.81, tol: float = 1.0
) -> StaticInit:
    """Gravity alignment and initial gyro bias from a still period.

    At rest the accelerometer measures ``Rᵀ (0, 0, g)`` (eq. 3 with ``a = 0``), which fixes roll
    ``atan2(f_y, f_z)`` and pitch ``atan2(-f_x, √(f_y² + f_z²))``; yaw is unobservable and set to
    zero, ``R = R_y(pitch) R_x(roll)``. The gyro bias is the mean gyro reading (eq. 4 with ω = 0).
    The accelerometer bias is confounded with tilt and left to the filter.

    Args:
        accel: accelerometer readings, (N, 3) [m/s^2].
        gyro: gyroscope readings, (N, 3) [rad/s].
        gravity: gravity magnitude [m/s^2].
        tol: allowed difference between ``|mean accel|`` and ``gravity`` [m/s^2].

    Raises:
        NonFiniteError: for a NaN or inf sample.
        InputError: for mismatched shapes or fewer than 2 samples.
        EstimationError: when the mean specific force is not close to gravity (not still, or not
            in m/s^2).
    """
    f = np.asarray(accel, dtype=np.float64)
    w = np.asarray(gyro, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != 3 or f.shape != w.shape or f.shape[0] < 2:
        raise InputError(
            f"accel and gyro must both have shape (N >= 2, 3), got {f.shape} and {w.shape}"
        )
    for name, arr in (("accel", f), ("gyro", w)):
        if not np.all(np.isfinite(arr)):
            k = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
            raise NonFiniteError(f"{name} sample {k} is {arr[k].tolist()} (expected finite)")
    mean = f.mean(axis=0)
    norm = float(np.linalg.norm(mean))
    if abs(norm - gravity) > tol:
        raise EstimationError(
            f"mean specific force |f| = {norm:.4g} m/s^2 differs from gravity {gravity:g} m/s^2 by "
            f"more than {tol:g}: the IMU was not still (or accel is not in m/s^2)"
        )
    roll = float(np.arctan2(mean[1], mean[2]))
    pitch = float(np.arctan2(-mean[0], np.hypot(mean[1], mean[2])))
    R = so3.exp(np.array([0.0, pitch, 0.0])) @ so3.exp(np.array([roll, 0.0, 0.0]))
    return StaticInit(R, w.mean(axis=0), roll, pitch, mean)
