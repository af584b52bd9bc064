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
from numba import njit
from numpy.typing import NDArray

from ..checks import Array
from ..errors import InputError
from . import ur_ik
from .config import JointTrajectoryConfig
from .edge_batch import EdgeBatch
from .rejection import JointTrajectoryError
from .ur5 import UR5
from .ur_ik import nearest_one, wrap_angle

__all__ = ["imu_poses", "joint_paths", "start_references"]

# Largest entry-wise disagreement between Pinocchio FK of an IK solution and its target pose [m] or
# [-]: the closed form is exact to ~1e-11, but a Trajectory's rotations are only checked to be
# orthonormal within 1e-6, and IK returns the nearest proper rotation.
_IK_CHECK_TOL = 5e-6


@njit(cache=True, nogil=True)
def _nearest_branch(
    qb: Array, valid: NDArray[np.bool_], ref: Array, lo: Array, hi: Array, cand: Array, out: Array
) -> bool:  # fmt: skip
    """The valid in-limits branch of one sample (``qb`` (8, 6)) nearest ``ref``, in its nearest
    representation, into ``out``; False when there is none (``cand`` (6,) is scratch)."""
    best = np.inf
    found = False
    for k in range(qb.shape[0]):
        if nearest_one(qb[k], ref, lo, hi, cand) and valid[k]:
            d = 0.0
            for j in range(6):
                d += (cand[j] - ref[j]) ** 2
            d = np.sqrt(d)
            if d < best or not found:
                best, found = d, True
                out[:] = cand
    return found


@njit(cache=True, nogil=True)
def _follow_kernel(
    q: Array, valid: NDArray[np.bool_], refs: Array, starts: NDArray[np.int_],
    lengths: NDArray[np.int_], skip: NDArray[np.bool_], lo: Array, hi: Array, max_jump: float,
) -> tuple[Array, NDArray[np.int_]]:  # fmt: skip
    """Each edge's configurations (M, 6) and the first sample without a valid in-limits branch
    (E,), -1 when every sample has one (the algorithm of :func:`joint_paths`)."""
    Q = np.full((q.shape[0], 6), np.nan)
    failed = np.full(len(starts), -1)
    cand, total_step = np.empty(6), np.empty(6)
    for e in range(len(starts)):
        a, n = starts[e], lengths[e]
        if skip[e]:
            continue
        if not _nearest_branch(q[a], valid[a], refs[e], lo, hi, cand, Q[a]):
            failed[e] = 0
            continue
        # The branch index whose raw angles are nearest the chosen first configuration.
        branch, spread = 0, np.inf
        for k in range(q.shape[1]):
            total = 0.0
            for j in range(6):
                total += abs(wrap_angle(q[a, k, j] - Q[a, j]))
            if total < spread:  # NaN (a missing branch) never wins
                branch, spread = k, total
        # Follow that index, each step taken modulo 2 pi, while it exists, steps by at most
        # max_jump and stays the nearest valid in-limits branch (two branches cross near a
        # singularity and swap labels; ties within 1e-12 rad are not a swap).
        total_step[:] = 0.0
        i = 1
        while i < n:
            m = a + i
            big = 0.0
            for j in range(6):
                step = wrap_angle(q[m, branch, j] - q[m - 1, branch, j])
                big = max(big, abs(step)) if np.isfinite(step) else np.inf
                total_step[j] += step
                Q[m, j] = Q[a, j] + total_step[j]  # first + cumsum(steps), as unwrapping does
            if not big <= max_jump:
                break
            followed = 0.0
            outside = False
            for j in range(6):
                followed += (Q[m, j] - Q[m - 1, j]) ** 2
                outside |= not (lo[j] <= Q[m, j] <= hi[j])
            followed = np.sqrt(followed)
            nearest, ok_followed = np.inf, False
            for k in range(q.shape[1]):
                if nearest_one(q[m, k], Q[m - 1], lo, hi, cand) and valid[m, k]:
                    d = 0.0
                    for j in range(6):
                        d += (cand[j] - Q[m - 1, j]) ** 2
                    nearest = min(nearest, np.sqrt(d))
                    ok_followed |= k == branch
            if outside or not ok_followed or nearest < followed - 1e-12:
                break
            i += 1
        # From there on, sample by sample, the branch nearest the previous configuration.
        for k in range(i, n):
            if not _nearest_branch(q[a + k], valid[a + k], Q[a + k - 1], lo, hi, cand, Q[a + k]):
                failed[e] = k
                break
    return Q, failed


