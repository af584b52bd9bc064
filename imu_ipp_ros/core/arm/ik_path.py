"""IK along an SE(3) trajectory: one joint configuration per sample, following one branch.

Per sample the closed-form IK gives up to eight branches; the path takes, sample by sample, the
branch nearest the previous configuration (the first seeded by ``q_start``, or ``home``), which is
one branch index unwrapped along time until two branches cross or the followed one leaves the
limits. Every configuration is checked against Pinocchio's FK, the joint limits and, from
``q_start``, the largest step ``max_jump``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..checks import Array
from ..errors import InputError
from ..trajectories.trajectory import Trajectory
from . import ur_ik
from .config import JointTrajectoryConfig
from .rejection import JointTrajectoryError
from .ur5 import UR5
from .ur_ik import wrap_angle

__all__ = ["imu_poses", "joint_positions", "start_reference"]

# Largest entry-wise disagreement between Pinocchio FK of an IK solution and its target pose [m] or
# [-]: the closed form is exact to ~1e-11, but a Trajectory's rotations are only checked to be
# orthonormal within 1e-6, and IK returns the nearest proper rotation.
_IK_CHECK_TOL = 5e-6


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


def imu_poses(traj: Trajectory) -> Array:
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
        sols = ur5.ik_branches(imu_poses(traj), q_ref[5])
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


def start_reference(ur5: UR5, q_start: Array | None) -> Array:
    """The configuration the first IK is seeded with: ``q_start``, or ``home`` when ``None``."""
    ref = ur5.home if q_start is None else np.asarray(q_start, dtype=np.float64)
    if ref.shape != (6,) or not np.all(np.isfinite(ref)):
        raise InputError(f"q_start must be 6 finite joint angles [rad], got {q_start!r}")
    return ref


def joint_positions(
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
