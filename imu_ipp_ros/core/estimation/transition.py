"""The prediction step's model (paper eq. 15; Solà 2017 §5.4): the transition matrix ``F``, the
noise Jacobian ``G`` and the noise covariance ``Σ_ε``, batched over any leading dims.

The nominal state follows :func:`imu.strapdown_step` between two consecutive IMU readings
(bias-corrected, linearly interpolated). ``F`` is the exact Jacobian of that discrete step w.r.t. the
error state, and ``G`` its Jacobian w.r.t. the noise ``ε = (η_f, η_ω, Δb_f, Δb_ω)``
(:mod:`.state` gives both layouts): the accelerometer and gyroscope white noise averaged over the
step and the bias random-walk increments. Discretisation: the averaged white noise has covariance
``σ² / (rate · dt)`` (per-sample std ``σ`` at ``rate``, i.e. density ``σ/√rate``), the bias increments
``σ_rw² dt``; ``Q = G Σ_ε Gᵀ``. The extrinsics are constant (no process noise).

Only the rows ``δr, δv, δθ`` of ``F`` over the columns ``δr .. δb_ω`` differ from the identity
(:class:`TransitionBlocks`); the filter builds the dense matrices from them, the forecast uses the
blocks directly. Most of the blocks depend on the readings alone (:class:`RateTerms`): the filter
computes those for several steps at once and adds the orientation step by step.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .. import so3
from ..checks import Array
from .imu import ImuNoise
from .state import (
    ACCEL_BIAS,
    ACCEL_BIAS_WALK,
    ACCEL_NOISE,
    ATTITUDE,
    GYRO_BIAS,
    GYRO_BIAS_WALK,
    GYRO_NOISE,
    IMU_STATE,
    KINEMATICS,
    NOISE_DIM,
    POSITION,
    STATE_DIM,
    VELOCITY,
)


@dataclass(frozen=True)
class TransitionBlocks:
    """Non-identity blocks of ``F`` and ``G`` of one prediction step, batched over leading dims.

    With ``Φ = Exp(φ)``, ``φ = ω̄ dt``, ``J = J_r(φ)``, ``R1 = R Φ``, ``A0 = -R [f0]×``,
    ``M1 = -R1 [f1]× Φᵀ``, ``N1 = -R1 [f1]× J dt`` (``f``, ``ω`` bias-corrected)::

        F[r, v]  = dt I    F[r, θ] = dt² (A0/3 + M1/6)   F[r, b_f] = -dt² (R/3 + R1/6)   F[r, b_ω] = -dt² N1/6
                           F[v, θ] = dt (A0 + M1)/2      F[v, b_f] = -dt (R + R1)/2      F[v, b_ω] = -dt N1/2
                           F[θ, θ] = Φᵀ                                                  F[θ, b_ω] = -J dt

    ``G`` repeats the ``b_f`` columns for ``η_f`` and the ``b_ω`` columns for ``η_ω`` and has
    identities for the bias increments.

    Attributes:
        top: rows ``δr, δv, δθ`` of ``F`` over columns ``δr .. δb_ω``, (..., 9, 15).
        R1: orientation after the step, (..., 3, 3).
    """

    top: Array
    R1: Array


# The constant part of TransitionBlocks.top: identities over δr, δv and zeros.
_TOP_CONSTANT = np.hstack([np.eye(9, 6), np.zeros((9, 9))])
_IDENTITY = np.eye(STATE_DIM)


@dataclass(frozen=True)
class RateTerms:
    """The part of :class:`TransitionBlocks` that does not depend on the orientation at the step
    start, batched over leading dims: the IMU readings and ``dt`` alone fix it, so a filter
    computes it for many steps at once and adds the orientation step by step
    (:func:`attitude_blocks`). Indexing gives the terms of some steps.

    Attributes:
        top: ``TransitionBlocks.top`` with the orientation-dependent blocks still to fill, (..., 9, 15).
        Phi: ``Exp(φ)``, (..., 3, 3).
        J: ``J_r(φ)``, (..., 3, 3).
        skew_f1: ``[f1]×``, (..., 3, 3).
        skew_r, skew_v: ``[(2 f0 + Φ f1)(-dt²/6)]×`` and ``[(f0 + Φ f1)(-dt/2)]×``, (..., 3, 3).
        dt: step length, (..., 1, 1) [s].
    """

    top: Array
    Phi: Array
    J: Array
    skew_f1: Array
    skew_r: Array
    skew_v: Array
    dt: Array

    def __getitem__(self, index: int | slice) -> RateTerms:
        return RateTerms(*(getattr(self, f.name)[index] for f in fields(RateTerms)))


def rate_terms(
    f0: Array, w0: Array, f1: Array, w1: Array, dt: Array, *, Phi: Array | None = None
) -> RateTerms:
    """The orientation-independent part of ``F`` (see :class:`RateTerms`), batched.

    Args:
        f0, f1: bias-corrected specific force at both ends, (..., 3) [m/s^2].
        w0, w1: bias-corrected body rate at both ends, (..., 3) [rad/s].
        dt: step length, (...,) [s].
        Phi: ``Exp(φ)`` with ``φ = (w0 + w1) dt / 2`` when the caller already has it, (..., 3, 3).
    """
    dt = np.asarray(dt, dtype=np.float64)
    d = dt[..., None]
    d1 = d[..., None]
    phi = 0.5 * (w0 + w1) * d
    if Phi is None:
        Phi = so3.exp(phi)
    J = so3.right_jacobian(phi)
    # M1 = -R1 [f1]× Φᵀ = -R [Φ f1]×, so A0 + M1 = -R [f0 + Φ f1]× and 2 A0 + M1 = -R [2 f0 + Φ f1]×.
    g = (Phi @ f1[..., None])[..., 0]
    top = np.empty((*dt.shape, 9, 15))
    top[...] = _TOP_CONSTANT  # identities and zeros; then the dt diagonal of F[r, v]
    for i in range(3):
        top[..., POSITION.start + i, VELOCITY.start + i] = dt
    top[..., ATTITUDE, ATTITUDE] = np.swapaxes(Phi, -1, -2)
    np.multiply(J, -d1, out=top[..., ATTITUDE, GYRO_BIAS])
    return RateTerms(
        top,
        Phi,
        J,
        so3.skew(f1),
        so3.skew((2.0 * f0 + g) * (-d * d / 6.0)),
        so3.skew((f0 + g) * (-0.5 * d)),
        d1,
    )


def attitude_blocks(R: Array, terms: RateTerms) -> TransitionBlocks:
    """:class:`TransitionBlocks` from the orientation ``R`` at the step start, (..., 3, 3), and
    the step's :class:`RateTerms` (of the same leading shape)."""
    Phi, d1 = terms.Phi, terms.dt
    R1 = R @ Phi
    C = R1 @ terms.skew_f1 @ terms.J  # = -N1 / dt
    top = terms.top.copy()
    d2 = d1 * d1
    # top's rows are KINEMATICS and its columns IMU_STATE, both starting at 0: state slices index it.
    r, v, th, bf, bw = POSITION, VELOCITY, ATTITUDE, ACCEL_BIAS, GYRO_BIAS
    np.matmul(R, terms.skew_r, out=top[..., r, th])
    np.multiply(2.0 * R + R1, -d2 / 6.0, out=top[..., r, bf])
    np.multiply(C, d2 * d1 / 6.0, out=top[..., r, bw])
    np.matmul(R, terms.skew_v, out=top[..., v, th])
    np.multiply(R + R1, -0.5 * d1, out=top[..., v, bf])
    np.multiply(C, 0.5 * d2, out=top[..., v, bw])
    return TransitionBlocks(top, R1)


