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
from ..trajectories.trajectory import Trajectory
from .config import JointTrajectoryConfig
from .edge_batch import EdgeBatch
from .ik_path import imu_poses, joint_paths, start_references
from .joint_motion import JointMotion
from .joint_rates import joint_rates
from .rejection import REASONS, JointTrajectoryError
from .spline_kernels import collision_checkpoints, spline_limits
from .ur5 import UR5

__all__ = [
    "REASONS",
    "JointTrajectoryError",
    "to_joint_trajectories",
    "to_joint_trajectory",
]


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
    refs = start_references(ur5, q_starts)
    batch = EdgeBatch.of([len(tr) for tr in trajs])
    P, R = np.concatenate([tr.p for tr in trajs]), np.concatenate([tr.R for tr in trajs])
    sols = ur5.ik_branches(imu_poses(P, R), np.repeat(refs[:, 5], batch.lengths))
    # Stage by stage, each edge leaving at its first failed check (the order of REASONS).
    out: list[JointMotion | JointTrajectoryError | None] = [None] * len(trajs)
    positions: dict[int, Array] = {}
    for e, path in enumerate(joint_paths(ur5, P, R, q_starts, refs, cfg, sols, batch)):
        if isinstance(path, JointTrajectoryError):
            out[e] = path
        else:
            positions[e] = path
    live = list(positions)
    smooth: dict[int, tuple[Array, Array, Array]] = {}
    if live:
        rates = joint_rates(
            ur5, [trajs[e] for e in live], [positions[e] for e in live], cfg.singular_cond
        )
        for e, r in zip(live, rates, strict=True):
            if isinstance(r, JointTrajectoryError):
                out[e] = r
            else:
                smooth[e] = (positions[e], r[0], r[1])
    ok = list(smooth)
    timed: dict[int, tuple[Array, float]] = {}
    if ok:
        splines = _spline_checks(
            ur5, [trajs[e] for e in ok], [smooth[e] for e in ok], batch.lengths[ok], cfg.substeps
        )
        for e, sp in zip(ok, splines, strict=True):
            try:
                if isinstance(sp, JointTrajectoryError):
                    raise sp
                timed[e] = (sp[0], _time_scale(sp[1], sp[2], cfg))
            except JointTrajectoryError as err:
                out[e] = err
    if timed:
        motions = _collision_free(ur5, trajs, batch.lengths, smooth, timed, cfg)
        for e, motion in zip(timed, motions, strict=True):
            out[e] = motion
    done = [o for o in out if o is not None]
    assert len(done) == len(trajs)  # every edge left at a check or was finished
    return done


def _spline_checks(
    ur5: UR5,
    trajs: Sequence[Trajectory],
    rates: Sequence[tuple[Array, Array, Array]],
    lengths: NDArray[np.int_],
    substeps: int,
) -> list[tuple[Array, float, float] | JointTrajectoryError]:
    """The joint spline of every edge at once: its limits, and the peak speed and acceleration.

    Args:
        ur5: The arm.
        trajs: The edges.
        rates: Per edge ``(Q, qd, qdd)``, each (N, 6).
        lengths: Their sample counts N.
        substeps: Spline points checked per interval.

    Returns:
        Per edge, the spline points ``xs`` (N - 1, S, 6) and the peak ratios of joint speed and
        acceleration to their limits (over the knots and the spline points), or the
        "joint_limit" error of the first interval whose spline leaves the limits.
    """
    samples = EdgeBatch.of(lengths)
    intervals = EdgeBatch.of(samples.lengths - 1)
    Q, qd, qdd = (np.concatenate([r[j] for r in rates]) for j in range(3))
    t = np.concatenate([tr.t - tr.t[0] for tr in trajs])
    # The samples are the spline's knots, so the peak ratios cover the whole executed motion.
    xs, outside, ratio_v, ratio_a = spline_limits(
        Q, qd, qdd, t, samples.starts, samples.lengths, substeps,
        ur5.lower, ur5.upper, ur5.velocity_limit, ur5.acceleration_limit,
    )  # fmt: skip
    ratios = (ratio_v.tolist(), ratio_a.tolist())
    out: list[tuple[Array, float, float] | JointTrajectoryError] = []
    for e, (ka, m) in enumerate(zip(intervals.starts, intervals.lengths, strict=True)):
        if outside[e] < m:
            out.append(JointTrajectoryError(
                "joint_limit", int(outside[e]),
                "the joint spline leaves the joint limits between samples",
            ))  # fmt: skip
        else:
            out.append((xs[ka : ka + m], ratios[0][e], ratios[1][e]))
    return out


def _collision_free(
    ur5: UR5,
    trajs: Sequence[Trajectory],
    lengths: NDArray[np.int_],
    smooth: dict[int, tuple[Array, Array, Array]],
    timed: dict[int, tuple[Array, float]],
    cfg: JointTrajectoryConfig,
) -> list[JointMotion | JointTrajectoryError]:
    """The collision checks along the splines of the edges in ``timed`` (their spline points and
    time scales), all checkpoints through one broad phase; per edge its motion or the error
    (``lengths``: the sample counts of all edges)."""
    edges = list(timed)
    batch = EdgeBatch.of(lengths[edges])
    Q, qd, qdd = (np.concatenate([smooth[e][i] for e in edges]) for i in range(3))
    t = np.concatenate([trajs[e].t - trajs[e].t[0] for e in edges])
    xs = np.concatenate([timed[e][0] for e in edges])
    points, index, starts = collision_checkpoints(
        Q, qd, qdd, t, xs, batch.starts, batch.lengths, cfg.collision_step
    )
    out: list[JointMotion | JointTrajectoryError] = []
    hits = ur5.first_collisions(points, starts)
    for e, a, n, c0, hit in zip(edges, batch.starts.tolist(), batch.lengths.tolist(),
                                starts.tolist(), hits, strict=True):  # fmt: skip
        if hit is not None:
            q = points[c0 + hit]
            out.append(JointTrajectoryError(
                "collision", int(index[c0 + hit]),
                f"{ur5.colliding_pairs(q)} at q = {q.round(4).tolist()}",
            ))  # fmt: skip
            continue
        scale = timed[e][1]
        # Finite by construction: IK positions, rates from well-conditioned Jacobians; Q, qd,
        # qdd and t are this function's own arrays, so the motion may keep views of them.
        out.append(JointMotion.from_checked(trajs[e].t[0] + t[a : a + n] * scale, Q[a : a + n],
                                            qd[a : a + n] / scale, qdd[a : a + n] / scale**2))  # fmt: skip
    return out
