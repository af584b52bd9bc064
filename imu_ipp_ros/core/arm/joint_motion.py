"""Timed joint trajectories as the UR driver executes them: interpolation, stitching, safety check.

A :class:`JointMotion` is the package's one joint-trajectory type: the content of a
``trajectory_msgs/JointTrajectory`` with absolute times, waypoints ``t (N,)`` [s],
``q, qd, qdd (N, J)`` [rad, rad/s, rad/s^2] (what :func:`~.joint_trajectory.to_joint_trajectory`
returns, on the SE(3) trajectory's clock). Between two waypoints the ros2_control joint trajectory
controller (which the UR driver's ``scaled_joint_trajectory_controller`` is) follows the quintic
that matches position, velocity and acceleration at both ends
(:mod:`~imu_ipp_ros.core.trajectories.hermite`); :meth:`JointMotion.evaluate` does the same,
batched, and holds the last waypoint (at rest) after the end, as the controller does.

:func:`check_motion` is the planner's last gate before publishing: an independent check of the
waypoints *and* of the interpolated motion between them (the quintic can overshoot a limit that every
waypoint respects) against joint, velocity and acceleration limits and collisions. It does not trust
whatever produced the motion.

:func:`imu_motion` turns an executed joint motion into the IMU-frame :class:`~.trajectory.Trajectory`
through the arm's kinematics: ``T_WI = fk(q)``, ``[v; ω_W] = J(q) q̇``,
``[a; α] = J(q) q̈ + J̇(q, q̇) q̇`` (classical accelerations), ``ω = R_WIᵀ ω_W``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import so3
from ..checks import Array
from ..errors import InputError, NonFiniteError, TimestampError
from ..trajectories.hermite import quintic_coefficients, quintic_hermite
from ..trajectories.trajectory import Trajectory

__all__ = [
    "JointMotion",
    "KinematicArm",
    "check_motion",
    "critical_times",
    "imu_motion",
]


class KinematicArm(Protocol):
    """What :func:`imu_motion` needs from an arm model (``core.arm.ur5.UR5`` has it)."""

    def fk(self, q: ArrayLike) -> Array: ...

    def jacobian(self, q: ArrayLike) -> Array: ...

    def acceleration_drift(self, q: ArrayLike, qdot: ArrayLike) -> Array: ...


def _array(name: str, x: ArrayLike, shape: tuple[int, ...]) -> Array:
    arr = np.array(x, dtype=np.float64, copy=True)
    if arr.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} holds NaN or inf")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class JointMotion:
    """Timed joint waypoints with absolute times (see the module docstring).

    Attributes:
        t: Waypoint times, (N,) [s], strictly increasing, N >= 1.
        q: Positions, (N, J) [rad].
        qd: Velocities, (N, J) [rad/s].
        qdd: Accelerations, (N, J) [rad/s^2].
    """

    t: Array
    q: Array
    qd: Array
    qdd: Array

    def __post_init__(self) -> None:
        t = _array("joint motion t", np.reshape(self.t, -1), (np.size(self.t),))
        if t.size < 1:
            raise InputError("a joint motion needs at least one waypoint")
        dt = np.diff(t)
        if np.any(dt <= 0):
            k = int(np.argmax(dt <= 0))
            raise TimestampError(
                f"joint motion times must strictly increase: t[{k}] = {t[k]:.9g} s, "
                f"t[{k + 1}] = {t[k + 1]:.9g} s"
            )
        q = np.asarray(self.q, dtype=np.float64)
        shape = (t.size, q.shape[-1] if q.ndim == 2 else -1)
        object.__setattr__(self, "t", t)
        for name in ("q", "qd", "qdd"):
            object.__setattr__(
                self, name, _array(f"joint motion {name}", getattr(self, name), shape)
            )

    @staticmethod
    def from_checked(t: Array, q: Array, qd: Array, qdd: Array) -> JointMotion:
        """A motion from float64 arrays already known to be valid (finite, strictly increasing
        ``t`` (N,), ``q, qd, qdd`` (N, J)) that the caller hands over: made read-only in place,
        neither checked nor copied again, so the caller must not write them (or their base)
        afterwards.

        For producers that establish those properties themselves (the SE(3) converter builds one
        per accepted edge of a planner batch, where the checks would cost a tenth of the batch).
        """
        motion = object.__new__(JointMotion)
        for name, x in (("t", t), ("q", q), ("qd", qd), ("qdd", qdd)):
            arr = np.asarray(x, dtype=np.float64)
            arr.setflags(write=False)
            object.__setattr__(motion, name, arr)
        return motion

    @staticmethod
    def at_rest(t: float, q: ArrayLike) -> JointMotion:
        """A single waypoint holding ``q`` [rad] at time ``t`` [s]."""
        qa = np.asarray(q, dtype=np.float64).reshape(1, -1)
        z = np.zeros_like(qa)
        return JointMotion(np.array([t]), qa, z, z)

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def t_start(self) -> float:
        return float(self.t[0])

    @property
    def t_end(self) -> float:
        return float(self.t[-1])

    def shifted(self, dt: float) -> JointMotion:
        """The same motion ``dt`` [s] later."""
        return JointMotion(self.t + dt, self.q, self.qd, self.qdd)

    def evaluate(self, times: ArrayLike) -> tuple[Array, Array, Array]:
        """``(q, qd, qdd)`` at ``times`` (M,) [s], each (M, J): quintic between waypoints, the
        waypoints' own values at their times, the first waypoint held before the start and the last
        one, at rest, after the end."""
        ts = np.asarray(times, dtype=np.float64).reshape(-1)
        J = self.q.shape[1]
        q = np.empty((ts.size, J))
        qd = np.zeros((ts.size, J))
        qdd = np.zeros((ts.size, J))
        before, after = ts < self.t[0], ts > self.t[-1]
        at_end = ts == self.t[-1]
        q[before] = self.q[0]
        q[after] = self.q[-1]
        q[at_end], qd[at_end], qdd[at_end] = self.q[-1], self.qd[-1], self.qdd[-1]
        inside = ~(before | after | at_end)
        if np.any(inside):
            k = np.clip(np.searchsorted(self.t, ts[inside], side="right") - 1, 0, self.t.size - 2)
            T = (self.t[k + 1] - self.t[k])[:, None]
            tau = (ts[inside] - self.t[k])[:, None]
            ends = (
                self.q[k],
                self.qd[k],
                self.qdd[k],
                self.q[k + 1],
                self.qd[k + 1],
                self.qdd[k + 1],
            )
            q[inside], qd[inside], qdd[inside] = quintic_hermite(*ends, T, tau)
        return q, qd, qdd

    def after(self, t: float) -> JointMotion:
        """The motion from time ``t`` [s] on: the interpolated state at ``t``, then every later
        waypoint (a single waypoint at rest when ``t`` is past the end)."""
        q, qd, qdd = self.evaluate([t])
        keep = self.t > t + 1e-9
        return JointMotion(
            np.concatenate([[t], self.t[keep]]),
            np.concatenate([q, self.q[keep]]),
            np.concatenate([qd, self.qd[keep]]),
            np.concatenate([qdd, self.qdd[keep]]),
        )

    def then(self, other: JointMotion, tol: float = 1e-6) -> JointMotion:
        """This motion followed by ``other``, which must start where (and when) this one ends.

        The seam waypoint takes ``other``'s acceleration: converters that difference the body rate
        give the same instant slightly different accelerations as the last sample of one segment
        and the first of the next. (Whatever is stitched is checked again by :func:`check_motion`.)

        Raises:
            InputError: when ``other`` starts at another time, position or velocity than this
                motion's last waypoint (more than ``tol``).
        """
        gaps = {
            "time [s]": abs(float(other.t[0] - self.t[-1])),
            "position [rad]": float(np.max(np.abs(other.q[0] - self.q[-1]))),
            "velocity [rad/s]": float(np.max(np.abs(other.qd[0] - self.qd[-1]))),
        }
        bad = {k: v for k, v in gaps.items() if v > tol}
        if bad:
            detail = ", ".join(f"{k} {v:.3g}" for k, v in bad.items())
            raise InputError(
                f"cannot stitch: the next motion does not start where the current one ends at "
                f"t = {self.t[-1]:.6f} s ({detail}; tolerance {tol:g})"
            )
        return JointMotion(
            np.concatenate([self.t, other.t[1:]]),
            np.concatenate([self.q, other.q[1:]]),
            np.concatenate([self.qd, other.qd[1:]]),
            np.concatenate([self.qdd[:-1], other.qdd]),
        )


def check_motion(
    motion: JointMotion,
    lower: ArrayLike,
    upper: ArrayLike,
    velocity: ArrayLike,
    acceleration: ArrayLike,
    in_collision: Callable[[Array], bool] | None = None,
    *,
    dense_dt: float = 0.008,
    tol: float = 1e-9,
) -> str | None:
    """Check a joint motion against limits and collisions, at the waypoints and in between.

    Limits are checked exactly: at every waypoint and at every instant where a segment's quintic
    (as :meth:`JointMotion.evaluate`, and the driver, interpolate) has an extremum of position,
    velocity or acceleration (:func:`critical_times`), so no overshoot between waypoints escapes.
    Collisions are checked at the waypoints, those instants and ``≥ 1`` instant per ``dense_dt``
    [s] between waypoints (the driver's 125 Hz by default). The motion must also end at rest.

    Args:
        motion: The motion to check.
        lower, upper: Position limits, (J,) [rad].
        velocity: Speed limits, (J,) [rad/s].
        acceleration: Acceleration limits, (J,) [rad/s^2].
        in_collision: ``q (J,) -> bool``; ``None`` skips the collision check.
        dense_dt: Sampling step between waypoints [s], > 0.
        tol: Slack on every limit (rounding).

    Returns:
        ``None`` when the motion is safe, otherwise a message naming the worst violation of the
        first quantity violated (position, velocity, acceleration, end at rest, collision): the
        joint, the time, the value and the limit.
    """
    if not dense_dt > 0:
        raise InputError(f"dense_dt must be > 0 [s], got {dense_dt}")
    t = motion.t
    inner = [
        t[k] + (t[k + 1] - t[k]) * np.arange(1, n) / n
        for k, n in enumerate(np.maximum(np.ceil(np.diff(t) / dense_dt).astype(int), 2))
    ]
    ts_inner = np.concatenate([np.zeros(0), *inner, critical_times(motion)])
    qi, qdi, qddi = motion.evaluate(ts_inner)
    ts = np.concatenate([t, ts_inner])
    q = np.concatenate([motion.q, qi])
    qd = np.concatenate([motion.qd, qdi])
    qdd = np.concatenate([motion.qdd, qddi])
    checks = (
        ("position", q, np.asarray(lower) - tol, np.asarray(upper) + tol, "rad"),
        ("velocity", qd, -np.asarray(velocity) - tol, np.asarray(velocity) + tol, "rad/s"),
        (
            "acceleration",
            qdd,
            -np.asarray(acceleration) - tol,
            np.asarray(acceleration) + tol,
            "rad/s^2",
        ),
    )
    for name, x, lo, hi, unit in checks:
        excess = np.maximum(lo - x, x - hi)
        if np.any(excess > 0):
            i, j = np.unravel_index(int(np.argmax(excess)), excess.shape)  # the worst violation
            limit = lo[j] if x[i, j] < lo[j] else hi[j]
            return (
                f"{name} limit of joint {j} violated at t = {ts[i]:.4f} s: {x[i, j]:.6g} {unit} "
                f"beyond {limit:.6g} {unit}"
            )
    moving = float(np.max(np.abs(motion.qd[-1])))
    if moving > 1e-6:
        return (
            f"the motion ends in motion at t = {t[-1]:.4f} s (|qd| = {moving:.3g} rad/s): the "
            "driver would stop it abruptly"
        )
    if in_collision is not None:
        order = np.argsort(ts)
        for i in order:
            if in_collision(q[i]):
                return f"collision at t = {ts[i]:.4f} s, q = {np.round(q[i], 4).tolist()} rad"
    return None


def critical_times(motion: JointMotion) -> Array:
    """Instants inside each segment where some joint's position, velocity or acceleration has an
    extremum: the real roots in ``(0, T)`` of the quintic's first, second and third derivatives.

    Returns:
        Absolute times [s], (K,), unsorted.
    """
    t = motion.t
    if t.size < 2:
        return np.zeros(0)
    T = np.diff(t)[:, None]
    m = motion
    c = quintic_coefficients(m.q[:-1], m.qd[:-1], m.qdd[:-1], m.q[1:], m.qd[1:], m.qdd[1:], T)
    derivatives = (
        np.stack([c[1], 2 * c[2], 3 * c[3], 4 * c[4], 5 * c[5]]),
        np.stack([2 * c[2], 6 * c[3], 12 * c[4], 20 * c[5]]),
        np.stack([6 * c[3], 24 * c[4], 60 * c[5]]),
    )
    out = []
    for poly in derivatives:  # (degree + 1, segments, joints), lowest power first
        rows, r = _roots(poly[::-1].reshape(poly.shape[0], -1).T)  # row = segment * joints + joint
        k = rows // poly.shape[2]
        real = (np.abs(r.imag) <= 1e-9 * (1.0 + np.abs(r.real))) & (r.real > 0)
        inside = real & (r.real < T[k, 0])
        out.append(t[k[inside]] + r.real[inside])
    return np.concatenate(out)


def _roots(P: Array) -> tuple[NDArray[np.int_], NDArray[np.complex128]]:
    """The nonzero roots of the polynomials ``P`` (N, d + 1), highest power first, each with its
    row: ``np.roots`` of every row (without its roots at zero), batched. Like ``np.roots``, leading
    and trailing zeros are stripped and the roots are the eigenvalues of the companion matrix of
    what is left, so they are the same numbers; rows of one shape share one LAPACK call. One
    ``np.roots`` per joint, segment and derivative was a twentieth of the demo's CPU."""
    nonzero = P != 0
    live = nonzero.any(axis=1)  # a zero row has no roots
    lead = nonzero.argmax(axis=1)
    trail = nonzero[:, ::-1].argmax(axis=1)
    rows, roots = [np.zeros(0, dtype=np.int_)], [np.zeros(0, dtype=np.complex128)]
    for first, last in {(int(a), int(b)) for a, b in zip(lead[live], trail[live], strict=True)}:
        idx = np.flatnonzero(live & (lead == first) & (trail == last))
        p = P[idx, first : P.shape[1] - last]
        n = p.shape[1] - 1
        if n < 1:
            continue  # a nonzero constant (times a power of t)
        A = np.zeros((idx.size, n, n))
        A[:, 0, :] = -p[:, 1:] / p[:, :1]
        A[:, np.arange(1, n), np.arange(n - 1)] = 1.0
        rows.append(np.repeat(idx, n))
        roots.append(np.linalg.eigvals(A).reshape(-1).astype(np.complex128))
    return np.concatenate(rows), np.concatenate(roots)


def imu_motion(arm: KinematicArm, motion: JointMotion, times: ArrayLike) -> Trajectory:
    """The IMU-frame trajectory of an executed joint motion, sampled at ``times`` (M,) [s].

    Args:
        arm: Kinematics: ``fk`` of the IMU frame, its ``jacobian`` (LOCAL_WORLD_ALIGNED, linear
            then angular) and ``acceleration_drift`` (``J̇ q̇``, classical).
        motion: The joint motion (interpolated as the driver does).
        times: Strictly increasing sample times [s].

    Returns:
        Positions, velocities, classical accelerations in W, ``R_WI`` and ``ω`` in I.
    """
    ts = np.asarray(times, dtype=np.float64).reshape(-1)
    Q, Qd, Qdd = motion.evaluate(ts)
    n = ts.size
    p, v, a, w = (np.empty((n, 3)) for _ in range(4))
    R = np.empty((n, 3, 3))
    for i in range(n):
        T = arm.fk(Q[i])
        J = arm.jacobian(Q[i])
        twist = J @ Qd[i]
        acc = J @ Qdd[i] + arm.acceleration_drift(Q[i], Qd[i])
        p[i], R[i] = T[:3, 3], T[:3, :3]
        v[i], a[i] = twist[:3], acc[:3]
        w[i] = R[i].T @ twist[3:]
    return Trajectory(ts, p, v, a, so3.normalize_rotation(R), w)
