"""Joint rates from the IMU twist and acceleration through the arm's Jacobian:

    qdot  = J(q)^-1 [v_W; R omega_I]
    qddot = J(q)^-1 ([a_W; R omegadot_I] - Jdot(q, qdot) qdot)

(``omegadot`` by differencing the sampled body rates, as ``np.gradient(..., edge_order=2)``),
with a sample whose Jacobian is too badly conditioned rejected as a singularity.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..checks import Array
from ..trajectories.trajectory import Trajectory
from .edge_batch import EdgeBatch
from .kinematics import drift_at, jacobian_at
from .rejection import JointTrajectoryError
from .ur5 import UR5

__all__ = ["condition_numbers", "joint_rates"]


@njit(cache=True, nogil=True)
def _gradient_kernel(
    w: Array, t: Array, starts: NDArray[np.int64], lengths: NDArray[np.int64]
) -> Array:  # fmt: skip
    """``np.gradient(w[a : a + n], t[a : a + n], axis=0, edge_order=2)`` of every edge (its
    formulas term by term, so the same IEEE operations in the same order)."""
    out = np.zeros_like(w)
    for e in range(len(starts)):
        a, n = starts[e], lengths[e]
        if n == 2:  # one interval: its difference quotient at both samples
            for c in range(w.shape[1]):
                out[a, c] = out[a + 1, c] = (w[a + 1, c] - w[a, c]) / (t[a + 1] - t[a])
        if n < 3:
            continue
        u = t[a + 1] - t[a]
        uniform = True
        for m in range(a + 1, a + n - 1):
            uniform &= t[m + 1] - t[m] == u
        for i in range(n):
            i1 = a + min(max(i, 1), n - 2)
            i0, i2 = i1 - 1, i1 + 1
            dx1, dx2 = t[i1] - t[i0], t[i2] - t[i1]
            if uniform and 0 < i < n - 1:
                for c in range(w.shape[1]):
                    out[a + i, c] = (w[i2, c] - w[i0, c]) / (2.0 * u)
                continue
            if uniform:
                c0, c1, c2 = (
                    (-1.5 / u, 2.0 / u, -0.5 / u) if i == 0 else (0.5 / u, -2.0 / u, 1.5 / u)
                )
            elif i == 0:
                c0 = -(2.0 * dx1 + dx2) / (dx1 * (dx1 + dx2))
                c1 = (dx1 + dx2) / (dx1 * dx2)
                c2 = -dx1 / (dx2 * (dx1 + dx2))
            elif i == n - 1:
                c0 = dx2 / (dx1 * (dx1 + dx2))
                c1 = -(dx2 + dx1) / (dx1 * dx2)
                c2 = (2.0 * dx2 + dx1) / (dx2 * (dx1 + dx2))
            else:
                c0 = -dx2 / (dx1 * (dx1 + dx2))
                c1 = (dx2 - dx1) / (dx1 * dx2)
                c2 = dx1 / (dx2 * (dx1 + dx2))
            for c in range(w.shape[1]):
                out[a + i, c] = c0 * w[i0, c] + c1 * w[i1, c] + c2 * w[i2, c]
    return out


@njit(cache=True, nogil=True)
def _lu(A: Array, piv: NDArray[np.int64]) -> bool:
    """LU with partial pivoting of the square ``A``, in place; False when a pivot is zero."""
    n = A.shape[0]
    for k in range(n):
        m = k
        for i in range(k + 1, n):
            if abs(A[i, k]) > abs(A[m, k]):
                m = i
        piv[k] = m
        if A[m, k] == 0.0:
            return False
        if m != k:
            for j in range(n):
                A[k, j], A[m, j] = A[m, j], A[k, j]
        for i in range(k + 1, n):
            A[i, k] /= A[k, k]
            for j in range(k + 1, n):
                A[i, j] -= A[i, k] * A[k, j]
    return True


@njit(cache=True, nogil=True)
def _lu_solve(LU: Array, piv: NDArray[np.int64], b: Array, x: Array) -> None:
    """``x = A^-1 b`` from :func:`_lu`'s factors of ``A``."""
    n = LU.shape[0]
    x[:] = b
    for k in range(n):
        x[k], x[piv[k]] = x[piv[k]], x[k]
    for i in range(n):
        for j in range(i):
            x[i] -= LU[i, j] * x[j]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            x[i] -= LU[i, j] * x[j]
        x[i] /= LU[i, i]


@njit(cache=True, nogil=True)
def _bound_and_factor(
    J: Array, LU: Array, piv: NDArray[np.int64], col: Array, unit: Array
) -> float:  # fmt: skip
    """``||J||_F ||J^-1||_F`` (inf when ``J`` is exactly singular), leaving ``J``'s LU factors
    (``col`` and ``unit``, zeros, are scratch vectors)."""
    n = J.shape[0]
    LU[:] = J
    if not _lu(LU, piv):
        return np.inf
    inv2 = fro2 = 0.0
    for c in range(n):
        unit[c] = 1.0
        _lu_solve(LU, piv, unit, col)
        unit[c] = 0.0
        for r in range(n):
            inv2 += col[r] * col[r]
            fro2 += J[r, c] * J[r, c]
    return float(np.sqrt(fro2) * np.sqrt(inv2))


