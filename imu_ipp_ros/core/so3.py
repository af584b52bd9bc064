"""SO(3) tools, vectorized over any leading batch shape.

Conventions: rotation matrices ``R`` act on column vectors; ``R_WI`` maps IMU-frame
vectors to the world frame. The rotation vector ``phi`` relates to ``R`` by ``R = Exp(phi)``;
``skew`` is the paper's ``^`` operator (eq. 10). The right Jacobian follows Solà, Deray & Atchuthan,
"A micro Lie theory for state estimation in robotics" (2018), eqs. (143)-(146):
``Exp(phi + dphi) ≈ Exp(phi) Exp(J_r(phi) dphi)``.
Quaternions are ``(x, y, z, w)`` (ROS ``geometry_msgs/Quaternion`` order) and appear only at the ROS
edge and in I/O; roll-pitch-yaw only in configuration files. Their conversions, like the Haar measure
the random rotations follow, are scipy's ``Rotation``; the batched ``exp``/``log``/Jacobians stay here
(closed forms with series near zero and an accurate ``log`` near π, on plain arrays in the hot loops).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from .checks import Array
from .errors import InputError, RotationError

# Below this angle [rad] the closed forms are replaced by their Taylor series; the series error
# there is O(theta^4) ~ 1e-16, far below float64 resolution of the closed forms' cancellation.
_SMALL_ANGLE = 1e-4


def _vectors(v: ArrayLike, name: str) -> Array:
    arr = np.asarray(v, dtype=np.float64)
    if arr.shape[-1:] != (3,):
        raise InputError(f"{name} must have a trailing dimension of 3, got shape {arr.shape}")
    return arr


def skew(v: ArrayLike) -> Array:
    """Skew-symmetric matrix of ``v`` (the paper's ``v^``), so that ``skew(a) @ b = a × b``.

    Args:
        v: vectors, shape (..., 3).

    Returns:
        Matrices, shape (..., 3, 3).
    """
    v = _vectors(v, "v")
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def vee(M: ArrayLike) -> Array:
    """Inverse of :func:`skew`: the vector of the skew-symmetric part of ``M``, shape (..., 3)."""
    M = np.asarray(M, dtype=np.float64)
    return 0.5 * np.stack(
        [M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]],
        axis=-1,
    )


def _angle_terms(phi: Array) -> tuple[Array, Array, Array, Array]:
    """theta, A = sin(θ)/θ, B = (1-cos θ)/θ², C = (θ - sin θ)/θ³ with series near zero."""
    theta2 = np.einsum("...i,...i->...", phi, phi)
    theta = np.sqrt(theta2)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    safe2 = safe * safe
    sin = np.sin(safe)
    A = np.where(small, 1.0 - theta2 / 6.0, sin / safe)
    B = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / safe2)
    C = np.where(small, 1.0 / 6.0 - theta2 / 120.0, (safe - sin) / (safe2 * safe))
    return theta, A, B, C


def _series(phi: Array, a: Array, b: Array, c: Array) -> Array:
    """``a I + b K + c K²`` with ``K = skew(φ)``, written as ``a' I + b K + c φφᵀ`` (``K² = φφᵀ - θ² I``,
    so ``a' = a - c θ²`` is the caller's ``a``): one outer product and nine scalar fields, no 3×3
    matrix product. ``phi`` (..., 3); ``a``, ``b``, ``c`` (...,)."""
    out = (c[..., None] * phi)[..., :, None] * phi[..., None, :]
    bphi = b[..., None] * phi
    for i in range(3):
        out[..., i, i] += a
    out[..., 0, 1] -= bphi[..., 2]
    out[..., 0, 2] += bphi[..., 1]
    out[..., 1, 0] += bphi[..., 2]
    out[..., 1, 2] -= bphi[..., 0]
    out[..., 2, 0] -= bphi[..., 1]
    out[..., 2, 1] += bphi[..., 0]
    return out


def exp(phi: ArrayLike) -> Array:
    """Exponential map (Rodrigues): rotation vector (..., 3) [rad] -> rotation matrix (..., 3, 3)."""
    phi = _vectors(phi, "phi")
    theta, A, B, _ = _angle_terms(phi)
    return _series(phi, 1.0 - B * theta * theta, A, B)


def log(R: ArrayLike) -> Array:
    """Logarithm map: rotation matrix (..., 3, 3) -> rotation vector (..., 3) with angle in [0, π].

    Near π the axis is taken from the symmetric part of ``R`` (the antisymmetric part vanishes there),
    so the result stays accurate for every rotation.
    """
    R = np.asarray(R, dtype=np.float64)
    if R.shape[-2:] != (3, 3):
        raise InputError(f"R must have trailing shape (3, 3), got {R.shape}")
    cos_theta = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) * 0.5, -1.0, 1.0)
    theta = np.arccos(cos_theta)
    w = vee(R)  # = sin(theta) * axis
    sin_theta = np.sin(theta)
    small = theta < _SMALL_ANGLE
    near_pi = theta > np.pi - 1e-3
    regular = ~(small | near_pi)
    scale = np.where(regular, theta / np.where(regular, sin_theta, 1.0), 1.0 + theta**2 / 6.0)
    out = w * scale[..., None]
    if np.any(near_pi):
        # R = I + sinθ K + (1-cosθ) K², so (R + Rᵀ)/2 - cosθ I = (1-cosθ) a aᵀ.
        Rp = R[near_pi]
        S = 0.5 * (Rp + np.swapaxes(Rp, -1, -2)) - cos_theta[near_pi][:, None, None] * np.eye(3)
        col = np.argmax(np.diagonal(S, axis1=-2, axis2=-1), axis=-1)
        axis = S[np.arange(len(Rp)), :, col]
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        # Choose the sign that agrees with the (small) antisymmetric part.
        sign = np.sign(np.einsum("...i,...i->...", axis, w[near_pi]))
        sign = np.where(sign == 0, 1.0, sign)
        out[near_pi] = axis * (sign * theta[near_pi])[:, None]
    return out


def right_jacobian(phi: ArrayLike) -> Array:
    """Right Jacobian of SO(3), (..., 3, 3): ``Exp(φ+δ) ≈ Exp(φ) Exp(J_r(φ) δ)``."""
    phi = _vectors(phi, "phi")
    theta, _, B, C = _angle_terms(phi)
    return _series(phi, 1.0 - C * theta * theta, -B, C)


def right_jacobian_inv(phi: ArrayLike) -> Array:
    """Inverse of :func:`right_jacobian`, (..., 3, 3), valid for angles below 2π."""
    phi = _vectors(phi, "phi")
    theta, A, B, _ = _angle_terms(phi)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    D = np.where(
        small,
        1.0 / 12.0 + theta**2 / 720.0,
        (1.0 - A / (2.0 * np.where(small, 1.0, B))) / (safe * safe),
    )
    return _series(phi, 1.0 - D * theta * theta, np.full_like(D, 0.5), D)


def check_rotation(R: ArrayLike, name: str = "R", tol: float = 1e-6) -> Array:
    """Return ``R`` as float64 after checking that every matrix is a rotation.

    Raises:
        RotationError: naming ``name``, the worst orthonormality error and the determinant.
    """
    R = np.asarray(R, dtype=np.float64)
    if R.shape[-2:] != (3, 3):
        raise RotationError(f"{name} must have trailing shape (3, 3), got {R.shape}")
    # Compiled pass first: the connectors and every KinematicState check thousands of matrices per
    # planning batch, and numpy's batched RᵀR was a tenth of a belief RRT*'s time. Only a failure
    # takes the numpy path below, which finds the worst matrix for the message.
    if _first_non_rotation(np.ascontiguousarray(R).reshape(-1, 3, 3), tol) < 0:
        return R
    if not np.all(np.isfinite(R)):
        raise RotationError(f"{name} contains NaN or inf")
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-2, -1))
    det = np.linalg.det(R)
    bad = (err > tol) | (np.abs(det - 1.0) > tol)
    if not np.any(bad):  # at the tolerance, LAPACK's determinant rounded the other way
        return R
    idx = np.unravel_index(int(np.argmax(np.where(bad, err + np.abs(det - 1), -1))), bad.shape)
    raise RotationError(
        f"{name}{[int(i) for i in idx] if idx else ''} is not a rotation: |RᵀR - I|max = {err[idx]:.3g}, "
        f"det = {det[idx]:.6g} (expected orthonormal with det +1 within {tol:g})"
    )


@njit(cache=True)
def _first_non_rotation(R: Array, tol: float) -> int:
    """Index of the first matrix of ``R`` (n, 3, 3) that is not finite, orthonormal and of
    determinant +1 within ``tol``; -1 when all are rotations."""
    for m in range(R.shape[0]):
        M = R[m]
        for i in range(3):
            for j in range(3):
                if not np.isfinite(M[i, j]):
                    return m
        for i in range(3):
            for j in range(i, 3):
                dot = M[0, i] * M[0, j] + M[1, i] * M[1, j] + M[2, i] * M[2, j]
                if abs(dot - (1.0 if i == j else 0.0)) > tol:
                    return m
        det = (
            M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1])
            - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
            + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0])
        )
        if abs(det - 1.0) > tol:
            return m
    return -1


def normalize_rotation(R: ArrayLike) -> Array:
    """Project matrices onto SO(3) (nearest rotation in Frobenius norm, via SVD)."""
    R = np.asarray(R, dtype=np.float64)
    U, _, Vt = np.linalg.svd(R)
    d = np.sign(np.linalg.det(U @ Vt))
    U[..., :, 2] *= d[..., None]
    return U @ Vt


def quaternion_from_matrix(R: ArrayLike) -> Array:
    """Unit quaternions ``(x, y, z, w)`` with ``w >= 0`` from rotation matrices (..., 3, 3)."""
    R = np.asarray(R, dtype=np.float64)
    if R.shape[-2:] != (3, 3):
        raise InputError(f"R must have trailing shape (3, 3), got {R.shape}")
    return np.asarray(Rotation.from_matrix(R).as_quat(canonical=True), dtype=np.float64)


def matrix_from_quaternion(q: ArrayLike) -> Array:
    """Rotation matrices (..., 3, 3) from quaternions ``(x, y, z, w)``.

    Raises:
        InputError: when a quaternion is non-finite or has a norm far from 1 (> 1e-3 off), which
            signals a wrong field order or an uninitialised message rather than rounding.
    """
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (4,):
        raise InputError(f"quaternion must have a trailing dimension of 4, got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InputError("quaternion contains NaN or inf")
    norm = np.linalg.norm(q, axis=-1)
    if np.any(np.abs(norm - 1.0) > 1e-3):
        raise InputError(
            f"quaternion norm {norm.flat[np.argmax(np.abs(norm - 1.0))]:.6g} is not 1 "
            "(expected a unit quaternion in (x, y, z, w) order)"
        )
    return np.asarray(Rotation.from_quat(q).as_matrix(), dtype=np.float64)


def matrix_from_rpy(rpy: ArrayLike) -> Array:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` (URDF/ROS fixed-axis roll-pitch-yaw) from
    ``[roll, pitch, yaw]`` (..., 3) [rad], shape (..., 3, 3)."""
    rpy = _vectors(rpy, "rpy")
    # scipy's lowercase "xyz" is extrinsic (fixed axes): x first, so R = Rz Ry Rx.
    return np.asarray(Rotation.from_euler("xyz", rpy).as_matrix(), dtype=np.float64)