def transition_blocks(
    R: Array,
    f0: Array,
    w0: Array,
    f1: Array,
    w1: Array,
    dt: Array,
    *,
    Phi: Array | None = None,
) -> TransitionBlocks:
    """The non-identity part of ``F`` (see :class:`TransitionBlocks`), batched.

    Args:
        R: orientation ``R_WI`` at the step start, (..., 3, 3).
        f0, f1: bias-corrected specific force at both ends, (..., 3) [m/s^2].
        w0, w1: bias-corrected body rate at both ends, (..., 3) [rad/s].
        dt: step length, (...,) [s].
        Phi: ``Exp(φ)`` with ``φ = (w0 + w1) dt / 2`` when the caller already has it, (..., 3, 3).
    """
    return attitude_blocks(R, rate_terms(f0, w0, f1, w1, dt, Phi=Phi))


def noise_covariance(noise: ImuNoise, dt: float | Array) -> Array:
    """Diagonal of ``Σ_ε`` for a step of ``dt`` [s], (..., 12): η_f, η_ω, Δb_f, Δb_ω (see module)."""
    dt = np.asarray(dt, dtype=np.float64)[..., None]
    white = np.repeat([noise.accel_density**2, noise.gyro_density**2], 3)
    walk = np.repeat([noise.accel_bias_rw_std**2, noise.gyro_bias_rw_std**2], 3)
    return np.concatenate(np.broadcast_arrays(white / dt, walk * dt), axis=-1)


def transition_matrix(blocks: TransitionBlocks) -> Array:
    """Dense ``F``, (..., 21, 21), from its blocks."""
    F = np.empty((*blocks.top.shape[:-2], STATE_DIM, STATE_DIM))
    F[...] = _IDENTITY
    F[..., KINEMATICS, IMU_STATE] = blocks.top
    return F


def noise_jacobian(blocks: TransitionBlocks) -> Array:
    """Dense ``G``, (..., 21, 12): columns η_f, η_ω, Δb_f, Δb_ω."""
    shape = blocks.top.shape[:-2]
    G = np.zeros((*shape, STATE_DIM, NOISE_DIM))
    G[..., KINEMATICS, ACCEL_NOISE] = blocks.top[..., :, ACCEL_BIAS]
    G[..., KINEMATICS, GYRO_NOISE] = blocks.top[..., :, GYRO_BIAS]
    G[..., ACCEL_BIAS, ACCEL_BIAS_WALK] = np.eye(3)
    G[..., GYRO_BIAS, GYRO_BIAS_WALK] = np.eye(3)
    return G