@njit(cache=True, nogil=True)
def _frobenius_bounds(J: Array) -> Array:
    """:func:`_bound_and_factor` of each of the (M, n, n) matrices, (M,)."""
    M, n = J.shape[0], J.shape[1]
    out, LU, piv = np.empty(M), np.empty((n, n)), np.empty(n, dtype=np.int64)
    col, unit = np.empty(n), np.zeros(n)
    for i in range(M):
        out[i] = _bound_and_factor(J[i], LU, piv, col, unit)
    return out


@njit(cache=True, nogil=True)
def _rates_kernel(
    R: Array, p: Array, axis: NDArray[np.int64], p_frame: Array, twist: Array, accel: Array
) -> tuple[Array, Array, Array, Array]:
    """Per sample: the Jacobian, its condition bound, ``qd = J^-1 twist`` and
    ``qdd = J^-1 (accel - J̇ qd)`` (module docstring), for all M samples' joint frames."""
    M, n = R.shape[0], R.shape[1] - 1
    J, bound = np.empty((M, 6, n)), np.empty(M)
    qd, qdd = np.zeros((M, n)), np.zeros((M, n))
    z, e, LU, piv = np.empty((n, 3)), np.empty(3), np.empty((6, n)), np.empty(6, dtype=np.int64)
    drift, rhs, col, unit = np.empty(6), np.empty(6), np.empty(6), np.zeros(6)
    work = np.empty((2 * n + 5, 3))
    for i in range(M):
        jacobian_at(R, p, i, axis, p_frame, J[i], z, e)
        bound[i] = _bound_and_factor(J[i], LU, piv, col, unit)
        if bound[i] == np.inf:
            continue  # exactly singular: rejected, no rates
        _lu_solve(LU, piv, twist[i], qd[i])
        drift_at(p, i, z, e, qd[i], drift, work)
        for r in range(6):
            rhs[r] = accel[i, r] - drift[r]
        _lu_solve(LU, piv, rhs, qdd[i])
    return J, bound, qd, qdd


def condition_numbers(J: Array, limit: float, bound: Array | None = None) -> Array:
    """The 2-norm condition number of each Jacobian (M, 6, 6) wherever it may reach ``limit``; (M,).

    ``cond_2(J) = s_max / s_min <= ||J||_F ||J^-1||_F``, so where that bound (``bound`` when the
    caller has it, else computed here: an LU, ~3x cheaper than an SVD) is below ``limit`` the
    matrix is certainly well conditioned and the bound is returned; only the others get their
    singular values. ``cond < limit`` is thus decided exactly as by the SVD everywhere.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        b = _frobenius_bounds(np.ascontiguousarray(J)) if bound is None else bound.copy()
    near = ~(b < limit)
    if near.any():
        sv = np.linalg.svd(J[near], compute_uv=False)
        with np.errstate(divide="ignore", invalid="ignore"):  # 0/0 (J = 0) is NaN: singular
            b[near] = sv[:, 0] / sv[:, -1]
    return np.asarray(b, dtype=np.float64)


def joint_rates(
    ur5: UR5, trajs: Sequence[Trajectory], Qs: Sequence[Array], singular_cond: float
) -> list[tuple[Array, Array] | JointTrajectoryError]:
    """Joint velocities and accelerations from the IMU twist and acceleration, (N, 6) each, per edge.

    All edges' samples go through one compiled pass (Jacobian, condition bound, LU, the two
    solves); an edge with a sample at or beyond ``singular_cond`` gets its "singularity" error
    instead.
    """
    batch = EdgeBatch.of([len(Q) for Q in Qs])
    R = np.concatenate([tr.R for tr in trajs])
    omega = np.concatenate([tr.omega for tr in trajs])
    # Body angular acceleration by differencing each edge's sampled rates.
    omega_dot = _gradient_kernel(omega, np.concatenate([tr.t for tr in trajs]), batch.starts,
                                 batch.lengths)  # fmt: skip
    twist = np.concatenate([np.concatenate([tr.v for tr in trajs]),
                            np.einsum("nij,nj->ni", R, omega)], axis=1)  # fmt: skip
    accel = np.concatenate([np.concatenate([tr.a for tr in trajs]),
                            np.einsum("nij,nj->ni", R, omega_dot)], axis=1)  # fmt: skip
    kin = ur5.kinematics
    frames = kin.joint_frames(np.concatenate(Qs))
    J, bound, qd, qdd = _rates_kernel(*frames, kin.axis, kin.p_frame, twist, accel)
    cond = condition_numbers(J, singular_cond, bound)
    first = batch.first(~(cond < singular_cond))
    out: list[tuple[Array, Array] | JointTrajectoryError] = []
    for a, n, i in zip(batch.starts, batch.lengths, first, strict=True):
        if i < n:
            out.append(JointTrajectoryError(
                "singularity", int(i),
                f"Jacobian condition number {cond[a + i]:.3g} >= {singular_cond:.3g}",
            ))  # fmt: skip
        else:
            out.append((qd[a : a + n], qdd[a : a + n]))
    return out
