"""Joint rates from the IMU twist and acceleration through the arm's Jacobian:

    qdot  = J(q)^-1 [v_W; R omega_I]
    qddot = J(q)^-1 ([a_W; R omegadot_I] - Jdot(q, qdot) qdot)

(``omegadot`` by differencing the sampled body rates), with a sample whose Jacobian is too badly
conditioned rejected as a singularity.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..checks import Array
from ..trajectories.trajectory import Trajectory
from .rejection import JointTrajectoryError
from .ur5 import UR5

__all__ = ["condition_numbers", "joint_rates"]


def _omega_dot(traj: Trajectory) -> Array:
    """Body angular acceleration by differencing the sampled rates, (N, 3) [rad/s^2]."""
    n = len(traj)
    if n >= 3:
        return np.asarray(np.gradient(traj.omega, traj.t, axis=0, edge_order=2))
    if n == 2:
        return np.repeat(np.diff(traj.omega, axis=0) / np.diff(traj.t)[:, None], 2, axis=0)
    return np.zeros((1, 3))


def condition_numbers(J: Array, limit: float) -> Array:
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


def joint_rates(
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
    cond = condition_numbers(J, singular_cond)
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