@njit(cache=True, nogil=True)
def _fk_errors(
    R_joint: Array, p_joint: Array, R_frame: Array, p_frame: Array, P: Array, R: Array
) -> Array:  # fmt: skip
    """The largest entry-wise difference between each sample's FK pose (last joint frames
    ``R_joint``, ``p_joint`` (M, n + 1, ...) and the frame's placement on it) and its target
    ``P`` (M, 3), ``R`` (M, 3, 3), (M,)."""
    M, last = P.shape[0], R_joint.shape[1] - 1
    out = np.empty(M)
    for i in range(M):
        Rj, pj = R_joint[i, last], p_joint[i, last]
        err = 0.0
        for r in range(3):
            x = pj[r]
            for k in range(3):
                x += Rj[r, k] * p_frame[k]
                y = Rj[r, 0] * R_frame[0, k] + Rj[r, 1] * R_frame[1, k] + Rj[r, 2] * R_frame[2, k]
                err = max(err, abs(y - R[i, r, k]))
            err = max(err, abs(x - P[i, r]))
        out[i] = err
    return out


def imu_poses(p: Array, R: Array) -> Array:
    """The IMU poses of samples ``p`` (M, 3), ``R`` (M, 3, 3) as homogeneous matrices, (M, 4, 4)."""
    T = np.zeros((len(p), 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = p
    T[:, 3, 3] = 1.0
    return T


def start_references(ur5: UR5, q_starts: Sequence[Array | None]) -> Array:
    """The configurations the first IKs are seeded with, (E, 6): each ``q_start``, or ``home``
    where it is ``None``.

    Raises:
        InputError: a ``q_start`` is not 6 finite joint angles.
    """
    refs = np.empty((len(q_starts), 6))
    for e, q in enumerate(q_starts):
        ref = ur5.home if q is None else np.asarray(q, dtype=np.float64)
        if ref.shape != (6,):
            raise InputError(f"q_start must be 6 finite joint angles [rad], got {q!r}")
        refs[e] = ref
    bad = np.flatnonzero(~np.isfinite(refs).all(axis=1))
    if len(bad):
        raise InputError(f"q_start must be 6 finite joint angles [rad], got {q_starts[bad[0]]!r}")
    return refs


def joint_paths(
    ur5: UR5,
    P: Array,
    R: Array,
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
        P, R: The IMU positions (M, 3) [m] and rotations (M, 3, 3) of the E edges' samples.
        q_starts: Their start configurations (or ``None``: no start jump is checked).
        refs: The configurations seeding each edge's first IK, (E, 6) [rad].
        cfg: ``max_jump``.
        sols: The closed-form branches of all samples, laid out as ``batch``.
        batch: Where each edge's samples are.
    """
    out: list[Array | JointTrajectoryError | None] = [None] * len(q_starts)

    def reject(edges: NDArray[np.int_], make: Callable[[int], JointTrajectoryError]) -> None:
        for e in edges:
            if out[e] is None:
                out[e] = make(int(e))

    a, n = batch.starts, batch.lengths
    missing = batch.first(np.asarray(~sols.valid.any(axis=1)))
    reject(np.flatnonzero(missing < n), lambda e: JointTrajectoryError(
        "ik", int(missing[e]),
        f"IMU pose at {P[a[e] + missing[e]].round(4).tolist()} m is "
        f"{sols.violation[a[e] + missing[e]]:.4f} m outside the UR5 workspace",
    ))  # fmt: skip
    Q, failed = _follow_kernel(
        sols.q, sols.valid, refs, a, n, missing < n, ur5.lower, ur5.upper, cfg.max_jump
    )
    reject(np.flatnonzero(failed >= 0), lambda e: JointTrajectoryError(
        "joint_limit", int(failed[e]), "every IK solution of the pose violates the joint limits"
    ))  # fmt: skip
    # The closed form checked against the model's FK (model and DH parameters must agree).
    kin = ur5.kinematics
    fk_err = _fk_errors(*kin.joint_frames(np.nan_to_num(Q)), kin.R_frame, kin.p_frame, P, R)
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
