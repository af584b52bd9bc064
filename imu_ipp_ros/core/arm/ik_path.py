"""IK along an SE(3) trajectory: one joint configuration per sample, following one branch.

Per sample the closed-form IK gives up to eight branches; the path takes, sample by sample, the
branch nearest the previous configuration (the first seeded by ``q_start``, or ``home``), which is
one branch index unwrapped along time until two branches cross or the followed one leaves the
limits. Every configuration is checked against Pinocchio's FK, the joint limits and, from
``q_start``, the largest step ``max_jump``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..checks import Array
from ..errors import InputError
from ..trajectories.trajectory import Trajectory
from . import ur_ik
from .config import JointTrajectoryConfig
from .edge_batch import EdgeBatch
from .rejection import JointTrajectoryError
from .ur5 import UR5
from .ur_ik import wrap_angle

__all__ = ["imu_poses", "joint_paths", "start_reference"]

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


def start_reference(ur5: UR5, q_start: Array | None) -> Array:
    """The configuration the first IK is seeded with: ``q_start``, or ``home`` when ``None``."""
    ref = ur5.home if q_start is None else np.asarray(q_start, dtype=np.float64)
    if ref.shape != (6,) or not np.all(np.isfinite(ref)):
        raise InputError(f"q_start must be 6 finite joint angles [rad], got {q_start!r}")
    return ref


def joint_paths(
    ur5: UR5,
    trajs: Sequence[Trajectory],
    q_starts: Sequence[Array | None],
    refs: Array,
    cfg: JointTrajectoryConfig,
    sols: ur_ik.IKSolutions,
    batch: EdgeBatch,
) -> list[Array | JointTrajectoryError]:
    """Checked joint positions of every edge, (N, 6) each, or the error of its first failed check.

    The checks, per edge in this order: every pose has an IK solution ("ik"); the first has one
    inside the limits ("joint_limit"); the followed branch (module docstring) agrees with the
    model's FK ("ik") and stays inside the limits ("joint_limit"); no step, from ``q_start`` on,
    exceeds ``max_jump`` ("jump").

    The branch chosen at the first sample is unwrapped along time in one vectorized pass for all
    edges (each step taken modulo 2 pi to its nearest representation). Where it stops existing,
    steps by more than ``max_jump`` or stops being the nearest valid in-limits branch (two
    branches cross near a singularity and swap labels), the rest of that edge is chosen sample by
    sample, each the branch nearest the previous configuration.

    Args:
        ur5: The arm.
        trajs: The E edges.
        q_starts: Their start configurations (or ``None``: no start jump is checked).
        refs: The configurations seeding each edge's first IK, (E, 6) [rad].
        cfg: ``max_jump``.
        sols: The closed-form branches of all samples, laid out as ``batch``.
        batch: Where each edge's samples are.
    """
    out: list[Array | JointTrajectoryError | None] = [None] * len(trajs)

    def reject(edges: NDArray[np.int_], make: Callable[[int], JointTrajectoryError]) -> None:
        for e in edges:
            if out[e] is None:
                out[e] = make(int(e))

    a, n = batch.starts, batch.lengths
    P = np.concatenate([tr.p for tr in trajs])
    missing = batch.first(np.asarray(~sols.valid.any(axis=1)))
    reject(np.flatnonzero(missing < n), lambda e: JointTrajectoryError(
        "ik", int(missing[e]),
        f"IMU pose at {P[a[e] + missing[e]].round(4).tolist()} m is "
        f"{sols.violation[a[e] + missing[e]]:.4f} m outside the UR5 workspace",
    ))  # fmt: skip
    with np.errstate(invalid="ignore"):
        Q, start = _follow_branches(ur5, sols, refs, cfg.max_jump, batch)
    reject(np.flatnonzero(np.isnan(Q[a]).any(axis=1)), lambda e: JointTrajectoryError(
        "joint_limit", 0, "every IK solution of the pose violates the joint limits"
    ))  # fmt: skip
    for e in np.flatnonzero(start < n):
        if out[e] is None:
            try:
                for i in range(int(start[e]), int(n[e])):
                    m = a[e] + i
                    Q[m] = _nearest_branch(ur5, sols.q[m], sols.valid[m], Q[m - 1], i)
            except JointTrajectoryError as err:
                out[e] = err
    # The closed form checked against the model's FK (model and DH parameters must agree).
    T_fk = ur5.fk_many(np.nan_to_num(Q))
    fk_err = np.maximum(
        np.abs(T_fk[:, :3, 3] - P).max(axis=1),
        np.abs(T_fk[:, :3, :3] - np.concatenate([tr.R for tr in trajs])).max(axis=(1, 2)),
    )
    worst = np.argmax(batch.pad(fk_err, -np.inf), axis=1)
    reject(np.flatnonzero(fk_err[a + worst] > _IK_CHECK_TOL), lambda e: JointTrajectoryError(
        "ik", int(worst[e]),
        f"closed-form IK disagrees with Pinocchio FK by {fk_err[a[e] + worst[e]]:.3g} at "
        f"q = {Q[a[e] + worst[e]]}",
    ))  # fmt: skip
    outside = (ur5.lower > Q) | (ur5.upper < Q)
    first_out = batch.first(np.asarray(outside.any(axis=1)))

    def limit_error(e: int) -> JointTrajectoryError:
        i = int(first_out[e])
        j = int(np.argmax(outside[a[e] + i]))
        return JointTrajectoryError(
            "joint_limit", i,
            f"{ur5.joint_names[j]} reaches {Q[a[e] + i, j]:.3f} rad, outside "
            f"[{ur5.lower[j]:.3f}, {ur5.upper[j]:.3f}]",
        )  # fmt: skip

    reject(np.flatnonzero(first_out < n), limit_error)
    # The step into every sample; into the first from q_start when given (else none).
    step = np.abs(Q - np.roll(Q, 1, axis=0))
    step[a] = np.abs(Q[a] - refs)
    size = np.where(
        (batch.local > 0) | np.array([q is not None for q in q_starts])[batch.edge],
        step.max(axis=1), -np.inf,
    )  # fmt: skip
    biggest = np.argmax(batch.pad(size, -np.inf), axis=1)

    def jump_error(e: int) -> JointTrajectoryError:
        m = a[e] + biggest[e]
        return JointTrajectoryError(
            "jump", int(biggest[e]),
            f"joint {ur5.joint_names[int(np.argmax(step[m]))]} moves {step[m].max():.3f} rad "
            f"in one step, more than max_jump {cfg.max_jump:.3f} rad",
        )  # fmt: skip

    reject(np.flatnonzero(size[a + biggest] > cfg.max_jump), jump_error)
    return [Q[a[e] : a[e] + n[e]] if o is None else o for e, o in enumerate(out)]


def _follow_branches(
    ur5: UR5, sols: ur_ik.IKSolutions, refs: Array, max_jump: float, batch: EdgeBatch
) -> tuple[Array, NDArray[np.int_]]:
    """The configurations (M, 6) of each edge's followed branch, and where each edge must switch
    to sample-by-sample choice (E,) (its length when it need not).

    An edge whose first sample has no valid in-limits branch gets NaN there.
    """
    M, a = len(batch.edge), batch.starts
    cand, inside = ur5.nearest_representation(sols.q[a], refs[:, None, :])
    ok = sols.valid[a] & inside
    dist = np.where(ok, np.linalg.norm(np.where(ok[..., None], cand - refs[:, None], 0.0), axis=2),
                    np.inf)  # fmt: skip
    first = cand[np.arange(len(a)), np.argmin(dist, axis=1)]
    first[~ok.any(axis=1)] = np.nan
    spread = np.abs(wrap_angle(sols.q[a] - first[:, None])).sum(axis=2)
    branch = np.argmin(np.where(np.isnan(spread), np.inf, spread), axis=1)
    raw = sols.q[np.arange(M), branch[batch.edge]]
    later = batch.local > 0
    steps = np.zeros((M, 6))
    steps[1:] = wrap_angle(np.diff(raw, axis=0))
    steps[~later] = 0.0
    # Per edge first + [0, cumsum(steps)], summed in the same order as edge by edge.
    Q = first[batch.edge] + np.cumsum(batch.pad(steps, 0.0), axis=1)[batch.edge, batch.local]
    bad = later & (~np.isfinite(steps).all(axis=1) | (np.abs(steps).max(axis=1) > max_jump))
    start = batch.first(bad)
    # Following one branch index is what choosing, sample by sample, the branch nearest the
    # previous configuration gives, until two branches cross or the followed one leaves the
    # limits; then the nearest is another index (or another representation).
    prev = np.roll(Q, 1, axis=0)
    cand, inside = ur5.nearest_representation(sols.q, prev[:, None, :])
    ok = sols.valid & inside
    dist = np.where(ok, np.linalg.norm(cand - prev[:, None], axis=2), np.inf)
    followed = np.linalg.norm(Q - prev, axis=1)
    outside = ((ur5.lower > Q) | (ur5.upper < Q)).any(axis=1)
    # Ties (branches that coincide) are not a swap; 1e-12 rad is far below any solution's spread.
    off = outside | ~ok[np.arange(M), branch[batch.edge]] | (dist.min(axis=1) < followed - 1e-12)
    off &= later & (batch.local < start[batch.edge])
    return Q, np.minimum(start, batch.first(off))
