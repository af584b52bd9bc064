"""SE(3) IMU trajectory -> timed UR5 joint trajectory, with the checks that make it executable.

Per sample: closed-form IK, taking the branch nearest the previous sample's configuration (the
first is seeded by ``q_start``). Joint rates come from the IMU Jacobian, not from differencing:

    qdot  = J(q)^-1 [v_W; R omega_I]
    qddot = J(q)^-1 ([a_W; R omegadot_I] - Jdot(q, qdot) qdot)

(``omegadot`` by differencing the sampled body rates). Between samples the driver follows the
quintic joint spline through (q, qdot, qddot) at both ends (what ``scaled_joint_trajectory_controller``
does with positions, velocities and accelerations), so the checks run on that spline at ``substeps``
points per interval: position limits, speed and acceleration limits, and collisions. Cheap checks run
first (ik, joint_limit, jump, singularity, the spline's joint_limit, velocity / acceleration) and the
collision checks, the expensive part, last.

Velocity and acceleration violations are either rejected or removed by uniform time scaling
``t -> s t`` (``qdot / s``, ``qddot / s^2``), which keeps the joint path and the spline's shape.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from imu_ipp_ros.core.errors import InputError, KinematicsError
from imu_ipp_ros.core.trajectories.trajectory import Trajectory

from ..checks import Array
from . import ur_ik
from .config import JointTrajectoryConfig
from .ur5 import UR5
from .ur_ik import wrap_angle

REASONS = ("ik", "joint_limit", "jump", "singularity", "velocity", "acceleration", "collision")
"""Every rejection key, in the order the checks run."""

# Quintic Hermite basis: row i holds the power-series coefficients (s^0..s^5) of the basis function
# multiplying x0, h v0, h^2 a0, x1, h v1, h^2 a1.
_QUINTIC = np.array(
    [
        [1, 0, 0, -10, 15, -6],
        [0, 1, 0, -6, 8, -3],
        [0, 0, 0.5, -1.5, 1.5, -0.5],
        [0, 0, 0, 10, -15, 6],
        [0, 0, 0, -4, 7, -3],
        [0, 0, 0, 0.5, -1, 0.5],
    ],
    dtype=np.float64,
)
_POWERS = np.arange(6)
# Largest entry-wise disagreement between Pinocchio FK of an IK solution and its target pose [m] or
# [-]: the closed form is exact to ~1e-11, but a Trajectory's rotations are only checked to be
# orthonormal within 1e-6, and IK returns the nearest proper rotation.
_IK_CHECK_TOL = 5e-6


class JointTrajectoryError(KinematicsError):
    """A sampled trajectory is not executable; ``reason`` is one of :data:`REASONS`.

    Attributes:
        reason: The failed check's key.
        index: The sample (or interval start) where it failed.
    """

    def __init__(self, reason: str, index: int, message: str) -> None:
        super().__init__(f"{reason} at sample {index}: {message}")
        self.reason = reason
        self.index = index


@dataclass(frozen=True)
class JointTrajectory:
    """A timed joint trajectory for the six UR joints.

    Attributes:
        times: Times from the start, (N,) [s] (``times[0] = 0``).
        positions: Joint angles, (N, 6) [rad].
        velocities: Joint rates, (N, 6) [rad/s].
        accelerations: Joint accelerations, (N, 6) [rad/s^2].
        joint_names: The UR joint names in column order.
        t_start: Time of the source SE(3) trajectory's first sample [s].
        time_scale: Uniform slow-down applied by retiming (1 when none).
    """

    times: Array
    positions: Array
    velocities: Array
    accelerations: Array
    joint_names: tuple[str, ...]
    t_start: float = 0.0
    time_scale: float = 1.0

    def __post_init__(self) -> None:
        n = np.asarray(self.times).shape[0]
        for name in ("times", "positions", "velocities", "accelerations"):
            arr = np.array(getattr(self, name), dtype=np.float64, copy=True)
            expected = (n,) if name == "times" else (n, 6)
            if arr.shape != expected or not np.all(np.isfinite(arr)):
                raise InputError(f"{name} must be finite with shape {expected}, got {arr.shape}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return int(self.times.shape[0])

    @property
    def duration(self) -> float:
        """Length in time [s]."""
        return float(self.times[-1])


def spline_points(
    q: Array, qd: Array, qdd: Array, t: Array, k: NDArray[np.int_], s: Array
) -> tuple[Array, Array, Array]:
    """The quintic Hermite spline through (q, qdot, qddot) samples, in interval ``k`` at fraction ``s``.

    Args:
        q, qd, qdd: Samples (N, D) [rad], [rad/s], [rad/s^2].
        t: Sample times (N,) [s].
        k: Interval indices in [0, N - 2], (M,).
        s: Fractions in [0, 1] of those intervals, (M,).

    Returns:
        Positions, velocities, accelerations, each (M, D).
    """
    h = (t[k + 1] - t[k])[:, None]
    coef = np.stack(
        [q[k], h * qd[k], h**2 * qdd[k], q[k + 1], h * qd[k + 1], h**2 * qdd[k + 1]], axis=1
    )  # (M, 6 basis, D)
    sp = s[:, None] ** _POWERS  # (M, 6 powers)
    dsp = _POWERS * s[:, None] ** np.maximum(_POWERS - 1, 0)
    ddsp = _POWERS * (_POWERS - 1) * s[:, None] ** np.maximum(_POWERS - 2, 0)
    x, dx, ddx = (np.einsum("mp,bp,mbd->md", w, _QUINTIC, coef) for w in (sp, dsp, ddsp))
    return x, dx / h, ddx / h**2


def quintic_spline(
    q: Array, qd: Array, qdd: Array, t: Array, s: Array
) -> tuple[Array, Array, Array]:
    """:func:`spline_points` at the same fractions ``s`` (S,) of every interval; each (N - 1, S, D)."""
    return _spline_at(q, qd, qdd, t, np.arange(len(t) - 1), s)


def _spline_at(
    q: Array, qd: Array, qdd: Array, t: Array, k: NDArray[np.int_], s: Array
) -> tuple[Array, Array, Array]:
    """:func:`quintic_spline` on the intervals ``k`` (K,) only; each (K, S, D)."""
    # The same fractions in every interval: one (S, 6) basis matrix per derivative, applied to all
    # intervals' coefficients by a single matmul (no per-point basis as in spline_points).
    h = (t[k + 1] - t[k])[:, None, None]
    h1 = h[:, 0]
    coef = np.stack([q[k], h1 * qd[k], h1**2 * qdd[k], q[k + 1], h1 * qd[k + 1],
                     h1**2 * qdd[k + 1]], axis=1)  # fmt: skip
    sp = s[:, None] ** _POWERS
    dsp = _POWERS * s[:, None] ** np.maximum(_POWERS - 1, 0)
    ddsp = _POWERS * (_POWERS - 1) * s[:, None] ** np.maximum(_POWERS - 2, 0)
    x, dx, ddx = ((w @ _QUINTIC.T) @ coef for w in (sp, dsp, ddsp))  # (K, S, D) each
    return x, dx / h, ddx / h**2


def _nearest_branch(
    ur5: UR5, q_branches: Array, valid: NDArray[np.bool_], ref: Array, i: int
) -> Array:
    """The valid in-limits branch of one sample nearest ``ref``, in its nearest representation."""
    q, inside = ur5.nearest_representation(q_branches, ref)
    ok = valid & inside
    if not ok.any():
        raise JointTrajectoryError(
            "joint_limit", i, "every IK solution of the pose violates the joint limits"
        )
    dist = np.where(ok, np.linalg.norm(np.where(ok[:, None], q - ref, 0.0), axis=1), np.inf)
    return q[int(np.argmin(dist))]


def _poses(traj: Trajectory) -> Array:
    """The IMU poses of a trajectory as homogeneous matrices, (N, 4, 4)."""
    T = np.zeros((len(traj), 4, 4))
    T[:, :3, :3] = traj.R
    T[:, :3, 3] = traj.p
    T[:, 3, 3] = 1.0
    return T


def _first_off_nearest(ur5: UR5, sols: ur_ik.IKSolutions, Q: Array, branch: int) -> int:
    """The first sample where the followed ``branch`` is not the nearest valid in-limits branch.

    Following one branch index is what choosing, sample by sample, the branch nearest the previous
    configuration gives, until two branches cross (they meet near a singularity and swap labels)
    or the followed one leaves the limits; then the nearest is another index (or another
    representation). Checked for all
    samples of ``Q`` (M, 6) at once; ``M`` when the followed branch is the nearest throughout.
    """
    if len(Q) < 2:
        return len(Q)
    cand, inside = ur5.nearest_representation(sols.q[1 : len(Q)], Q[:-1, None, :])
    ok = sols.valid[1 : len(Q)] & inside
    with np.errstate(invalid="ignore"):
        dist = np.where(ok, np.linalg.norm(cand - Q[:-1, None, :], axis=2), np.inf)
    followed = np.linalg.norm(Q[1:] - Q[:-1], axis=1)
    # Ties (branches that coincide) are not a swap; 1e-12 rad is far below any solution's spread.
    outside = ((Q[1:] < ur5.lower) | (Q[1:] > ur5.upper)).any(axis=1)
    off = outside | ~ok[:, branch] | (dist.min(axis=1) < followed - 1e-12)
    return int(np.argmax(off)) + 1 if off.any() else len(Q)


def _select_branches(
    ur5: UR5, traj: Trajectory, q_ref: Array, max_jump: float, sols: ur_ik.IKSolutions | None = None
) -> Array:
    """IK of every sample, following the branch nearest ``q_ref`` at the first sample; (N, 6).

    ``sols`` are the closed-form branches of the samples when already computed (a batch of edges
    solved in one call, :func:`to_joint_trajectories`), else they are solved here.

    The chosen branch is unwrapped along time in one vectorized pass (each step taken modulo 2 pi
    to its nearest representation). Where it stops existing or steps by more than ``max_jump``
    (two branches meeting at a singularity), the rest is chosen sample by sample, each the branch
    nearest the previous configuration.
    """
    if sols is None:
        sols = ur5.ik_branches(_poses(traj), q_ref[5])
    missing = ~sols.valid.any(axis=1)
    if missing.any():
        i = int(np.argmax(missing))
        raise JointTrajectoryError(
            "ik",
            i,
            f"IMU pose at {traj.p[i].round(4).tolist()} m is {sols.violation[i]:.4f} m "
            "outside the UR5 workspace",
        )
    first = _nearest_branch(ur5, sols.q[0], sols.valid[0], q_ref, 0)
    branch = int(np.nanargmin(np.abs(wrap_angle(sols.q[0] - first)).sum(axis=1)))
    raw = sols.q[:, branch]
    steps = wrap_angle(np.diff(raw, axis=0))
    Q = first + np.vstack([np.zeros((1, 6)), np.cumsum(steps, axis=0)])
    bad = ~np.isfinite(steps).all(axis=1) | (np.abs(steps).max(axis=1, initial=0.0) > max_jump)
    start = int(np.argmax(bad)) + 1 if bad.any() else len(traj)
    start = min(start, _first_off_nearest(ur5, sols, Q[:start], branch))
    for i in range(start, len(traj)):
        Q[i] = _nearest_branch(ur5, sols.q[i], sols.valid[i], Q[i - 1], i)
    # The closed form checked against Pinocchio's FK (model and DH parameters must agree).
    T_fk = ur5.fk_many(Q)
    err = np.maximum(
        np.abs(T_fk[:, :3, 3] - traj.p).max(axis=1),
        np.abs(T_fk[:, :3, :3] - traj.R).max(axis=(1, 2)),
    )
    if err.max() > _IK_CHECK_TOL:
        i = int(np.argmax(err))
        raise JointTrajectoryError(
            "ik", i, f"closed-form IK disagrees with Pinocchio FK by {err[i]:.3g} at q = {Q[i]}"
        )
    outside = (ur5.lower > Q) | (ur5.upper < Q)
    if outside.any():
        i = int(np.argmax(outside.any(axis=1)))
        j = int(np.argmax(outside[i]))
        raise JointTrajectoryError(
            "joint_limit",
            i,
            f"{ur5.joint_names[j]} reaches {Q[i, j]:.3f} rad, outside "
            f"[{ur5.lower[j]:.3f}, {ur5.upper[j]:.3f}]",
        )
    return Q


def _omega_dot(traj: Trajectory) -> Array:
    """Body angular acceleration by differencing the sampled rates, (N, 3) [rad/s^2]."""
    n = len(traj)
    if n >= 3:
        return np.asarray(np.gradient(traj.omega, traj.t, axis=0, edge_order=2))
    if n == 2:
        return np.repeat(np.diff(traj.omega, axis=0) / np.diff(traj.t)[:, None], 2, axis=0)
    return np.zeros((1, 3))


def _condition_numbers(J: Array, limit: float) -> Array:
    """The 2-norm condition number of each Jacobian (M, 6, 6) wherever it may reach ``limit``; (M,).

    ``cond_2(J) = s_max / s_min <= ||J||_F ||J^-1||_F``, so where that bound (an inverse, ~3x
    cheaper than an SVD) is below ``limit`` the matrix is certainly well conditioned and the bound
    is returned; only the others get their singular values. ``cond < limit`` is thus decided
    exactly as by the SVD everywhere.
    """
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            bound = np.linalg.norm(J, axis=(1, 2)) * np.linalg.norm(np.linalg.inv(J), axis=(1, 2))
    except np.linalg.LinAlgError:  # an exactly singular sample: decide all by their SVD
        bound = np.full(len(J), np.inf)
    near = ~(bound < limit)
    if near.any():
        sv = np.linalg.svd(J[near], compute_uv=False)
        with np.errstate(divide="ignore", invalid="ignore"):  # 0/0 (J = 0) is NaN: singular
            bound[near] = sv[:, 0] / sv[:, -1]
    return np.asarray(bound, dtype=np.float64)


def _joint_rates(
    ur5: UR5, trajs: Sequence[Trajectory], Qs: Sequence[Array], singular_cond: float
) -> list[tuple[Array, Array] | JointTrajectoryError]:
    """Joint velocities and accelerations from the IMU twist and acceleration, (N, 6) each, per edge.

    All edges' samples go through the Jacobians, their condition numbers and the two solves
    together (each is per sample, so batching changes no number); an edge with a sample at or
    beyond ``singular_cond`` gets its "singularity" error instead.
    """
    ends = np.cumsum([len(Q) for Q in Qs])
    Q = np.concatenate(Qs)
    R = np.concatenate([tr.R for tr in trajs])
    omega = np.concatenate([tr.omega for tr in trajs])
    omega_dot = np.concatenate([_omega_dot(tr) for tr in trajs])
    twist = np.concatenate([np.concatenate([tr.v for tr in trajs]),
                            np.einsum("nij,nj->ni", R, omega)], axis=1)  # fmt: skip
    accel = np.concatenate([np.concatenate([tr.a for tr in trajs]),
                            np.einsum("nij,nj->ni", R, omega_dot)], axis=1)  # fmt: skip
    J = ur5.jacobians(Q)
    cond = _condition_numbers(J, singular_cond)
    singular = ~(cond < singular_cond)
    out: list[tuple[Array, Array] | JointTrajectoryError] = []
    good = np.ones(len(Q), dtype=bool)
    for b, Qe in zip(ends, Qs, strict=True):
        a = b - len(Qe)
        if singular[a:b].any():
            i = int(np.argmax(singular[a:b]))
            out.append(JointTrajectoryError(
                "singularity", i,
                f"Jacobian condition number {cond[a + i]:.3g} >= {singular_cond:.3g}",
            ))  # fmt: skip
            good[a:b] = False
        else:
            out.append((np.empty(0), np.empty(0)))
    qd, qdd = np.zeros((len(Q), 6)), np.zeros((len(Q), 6))
    if good.any():
        Jg = J[good]
        qd[good] = np.linalg.solve(Jg, twist[good][..., None])[..., 0]
        rhs = accel[good] - ur5.acceleration_drifts(Q[good], qd[good])
        qdd[good] = np.linalg.solve(Jg, rhs[..., None])[..., 0]
    for e, b in enumerate(ends):
        if not isinstance(out[e], JointTrajectoryError):
            out[e] = (qd[b - len(Qs[e]) : b], qdd[b - len(Qs[e]) : b])
    return out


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
    x, _, _ = spline_points(Q, qd, qdd, t, k, s)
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
) -> JointTrajectory:
    """Convert an SE(3) IMU trajectory into an executable, checked joint trajectory.

    Args:
        ur5: The arm.
        traj: IMU poses ``p`` (N, 3) [m], ``R`` (N, 3, 3) (``R_WI``) in ``base_link``, with
            ``v``, ``a`` (in W) and ``omega`` (in I) consistent with them.
        q_start: The configuration the arm is in at the first sample (6,) [rad]; ``ur5.home``
            seeds the first IK when ``None`` (then no start jump is checked).
        config: Checks and retiming options (defaults when ``None``).

    Returns:
        The joint trajectory, times from the first sample.

    Raises:
        JointTrajectoryError: a check failed; ``reason`` says which (one of :data:`REASONS`).
    """
    (out,) = to_joint_trajectories(ur5, [traj], [q_start], config)
    if isinstance(out, JointTrajectoryError):
        raise out
    return out


def _reference(ur5: UR5, q_start: Array | None) -> Array:
    """The configuration the first IK is seeded with: ``q_start``, or ``home`` when ``None``."""
    ref = ur5.home if q_start is None else np.asarray(q_start, dtype=np.float64)
    if ref.shape != (6,) or not np.all(np.isfinite(ref)):
        raise InputError(f"q_start must be 6 finite joint angles [rad], got {q_start!r}")
    return ref


def to_joint_trajectories(
    ur5: UR5,
    trajs: Sequence[Trajectory],
    q_starts: Sequence[Array | None],
    config: JointTrajectoryConfig | None = None,
) -> list[JointTrajectory | JointTrajectoryError]:
    """:func:`to_joint_trajectory` of a batch of edges, the closed-form IK of all their samples in
    one vectorized call (the per-call cost of the IK dominates a ~20-sample edge).

    Args:
        ur5: The arm.
        trajs: B IMU trajectories (as for :func:`to_joint_trajectory`).
        q_starts: The B start configurations (6,) [rad] or ``None`` (``home`` seeds the IK).
        config: Checks and retiming options (defaults when ``None``).

    Returns:
        Per edge, the joint trajectory or the :class:`JointTrajectoryError` it raised; each is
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
    refs = [_reference(ur5, q) for q in q_starts]
    lengths = np.array([len(tr) for tr in trajs])
    ends = np.cumsum(lengths)
    seeds = np.repeat([ref[5] for ref in refs], lengths)
    sols = ur5.ik_branches(np.concatenate([_poses(tr) for tr in trajs]), seeds)
    # Stage by stage, each edge leaving at its first failed check (the order of REASONS).
    out: list[JointTrajectory | JointTrajectoryError | None] = [None] * len(trajs)
    positions: dict[int, Array] = {}
    for e, (tr, q0, ref, b) in enumerate(zip(trajs, q_starts, refs, ends, strict=True)):
        a = b - len(tr)
        part = ur_ik.IKSolutions(sols.q[a:b], sols.valid[a:b], sols.violation[a:b])
        try:
            positions[e] = _positions(ur5, tr, q0, ref, cfg, part)
        except JointTrajectoryError as err:
            out[e] = err
    live = list(positions)
    if live:
        rates = _joint_rates(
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


def _positions(
    ur5: UR5,
    traj: Trajectory,
    q_start: Array | None,
    ref: Array,
    cfg: JointTrajectoryConfig,
    sols: ur_ik.IKSolutions,
) -> Array:
    """Checked joint positions (N, 6): IK branch selection, then the jump from ``q_start``."""
    Q = _select_branches(ur5, traj, ref, cfg.max_jump, sols)
    steps = np.abs(np.diff(np.vstack([ref[None], Q]) if q_start is not None else Q, axis=0))
    if steps.size and steps.max() > cfg.max_jump:
        k = int(np.argmax(steps.max(axis=1)))
        i = k if q_start is not None else k + 1
        raise JointTrajectoryError(
            "jump",
            i,
            f"joint {ur5.joint_names[int(np.argmax(steps[k]))]} moves {steps[k].max():.3f} rad "
            f"in one step, more than max_jump {cfg.max_jump:.3f} rad",
        )
    return Q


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
    xs, dxs, ddxs = _spline_at(Q, qd, qdd, t, k, s)  # (K, S, 6), the edges' intervals in order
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
) -> JointTrajectory:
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
    return JointTrajectory(
        times=t * scale,
        positions=Q,
        velocities=qd / scale,
        accelerations=qdd / scale**2,
        joint_names=ur5.joint_names,
        t_start=float(traj.t[0]),
        time_scale=scale,
    )
