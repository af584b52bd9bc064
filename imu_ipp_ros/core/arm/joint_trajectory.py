"""SE(3) IMU trajectory -> timed UR5 joint motion, with the checks that make it executable.

Per sample: closed-form IK along one branch (:mod:`.ik_path`), joint rates from the IMU Jacobian
(:mod:`.joint_rates`). Between samples the driver follows the quintic joint spline through
(q, qdot, qddot) at both ends (:mod:`~imu_ipp_ros.core.trajectories.hermite`, what
``scaled_joint_trajectory_controller`` does with positions, velocities and accelerations), so the
checks run on that spline at ``substeps`` points per interval: position limits, speed and
acceleration limits, and collisions. Cheap checks run first (ik, joint_limit, jump, singularity, the
spline's joint_limit, velocity / acceleration) and the collision checks, the expensive part, last.

Velocity and acceleration violations are either rejected or removed by uniform time scaling
``t -> s t`` (``qdot / s``, ``qddot / s^2``), which keeps the joint path and the spline's shape.
The result is a :class:`~.joint_motion.JointMotion` on the trajectory's own (absolute) clock.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..checks import Array
from ..errors import InputError
from ..trajectories.hermite import quintic_hermite
from ..trajectories.trajectory import Trajectory
from . import ur_ik
from .config import JointTrajectoryConfig
from .ik_path import imu_poses, joint_positions, start_reference
from .joint_motion import JointMotion
from .joint_rates import joint_rates
from .rejection import REASONS, JointTrajectoryError
from .ur5 import UR5

__all__ = [
    "REASONS",
    "JointTrajectoryError",
    "spline_at",
    "to_joint_trajectories",
    "to_joint_trajectory",
]


def spline_at(
    q: Array, qd: Array, qdd: Array, t: Array, k: NDArray[np.int_], s: Array
) -> tuple[Array, Array, Array]:
    """The quintic joint spline through (q, qdot, qddot) samples, in interval ``k`` at fraction ``s``.

    Args:
        q, qd, qdd: Samples (N, D) [rad], [rad/s], [rad/s^2].
        t: Sample times (N,) [s].
        k: Interval indices in [0, N - 2], any shape (e.g. (M,), or (K, 1) with ``s`` (1, S)).
        s: Fractions in [0, 1] of those intervals, broadcastable with ``k``.

    Returns:
        Positions, velocities, accelerations, each of the broadcast shape of ``k`` and ``s`` + (D,).
    """
    h = t[k + 1] - t[k]
    tau = (s * h)[..., None]
    return quintic_hermite(q[k], qd[k], qdd[k], q[k + 1], qd[k + 1], qdd[k + 1], h[..., None], tau)


def _collision_checkpoints(
    Q: Array, qd: Array, qdd: Array, t: Array, xs: Array, step: float
) -> tuple[Array, Array]:
    """Configurations to collision-check, in time order: keys ``interval + fraction`` (M,), q (M, 6).

    Every sample, plus points on the joint spline of each interval so that consecutive checked
    configurations are at most about ``step`` apart in every joint. An interval's joint travel is
    measured along the spline through its substep points ``xs`` (N - 1, S, 6), so a motion that
    leaves and comes back between two samples is checked too; one where the arm barely moves is not.
    """
    keys = np.arange(len(Q), dtype=np.float64)
    if len(Q) < 2:
        return keys, Q
    path = np.concatenate([Q[:-1, None], xs, Q[1:, None]], axis=1)
    travel = np.abs(np.diff(path, axis=1)).sum(axis=1).max(axis=1)
    m = np.maximum(np.ceil(travel / step).astype(int) - 1, 0)
    if m.sum() == 0:
        return keys, Q
    k = np.repeat(np.arange(len(m)), m)
    s = (np.arange(int(m.sum())) - np.repeat(np.cumsum(m) - m, m) + 1) / (m[k] + 1)
    x, _, _ = spline_at(Q, qd, qdd, t, k, s)
    all_keys = np.concatenate([keys, k + s])
    order = np.argsort(all_keys, kind="stable")
    return all_keys[order], np.vstack([Q, x])[order]


def _time_scale(ratio_v: float, ratio_a: float, config: JointTrajectoryConfig) -> float:
    """The uniform slow-down that brings both ratios to <= 1, or a rejection."""
    if ratio_v <= 1.0 and ratio_a <= 1.0:
        return 1.0
    reason = "velocity" if ratio_v >= np.sqrt(ratio_a) else "acceleration"
    needed = max(ratio_v, np.sqrt(ratio_a)) * (1.0 + 1e-9)
    detail = f"peak joint speed {ratio_v:.3g}x and acceleration {ratio_a:.3g}x the limits"
    if not config.retime:
        raise JointTrajectoryError(reason, 0, detail)
    if needed > config.max_time_scale:
        raise JointTrajectoryError(
            reason,
            0,
            f"{detail}: needs a {needed:.3g}x slow-down, more than max_time_scale "
            f"{config.max_time_scale:.3g}",
        )
    return float(needed)


def to_joint_trajectory(
    ur5: UR5,
    traj: Trajectory,
    q_start: Array | None = None,
    config: JointTrajectoryConfig | None = None,
) -> JointMotion:
    """Convert an SE(3) IMU trajectory into an executable, checked joint trajectory.

    Args:
        ur5: The arm.
        traj: IMU poses ``p`` (N, 3) [m], ``R`` (N, 3, 3) (``R_WI``) in ``base_link``, with
            ``v``, ``a`` (in W) and ``omega`` (in I) consistent with them.
        q_start: The configuration the arm is in at the first sample (6,) [rad]; ``ur5.home``
            seeds the first IK when ``None`` (then no start jump is checked).
        config: Checks and retiming options (defaults when ``None``).

    Returns:
        The joint motion on the trajectory's clock: it starts at ``traj.t_start`` and, when
        retimed by a factor ``s``, lasts ``s`` times ``traj.duration``.

    Raises:
        JointTrajectoryError: a check failed; ``reason`` says which (one of :data:`REASONS`).
    """
    (out,) = to_joint_trajectories(ur5, [traj], [q_start], config)
    if isinstance(out, JointTrajectoryError):
        raise out
    return out


def to_joint_trajectories(
    ur5: UR5,
    trajs: Sequence[Trajectory],
    q_starts: Sequence[Array | None],
    config: JointTrajectoryConfig | None = None,
) -> list[JointMotion | JointTrajectoryError]:
    """:func:`to_joint_trajectory` of a batch of edges, the closed-form IK of all their samples in
    one vectorized call (the per-call cost of the IK dominates a ~20-sample edge).

    Args:
        ur5: The arm.
        trajs: B IMU trajectories (as for :func:`to_joint_trajectory`).
        q_starts: The B start configurations (6,) [rad] or ``None`` (``home`` seeds the IK).
        config: Checks and retiming options (defaults when ``None``).

    Returns:
        Per edge, the joint motion or the :class:`JointTrajectoryError` it raised; each is
        exactly what :func:`to_joint_trajectory` returns or raises for that edge alone.

    Raises:
        InputError: ``trajs`` and ``q_starts`` differ in length, or a ``q_start`` is not 6 finite
            angles.
    """
    if len(trajs) != len(q_starts):
        raise InputError(
            f"q_starts must give one start per trajectory: {len(q_starts)} for {len(trajs)}"
        )
    cfg = JointTrajectoryConfig() if config is None else config
    if not trajs:
        return []
    refs = [start_reference(ur5, q) for q in q_starts]
    lengths = np.array([len(tr) for tr in trajs])
    ends = np.cumsum(lengths)
    seeds = np.repeat([ref[5] for ref in refs], lengths)
    sols = ur5.ik_branches(np.concatenate([imu_poses(tr) for tr in trajs]), seeds)
    # Stage by stage, each edge leaving at its first failed check (the order of REASONS).
    out: list[JointMotion | JointTrajectoryError | None] = [None] * len(trajs)
    positions: dict[int, Array] = {}
    for e, (tr, q0, ref, b) in enumerate(zip(trajs, q_starts, refs, ends, strict=True)):
        a = b - len(tr)
        part = ur_ik.IKSolutions(sols.q[a:b], sols.valid[a:b], sols.violation[a:b])
        try:
            positions[e] = joint_positions(ur5, tr, q0, ref, cfg, part)
        except JointTrajectoryError as err:
            out[e] = err
    live = list(positions)
    if live:
        rates = joint_rates(
            ur5, [trajs[e] for e in live], [positions[e] for e in live], cfg.singular_cond
        )
        smooth: dict[int, tuple[Array, Array, Array]] = {}
        for e, r in zip(live, rates, strict=True):
            if isinstance(r, JointTrajectoryError):
                out[e] = r
            else:
                smooth[e] = (positions[e], r[0], r[1])
        ok = list(smooth)
        if ok:
            splines = _spline_checks(
                ur5, [trajs[e] for e in ok], [smooth[e] for e in ok], cfg.substeps
            )
            for e, sp in zip(ok, splines, strict=True):
                if isinstance(sp, JointTrajectoryError):
                    out[e] = sp
                    continue
                try:
                    out[e] = _finish(ur5, trajs[e], smooth[e], sp, cfg)
                except JointTrajectoryError as err:
                    out[e] = err
    done = [o for o in out if o is not None]
    assert len(done) == len(trajs)  # every edge left at a check or was finished
    return done


def _spline_checks(
    ur5: UR5,
    trajs: Sequence[Trajectory],
    rates: Sequence[tuple[Array, Array, Array]],
    substeps: int,
) -> list[tuple[Array, float, float] | JointTrajectoryError]:
    """The joint spline of every edge at once: its limits, and the peak speed and acceleration.

    Args:
        ur5: The arm.
        trajs: The edges.
        rates: Per edge ``(Q, qd, qdd)``, each (N, 6).
        substeps: Spline points checked per interval.

    Returns:
        Per edge, the spline points ``xs`` (N - 1, S, 6) and the peak ratios of joint speed and
        acceleration to their limits (over the knots and the spline points), or the
        "joint_limit" error of the first interval whose spline leaves the limits.
    """
    n = np.array([len(tr) for tr in trajs])
    Q, qd, qdd = (np.concatenate([r[j] for r in rates]) for j in range(3))
    t = np.concatenate([tr.t - tr.t[0] for tr in trajs])
    ends = np.cumsum(n)
    k = np.concatenate([np.arange(b - m, b - 1) for b, m in zip(ends, n, strict=True)])
    s = np.arange(1, substeps + 1) / (substeps + 1)
    xs, dxs, ddxs = spline_at(
        Q, qd, qdd, t, k[:, None], s[None, :]
    )  # (K, S, 6), the edges' intervals in order
    outside = np.asarray(((xs < ur5.lower) | (xs > ur5.upper)).any(axis=(1, 2)), dtype=bool)
    v_int = (np.abs(dxs) / ur5.velocity_limit).max(axis=(1, 2), initial=0.0)
    a_int = (np.abs(ddxs) / ur5.acceleration_limit).max(axis=(1, 2), initial=0.0)
    v_knot = (np.abs(qd) / ur5.velocity_limit).max(axis=1)
    a_knot = (np.abs(qdd) / ur5.acceleration_limit).max(axis=1)
    out: list[tuple[Array, float, float] | JointTrajectoryError] = []
    k_end = np.cumsum(n - 1)
    for b, m, kb in zip(ends, n, k_end, strict=True):
        ka = kb - (m - 1)
        if outside[ka:kb].any():
            out.append(JointTrajectoryError(
                "joint_limit", int(np.argmax(outside[ka:kb])),
                "the joint spline leaves the joint limits between samples",
            ))  # fmt: skip
            continue
        # The samples are the spline's knots, so these maxima cover the whole executed motion.
        ratio_v = max(float(v_knot[b - m : b].max()), float(v_int[ka:kb].max(initial=0.0)))
        ratio_a = max(float(a_knot[b - m : b].max()), float(a_int[ka:kb].max(initial=0.0)))
        out.append((xs[ka:kb], ratio_v, ratio_a))
    return out


def _finish(
    ur5: UR5,
    traj: Trajectory,
    rates: tuple[Array, Array, Array],
    spline: tuple[Array, float, float],
    cfg: JointTrajectoryConfig,
) -> JointMotion:
    """The speed and acceleration limits and the collisions along the spline; the trajectory."""
    Q, qd, qdd = rates
    xs, ratio_v, ratio_a = spline
    t = traj.t - traj.t[0]
    scale = _time_scale(ratio_v, ratio_a, cfg)
    keys, checkpoints = _collision_checkpoints(Q, qd, qdd, t, xs, cfg.collision_step)
    hit = ur5.first_collision(checkpoints)
    if hit is not None:
        q = checkpoints[hit]
        raise JointTrajectoryError(
            "collision", int(keys[hit]), f"{ur5.colliding_pairs(q)} at q = {q.round(4).tolist()}"
        )
    return JointMotion(traj.t[0] + t * scale, Q, qd / scale, qdd / scale**2)