def random_rotations(rng: np.random.Generator, n: int, max_angle: float = np.pi) -> Array:
    """``n`` rotations drawn from the Haar (uniform) measure restricted to angles ≤ ``max_angle``.

    Under the Haar measure the axis is uniform and independent of the angle, whose density is
    ``∝ 1 − cos θ`` on ``[0, π]``; the angle is drawn by inverting its CDF ``∝ θ − sin θ`` on
    ``[0, max_angle]`` (scipy's ``Rotation.random`` covers only ``max_angle = π``), so every draw is
    used, however small the ball.

    Args:
        rng: the generator to draw from.
        n: number of rotations; ≥ 0.
        max_angle: largest rotation angle, > 0 [rad]; a ball of radius ≥ π is all of SO(3).

    Returns:
        Rotation matrices, (n, 3, 3).
    """
    if not (np.isfinite(max_angle) and max_angle > 0.0):
        raise InputError(f"max_angle must be a finite angle > 0 [rad], got {max_angle!r}")
    max_angle = min(float(max_angle), np.pi)
    axis = rng.standard_normal((n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    # Inverse CDF of θ on [0, max_angle]: F(θ) ∝ θ − sin θ; Newton from a cube-root start.
    target = rng.uniform(0.0, 1.0, n) * (max_angle - np.sin(max_angle))
    theta = np.minimum(np.cbrt(6.0 * target), max_angle)
    for _ in range(30):
        f = theta - np.sin(theta) - target
        step = f / np.maximum(1.0 - np.cos(theta), 1e-300)
        theta = np.clip(theta - step, 0.0, max_angle)
        if np.all(np.abs(f) < 1e-13):
            break
    return exp(axis * theta[:, None])
