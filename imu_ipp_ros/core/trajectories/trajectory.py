"""The one trajectory type shared by the connectors, the IMU simulator, the forecast and the planners.

A :class:`Trajectory` is a sampled, immutable 6-DoF kinematic trajectory of the IMU frame ``I`` in the
world frame ``W`` (z up, gravity ``(0, 0, -9.81)``):

* ``t``      (N,)      sample times [s], strictly increasing
* ``p``      (N, 3)    position of I in W [m]
* ``v``      (N, 3)    velocity in W [m/s]
* ``a``      (N, 3)    kinematic acceleration in W [m/s^2] (not the specific force)
* ``R``      (N, 3, 3) orientation ``R_WI`` (maps I-frame vectors to W)
* ``omega``  (N, 3)    angular velocity of I w.r.t. W, expressed in I [rad/s] (what a gyro measures)
* ``p_std``, ``v_std``, ``a_std``: optional (N, 3) standard deviations (the GP posterior's)

Between samples :meth:`Trajectory.evaluate` interpolates with a quintic Hermite spline in position
(matching p, v, a at both samples, so the result is C² and exact for polynomials up to degree 5) and a
cubic Hermite spline in the local rotation vector (matching R and ω at both samples, so orientation
is C¹). That makes a 20 Hz planned trajectory a valid continuous input for a 200 Hz IMU simulation.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import so3
from ..checks import Array
from ..errors import NonFiniteError, TimestampError, TrajectoryError
from .hermite import quintic_hermite

GRAVITY_W = np.array([0.0, 0.0, -9.81])
"""Gravity in the world frame [m/s^2] (W is z-up)."""

# Joints of concatenated segments must meet within this time [s].
_JOINT_TIME_TOL = 1e-9


@dataclass(frozen=True)
class KinematicState:
    """Full kinematic state of the IMU frame at one instant (the planner's node state).

    Attributes:
        p: position in W, (3,) [m].
        v: velocity in W, (3,) [m/s].
        a: kinematic acceleration in W, (3,) [m/s^2].
        R: orientation ``R_WI``, (3, 3).
        omega: angular velocity in I, (3,) [rad/s].
        t: time [s].
    """

    p: Array
    v: Array
    a: Array
    R: Array
    omega: Array
    t: float = 0.0

    def __post_init__(self) -> None:
        for name in ("p", "v", "a", "omega"):
            object.__setattr__(
                self, name, _frozen(getattr(self, name), (3,), 1, name, squeeze=True)
            )
        R = _frozen(self.R, (3, 3), 1, "R", squeeze=True)
        so3.check_rotation(R, "R")
        object.__setattr__(self, "R", R)
        if not np.isfinite(self.t):
            raise NonFiniteError(f"t must be finite, got {self.t}")
        object.__setattr__(self, "t", float(self.t))

    @staticmethod
    def at_rest(p: ArrayLike, R: ArrayLike | None = None, t: float = 0.0) -> KinematicState:
        """A still IMU at ``p`` with orientation ``R`` (identity when omitted)."""
        zeros = np.zeros(3)
        rotation = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
        return KinematicState(np.asarray(p, dtype=np.float64), zeros, zeros, rotation, zeros, t)


class ContinuousTrajectory(Protocol):
    """Anything that can be evaluated at arbitrary times inside ``[t_start, t_end]``."""

    @property
    def t_start(self) -> float: ...

    @property
    def t_end(self) -> float: ...

    def evaluate(self, times: ArrayLike) -> Trajectory: ...


def _checked_times(t: ArrayLike) -> Array:
    """Sample times as a read-only float64 copy (N,) after checking they are finite, N ≥ 1 and
    strictly increasing [s]."""
    t = np.array(t, dtype=np.float64, copy=True).reshape(-1)
    if t.size < 1:
        raise TrajectoryError("a trajectory needs at least one sample, got 0")
    if not np.all(np.isfinite(t)):
        raise NonFiniteError("trajectory times contain NaN or inf")
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise TimestampError(
            f"trajectory times must be strictly increasing: t[{k}] = {t[k]:.9g} s, "
            f"t[{k + 1}] = {t[k + 1]:.9g} s"
        )
    t.setflags(write=False)
    return t


def _frozen(
    x: ArrayLike, shape_tail: tuple[int, ...], n: int, name: str, *, squeeze: bool = False
) -> Array:
    """A read-only float64 copy of ``x`` after checking its shape and finiteness."""
    arr = np.array(x, dtype=np.float64, copy=True)
    expected = shape_tail if squeeze else (n, *shape_tail)
    if arr.shape != expected:
        raise TrajectoryError(f"{name} must have shape {expected}, got {arr.shape}")
    if squeeze:
        arr = arr[None]
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero((~np.isfinite(arr.reshape(n, -1))).any(axis=1))[0])
        raise NonFiniteError(f"{name} has a NaN or inf at sample {bad}")
    if squeeze:
        arr = arr[0]
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Trajectory:
    """Sampled 6-DoF trajectory of the IMU frame; see the module docstring for fields and units."""

    t: Array
    p: Array
    v: Array
    a: Array
    R: Array
    omega: Array
    p_std: Array | None = field(default=None)
    v_std: Array | None = field(default=None)
    a_std: Array | None = field(default=None)

    def __post_init__(self) -> None:
        t = _checked_times(self.t)
        n = t.size
        object.__setattr__(self, "t", t)
        for name in ("p", "v", "a", "omega"):
            object.__setattr__(self, name, _frozen(getattr(self, name), (3,), n, name))
        R = _frozen(self.R, (3, 3), n, "R")
        so3.check_rotation(R, "R", tol=1e-6)
        object.__setattr__(self, "R", R)
        for name in ("p_std", "v_std", "a_std"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _frozen(value, (3,), n, name))

    # -- basic properties -------------------------------------------------------------------
    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def t_start(self) -> float:
        return float(self.t[0])

    @property
    def t_end(self) -> float:
        return float(self.t[-1])

    @property
    def duration(self) -> float:
        """``t_end - t_start`` [s]."""
        return float(self.t[-1] - self.t[0])

    def specific_force(self) -> Array:
        """Noise- and bias-free accelerometer reading ``R_WIᵀ (a - g)`` in I, (N, 3) [m/s^2] (eq. 3)."""
        return np.einsum("nji,nj->ni", self.R, self.a - GRAVITY_W)

    def state_at(self, index: int) -> KinematicState:
        """The full kinematic state at sample ``index`` (negative indices count from the end)."""
        i = int(index)
        # The samples were validated with the trajectory (same checks): read-only views, no copy.
        state = object.__new__(KinematicState)
        for name in ("p", "v", "a", "R", "omega"):
            object.__setattr__(state, name, getattr(self, name)[i])
        object.__setattr__(state, "t", float(self.t[i]))
        return state

    @property
    def final_state(self) -> KinematicState:
        """The kinematic state at the last sample: where the next segment must start."""
        return self.state_at(-1)

    def shifted(self, dt: float) -> Trajectory:
        """The same trajectory with every time shifted by ``dt`` [s] (only the new times are
        checked: the samples were validated with this trajectory)."""
        t = self.t + float(dt)
        # Shifting is monotone, so finite ends mean finite times; only rounding (a dt that dwarfs
        # the spacing) can merge neighbours. The full check runs (and names the defect) only then.
        if not (np.isfinite(t[0]) and np.isfinite(t[-1]) and (t.size == 1 or np.diff(t).min() > 0)):
            t = _checked_times(t)
        t.setflags(write=False)
        out = object.__new__(Trajectory)
        for name in ("p", "v", "a", "R", "omega", "p_std", "v_std", "a_std"):
            out.__dict__[name] = getattr(self, name)  # the frozen fields, without __setattr__
        out.__dict__["t"] = t
        return out

    # -- interpolation ----------------------------------------------------------------------
    def evaluate(self, times: ArrayLike) -> Trajectory:
        """Interpolate at ``times`` (inside ``[t_start, t_end]``): quintic Hermite in p, cubic in R.

        The optional standard deviations are interpolated linearly.

        Raises:
            TrajectoryError: when a time lies outside the trajectory (by more than 1e-9 s).
        """
        tq = np.asarray(times, dtype=np.float64).reshape(-1)
        if tq.size == 0:
            raise TrajectoryError("evaluate() needs at least one time")
        if not np.all(np.isfinite(tq)):
            raise NonFiniteError("evaluate() times contain NaN or inf")
        lo, hi = self.t_start - _JOINT_TIME_TOL, self.t_end + _JOINT_TIME_TOL
        if tq.min() < lo or tq.max() > hi:
            raise TrajectoryError(
                f"times [{tq.min():.9g}, {tq.max():.9g}] s leave the trajectory's "
                f"[{self.t_start:.9g}, {self.t_end:.9g}] s"
            )
        tq = np.clip(tq, self.t_start, self.t_end)
        if len(self) == 1:
            idx = np.zeros(tq.size, dtype=int)
            return _take(self, idx, tq)
        k = np.clip(np.searchsorted(self.t, tq, side="right") - 1, 0, len(self) - 2)
        h = self.t[k + 1] - self.t[k]
        s = (tq - self.t[k]) / h
        p, v, a = quintic_hermite(
            self.p[k], self.v[k], self.a[k], self.p[k + 1], self.v[k + 1], self.a[k + 1],
            h[:, None], (tq - self.t[k])[:, None],
        )  # fmt: skip
        phi1 = so3.log(np.swapaxes(self.R[k], -1, -2) @ self.R[k + 1])
        d0 = self.omega[k] * h[:, None]
        d1 = np.einsum("nij,nj->ni", so3.right_jacobian_inv(phi1), self.omega[k + 1]) * h[:, None]
        phi, dphi = _cubic_hermite(np.zeros_like(phi1), d0, phi1, d1, s)
        R = self.R[k] @ so3.exp(phi)
        omega = np.einsum("nij,nj->ni", so3.right_jacobian(phi), dphi / h[:, None])
        stds = {}
        for name in ("p_std", "v_std", "a_std"):
            value = getattr(self, name)
            if value is not None:
                stds[name] = value[k] + (value[k + 1] - value[k]) * s[:, None]
        return Trajectory(tq, p, v, a, so3.normalize_rotation(R), omega, **stds)

    def resample(self, rate_hz: float) -> Trajectory:
        """Evaluate on a uniform grid of ``rate_hz`` from ``t_start``; the end sample is kept."""
        if not rate_hz > 0:
            raise TrajectoryError(f"rate_hz must be > 0, got {rate_hz}")
        n = int(np.floor(self.duration * rate_hz + 1e-9))
        times = self.t_start + np.arange(n + 1) / rate_hz
        if self.t_end - times[-1] > _JOINT_TIME_TOL:
            times = np.append(times, self.t_end)
        return self.evaluate(times)

    @staticmethod
    def concatenate(parts: Sequence[Trajectory]) -> Trajectory:
        """Join segments end to start; each joint sample appears once (from the earlier segment).

        Raises:
            TrajectoryError: when a segment does not start where the previous one ended.
        """
        if not parts:
            raise TrajectoryError("concatenate() needs at least one trajectory")
        kept = [parts[0]]
        for prev, nxt in itertools.pairwise(parts):
            gap = nxt.t_start - prev.t_end
            if abs(gap) > 1e-6:
                raise TrajectoryError(
                    f"segment starting at {nxt.t_start:.9g} s does not follow the previous one, "
                    f"which ends at {prev.t_end:.9g} s"
                )
            if len(nxt) > 1:
                kept.append(_take(nxt, np.arange(1, len(nxt)), nxt.t[1:]))
        has_std = {
            name: all(getattr(piece, name) is not None for piece in kept)
            for name in ("p_std", "v_std", "a_std")
        }
        return Trajectory(
            np.concatenate([piece.t for piece in kept]),
            np.concatenate([piece.p for piece in kept]),
            np.concatenate([piece.v for piece in kept]),
            np.concatenate([piece.a for piece in kept]),
            np.concatenate([piece.R for piece in kept]),
            np.concatenate([piece.omega for piece in kept]),
            **{
                name: np.concatenate([getattr(piece, name) for piece in kept])
                for name, ok in has_std.items()
                if ok
            },
        )

    @staticmethod
    def stationary(t: ArrayLike, p: ArrayLike, R: ArrayLike | None = None) -> Trajectory:
        """A still IMU at position ``p`` (3,) with orientation ``R`` (3, 3), sampled at ``t``."""
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        n = t.size
        R = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
        zeros = np.zeros((n, 3))
        return Trajectory(
            t, np.tile(np.asarray(p, float), (n, 1)), zeros, zeros, np.tile(R, (n, 1, 1)), zeros
        )


def _take(traj: Trajectory, idx: NDArray[np.int_], t: Array) -> Trajectory:
    return Trajectory(
        t,
        traj.p[idx],
        traj.v[idx],
        traj.a[idx],
        traj.R[idx],
        traj.omega[idx],
        **{
            name: getattr(traj, name)[idx]
            for name in ("p_std", "v_std", "a_std")
            if getattr(traj, name) is not None
        },
    )


def _cubic_hermite(x0: Array, d0: Array, x1: Array, d1: Array, s: Array) -> tuple[Array, Array]:
    """Cubic Hermite value and s-derivative; ``d0``, ``d1`` are s-derivatives at the ends."""
    S = s[:, None]
    s2, s3 = S**2, S**3
    x = (
        (2 * s3 - 3 * s2 + 1) * x0
        + (s3 - 2 * s2 + S) * d0
        + (-2 * s3 + 3 * s2) * x1
        + (s3 - s2) * d1
    )
    dx = (
        (6 * s2 - 6 * S) * x0
        + (3 * s2 - 4 * S + 1) * d0
        + (-6 * s2 + 6 * S) * x1
        + (3 * s2 - 2 * S) * d1
    )
    return x, dx
