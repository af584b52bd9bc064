"""Error-state Kalman filter over the 21-dim error state (Solà 2017, "Quaternion kinematics for the
error-state Kalman filter", §5-7), with the paper's kinematics (eqs. 5-9).

Nominal state ``x = (r, v, R, b_f, b_w, c, R_IS)`` (``R = R_WI``); error state
``δx = (δr, δv, δθ, δb_f, δb_w, δc, δz)`` (:mod:`.state`) with right perturbations
``R = R̂ Exp(δθ)``, ``R_IS = R̂_IS Exp(δz)``.

Prediction (eq. 15): the strapdown step of the nominal state and ``P = F P Fᵀ + G Σ_ε Gᵀ`` with the
model of :mod:`.transition`. Update (eq. 16, Joseph form) with any :class:`sensors.Sensor`, then
error injection and the reset Jacobian ``G_reset = diag(I, I, I - ½[δθ]×, I, I, I, I - ½[δz]×)``
(Solà eq. 287). The filter starts from :func:`.static_init.static_initialization` or a known state.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field, fields

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg.lapack import dpotrf as _potrf
from scipy.linalg.lapack import dpotrs as _potrs

from .. import so3
from ..checks import Array, check_array, check_covariance
from ..errors import (
    ConfigError,
    EstimationError,
    InputError,
    NonFiniteError,
    TimestampError,
)
from .imu import ImuNoise, strapdown_translation
from .sensors import Measurement, Sensor
from .state import (
    ACCEL_BIAS,
    ATTITUDE,
    EXTRINSIC_POSITION,
    EXTRINSIC_ROTATION,
    GYRO_BIAS,
    POSITION,
    STATE_DIM,
    VELOCITY,
)
from .transition import (
    RateTerms,
    attitude_blocks,
    noise_covariance,
    noise_jacobian,
    rate_terms,
    transition_matrix,
)

# Steps whose orientation-independent terms predict_each computes at once: a range update every
# few steps changes the biases and discards the rest, so a longer window mostly wastes work.
_RATE_WINDOW = 8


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
            value = check_array(f"state.{name}", getattr(self, name), (3,))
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


def _same_biases(a: NominalState | None, b: NominalState) -> bool:
    """Whether ``b`` has ``a``'s bias arrays: a prediction keeps them, an update replaces them."""
    return a is not None and a.b_f is b.b_f and a.b_w is b.b_w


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
            self._last = (check_array("accel", imu0[0], (3,)), check_array("gyro", imu0[1], (3,)))
        if not np.isfinite(t0):
            raise NonFiniteError(f"t0 = {t0} (expected finite)")
        self.t = float(t0)
        self._noise_key: tuple[ImuNoise, float] | None = None
        self._noise_diag = np.zeros(0)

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
        f1 = check_array("accel", accel, (3,))
        w1 = check_array("gyro", gyro, (3,))
        self._check_dt(dt)
        f0, w0 = (f1, w1) if self._last is None else self._last
        self._step(f0, w0, f1, w1, dt)
        self._last = (f1, w1)
        self.t += dt

    def predict_each(self, accel: ArrayLike, gyro: ArrayLike, dt: float) -> Iterator[int]:
        """Propagate through the raw readings ``accel[j]``, ``gyro[j]``, (n, 3) each, taken ``dt``
        [s] apart, one step per iteration, yielding ``j`` after step ``j``: the caller records or
        updates between steps.

        The same, to the bit, as :meth:`predict` on each reading in turn, at a fraction of its
        per-call cost: the readings are checked once, and the orientation-independent part of the
        steps (:func:`.transition.rate_terms`) is computed for several steps at once from the
        biases of the moment. An update between steps changes the biases; the terms of the
        following steps are then computed again.

        Raises:
            InputError, NonFiniteError, TimestampError: as :meth:`predict`, before any step.
        """
        f = check_array("accel", accel)
        w = check_array("gyro", gyro)
        if f.ndim != 2 or f.shape[1:] != (3,) or w.shape != f.shape:
            raise InputError(
                f"accel and gyro must both have shape (n, 3), got {f.shape} and {w.shape}"
            )
        self._check_dt(dt)
        # The window: its first step, its terms, its forces and the state whose biases they used.
        start, terms, fs, made_with = 0, None, np.zeros((0, 3)), None
        for j in range(len(f)):
            s = self._state
            if terms is None or j - start >= _RATE_WINDOW or not _same_biases(made_with, s):
                # fs[i], fs[i + 1]: the bias-corrected forces at the ends of step start + i.
                start, stop, made_with = j, min(j + _RATE_WINDOW, len(f)), s
                f0, w0 = (f[j], w[j]) if self._last is None else self._last
                fs = np.concatenate([f0[None], f[j:stop]]) - s.b_f
                ws = np.concatenate([w0[None], w[j:stop]]) - s.b_w
                dts = np.full(stop - j, dt, dtype=np.float64)
                terms = rate_terms(fs[:-1], ws[:-1], fs[1:], ws[1:], dts)
            i = j - start
            self._propagate(terms[i], fs[i], fs[i + 1], dt)
            self._last = (f[j], w[j])
            self.t += dt
            yield j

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
        f1 = check_array("accel", accel, (3,))
        w1 = check_array("gyro", gyro, (3,))
        if not np.isfinite(t):
            raise NonFiniteError(f"IMU timestamp t = {t} (expected finite)")
        dt = float(t) - self.t
        if dt <= 0.0:
            raise TimestampError(f"IMU timestamp t = {t:.9f} s is not after {self.t:.9f} s")
        f0, w0 = (f1, w1) if self._last is None else self._last
        self._step(f0, w0, f0, w0, dt)
        self._last = (f1, w1)
        self.t = float(t)
        return dt

    def _check_dt(self, dt: float) -> None:
        if not np.isfinite(dt):
            raise NonFiniteError(f"dt = {dt} (expected finite)")
        if dt <= 0.0:
            raise TimestampError(f"dt = {dt:.6g} s: IMU timestamps must strictly increase")
        if dt > self.config.max_dt:
            raise TimestampError(
                f"dt = {dt:.6g} s: IMU gap longer than max_dt = {self.config.max_dt:g} s"
            )

    def _noise_diagonal(self, dt: float) -> Array:
        """:func:`.transition.noise_covariance` of a step of ``dt``, kept while ``dt`` and the noise
        stay the same (a steady IMU rate computes it once)."""
        key = (self.noise, float(dt))
        if self._noise_key != key:
            self._noise_key, self._noise_diag = key, noise_covariance(self.noise, dt)
        return self._noise_diag

    def _step(self, f0: Array, w0: Array, f1: Array, w1: Array, dt: float) -> None:
        """One step of ``dt`` [s] between raw readings 0 and 1, corrected by the current biases."""
        s = self._state
        f0c, f1c = f0 - s.b_f, f1 - s.b_f
        self._propagate(rate_terms(f0c, w0 - s.b_w, f1c, w1 - s.b_w, np.asarray(dt)), f0c, f1c, dt)

    def _propagate(self, terms: RateTerms, f0: Array, f1: Array, dt: float) -> None:
        """Mean and covariance over one step of ``dt`` [s] with its :class:`RateTerms` and the
        bias-corrected specific forces ``f0``, ``f1`` at its ends."""
        s = self._state
        blocks = attitude_blocks(s.R, terms)
        F = transition_matrix(blocks)
        G = noise_jacobian(blocks)
        Q = (G * self._noise_diagonal(dt)) @ G.T
        P = F @ self._P @ F.T + Q
        r1, v1 = strapdown_translation(s.r, s.v, s.R, blocks.R1, f0, f1, dt)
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
        # LAPACK's Cholesky directly: what scipy.linalg.cho_factor / cho_solve call, without their
        # per-call checks (S is finite: P and the model are), a third of an update's time.
        L, info = _potrf(S, lower=1, clean=0)
        if info != 0:
            raise EstimationError(
                f"innovation covariance of {y.size} rows is not positive definite"
            )
        K = _potrs(L, PHt.T, lower=1)[0].T
        dx = K @ y
        IKH = np.eye(STATE_DIM) - K @ H
        P = IKH @ P @ IKH.T + (K * noise_var) @ K.T
        nis = float(y @ _potrs(L, y, lower=1)[0])
        self._inject(dx, P)
        return UpdateResult(y, S, nis)

    def _inject(self, dx: Array, P: Array) -> None:
        """Error injection into the nominal state and the covariance reset (Solà §7.2)."""
        if not np.all(np.isfinite(dx)):
            raise EstimationError(f"update produced a non-finite correction {dx.tolist()}")
        s = self._state
        rotations = np.stack([dx[ATTITUDE], dx[EXTRINSIC_ROTATION]])  # both in one call each
        exps = so3.exp(rotations)
        skews = so3.skew(rotations)
        state = _trusted(
            s,
            r=s.r + dx[POSITION],
            v=s.v + dx[VELOCITY],
            R=_orthonormalize(s.R @ exps[0]),
            b_f=s.b_f + dx[ACCEL_BIAS],
            b_w=s.b_w + dx[GYRO_BIAS],
            c=s.c + dx[EXTRINSIC_POSITION],
            R_IS=_orthonormalize(s.R_IS @ exps[1]),
        )
        G = np.eye(STATE_DIM)
        G[ATTITUDE, ATTITUDE] -= 0.5 * skews[0]
        G[EXTRINSIC_ROTATION, EXTRINSIC_ROTATION] -= 0.5 * skews[1]
        self._commit(state, G @ P @ G.T)

    def _commit(self, state: NominalState, P: Array) -> None:
        P = 0.5 * (P + P.T)
        if not np.all(np.isfinite(P)):
            raise EstimationError("covariance became non-finite; the filter state is kept")
        self._state = state
        self._P = P
