"""The numpy covariance forecast that :mod:`imu_ipp_ros.core.estimation.forecast` replaced by a
compiled kernel, kept verbatim as the reference the kernel is compared with (test_forecast.py).

Original docstring: covariance forecast along planned trajectories (paper §Covariance
Propagation, eqs. 15-16), batched over many trajectories in one call.

For every trajectory the forecast runs the ESKF's covariance recursion without a mean update: the
simulated IMU is the noise-free reading of the planned motion (``f = R_WIᵀ (a - g)``, ``ω``): the
filter subtracts its own bias estimate from what it reads, so only this bias-corrected reading
enters ``F``; and the simulated exteroceptive measurements equal their predictions (zero
innovation, so the error injection and the reset are the identity). The linearisation points are
the filter's own nominal states: the trajectory's first state dead-reckoned with
:func:`imu.strapdown_step`. Hence the forecast equals the full :class:`eskf.ESKF` covariance on the
same trajectory and measurement schedule (tested to 1e-9 relative).

Speed comes from structure, not from a different model:

* ``F`` differs from the identity only in rows ``δr, δv, δθ`` over columns ``δr .. δb_ω`` (9×15), so
  ``F P Fᵀ`` costs a (9×15)(15×21) and a (9×15)(15×9) product per step instead of two 21³ products.
* Everything that does not depend on ``P`` (nominal states, ``F`` blocks, ``Q``, whitened
  measurement rows) is computed for a chunk of steps at once, vectorized, in time-major arrays
  sized to stay in cache.
* Measurement rows touch only the columns ``c`` of the sensors (``δr, δθ, δc`` for range; plus
  ``δz`` for the camera). With whitened rows ``W = R^{-1/2} H[:, c]`` (zero rows for invisible
  landmarks, which is the same as omitting them), the update is
  ``P⁺ = P - Vᵀ S⁻¹ V`` with ``V = W P[c, :]`` and ``S = I + W P_cc Wᵀ`` (≥ I, so its Cholesky
  factor is well conditioned): the Kalman update ``P - P Hᵀ (H P Hᵀ + R)⁻¹ H P``. When the rows
  outnumber the columns (many camera features) they are first replaced by the square root of
  their information ``Wᵀ W`` (eigendecomposition), so ``S`` is at most ``len(c)`` square.
* Trajectories are sorted by length, so the still-running ones are a contiguous prefix of the batch
  and shorter ones simply stop (no padded work).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.checks import Array, check_covariance
from imu_ipp_ros.core.errors import ConfigError, EstimationError, InputError
from imu_ipp_ros.core.estimation.forecast import ForecastResult
from imu_ipp_ros.core.estimation.imu import ImuNoise
from imu_ipp_ros.core.estimation.sensors import Sensor
from imu_ipp_ros.core.estimation.state import (
    BIAS,
    BIAS_WALK,
    IMU_STATE,
    KINEMATICS,
    STATE_DIM,
    WHITE_NOISE,
)
from imu_ipp_ros.core.estimation.transition import noise_covariance, transition_blocks
from imu_ipp_ros.core.trajectories.trajectory import GRAVITY_W, Trajectory

IntArray = NDArray[np.int64]

_SYMMETRIZE_EVERY = 16  # steps between explicit symmetrizations of P
_UNMOVED = slice(KINEMATICS.stop, STATE_DIM)  # rows the prediction leaves as they are


class NumpyForecaster:
    """Batched covariance forecast (see the module docstring).

    Args:
        noise: IMU noise parameters (as used by the filter).
        sensors: exteroceptive sensors whose predicted measurements update the covariance.
        chunk_size: trajectory-steps whose ``P``-independent terms are precomputed together (about
            4 kB each: 1024 keeps a chunk in cache); a chunk spans ``max(8, chunk_size // B)`` steps.
    """

    def __init__(
        self, noise: ImuNoise, sensors: Sequence[Sensor] = (), *, chunk_size: int = 1024
    ) -> None:
        if chunk_size < 1:
            raise ConfigError(f"chunk_size must be >= 1, got {chunk_size!r}")
        self.noise = noise
        self.sensors = tuple(sensors)
        self.chunk_size = int(chunk_size)
        cols = sorted({c for s in self.sensors for c in s.state_columns})
        self._cols = np.array(cols, dtype=np.int64)
        n_rows = sum(s.noise_var.size for s in self.sensors)
        self._rows = min(n_rows, len(cols))

    def forecast(
        self,
        P0: ArrayLike,
        trajectories: Sequence[Trajectory],
        *,
        update_every: int = 1,
        extrinsics: tuple[ArrayLike, ArrayLike] | None = None,
    ) -> ForecastResult:
        """Propagate ``P0`` along every trajectory, one filter step per sample interval.

        Args:
            P0: initial covariance, (21, 21) shared or (B, 21, 21) one per trajectory.
            trajectories: B planned trajectories (lengths may differ).
            update_every: apply the sensor updates after every ``update_every``-th step.
            extrinsics: ``(c (3,), R_IS (3, 3))`` of the sensors (zero and identity if omitted).

        Raises:
            InputError: for an empty batch or a ``P0`` batch of the wrong size.
            CovarianceError: for a ``P0`` that is not symmetric positive definite.
        """
        B = len(trajectories)
        if B == 0:
            raise InputError("forecast() needs at least one trajectory, got 0")
        if update_every < 1:
            raise ConfigError(f"update_every must be >= 1, got {update_every!r}")
        c, R_IS = (np.zeros(3), np.eye(3)) if extrinsics is None else extrinsics
        c = np.asarray(c, dtype=np.float64)
        R_IS = np.asarray(R_IS, dtype=np.float64)
        P_init = np.asarray(P0, dtype=np.float64)
        if P_init.shape not in ((STATE_DIM, STATE_DIM), (B, STATE_DIM, STATE_DIM)):
            raise InputError(f"P0 must have shape (21, 21) or ({B}, 21, 21), got {np.shape(P0)}")
        lengths = np.array([len(tr) for tr in trajectories], dtype=np.int64)
        order = np.argsort(-lengths, kind="stable")
        if P_init.ndim == 2:
            P = np.broadcast_to(_checked(P_init[None], order[:1]), (B, STATE_DIM, STATE_DIM)).copy()
        else:
            P = _checked(P_init[order], order)
        n_max = int(lengths.max())
        steps_sorted = lengths[order] - 1
        nominal = _Nominal.build([trajectories[i] for i in order], n_max)

        # Time-major buffers: each step reads and writes contiguous memory.
        variances = np.empty((n_max, B, STATE_DIM))
        variances[0] = np.diagonal(P, axis1=1, axis2=2)
        # active[k]: trajectories (a prefix of the sorted batch) that take step k.
        active = np.searchsorted(-steps_sorted, -np.arange(n_max - 1), side="left")
        eye_m = np.eye(self._rows)
        Pflat = P.reshape(B, STATE_DIM * STATE_DIM)  # a view: diagonal = every 22nd entry
        stride = STATE_DIM + 1
        bias_diag = slice(BIAS.start * stride, BIAS.stop * stride, stride)
        cols = self._cols
        chunk_steps = max(8, self.chunk_size // B)
        for k0 in range(0, n_max - 1, chunk_steps):
            k1 = min(k0 + chunk_steps, n_max - 1)
            pre = self._precompute(nominal, int(active[k0]), k0, k1, c, R_IS)
            for k in range(k0, k1):
                b = int(active[k])
                j = k - k0
                Pb = P[:b]
                # Prediction (eq. 15): only rows/columns δr, δv, δθ change, plus the bias noise.
                FP = pre.top[j, :b] @ Pb[:, IMU_STATE, :]
                TT = FP[:, :, IMU_STATE] @ pre.top_t[j, :b]
                TT += pre.Q[j, :b]
                Pb[:, KINEMATICS, KINEMATICS] = TT
                Pb[:, KINEMATICS, _UNMOVED] = FP[:, :, _UNMOVED]
                Pb[:, _UNMOVED, KINEMATICS] = np.swapaxes(FP[:, :, _UNMOVED], 1, 2)
                Pflat[:b, bias_diag] += pre.q_bias[j, :b]
                if pre.W is not None and pre.WT is not None and (k + 1) % update_every == 0:
                    # Update (eq. 16) with whitened rows W: P -= Vᵀ S⁻¹ V, V = W P[c, :].
                    Vt = pre.W[j, :b] @ Pb[:, cols, :]
                    S = Vt[:, :, cols] @ pre.WT[j, :b]
                    S += eye_m
                    Zt = _cholesky_left_solve(S, Vt)
                    Pb -= np.ascontiguousarray(np.swapaxes(Zt, 1, 2)) @ Zt
                variances[k + 1, :b] = Pflat[:b, ::stride]
                if b < B:
                    variances[k + 1, b:] = variances[k, b:]
                if k % _SYMMETRIZE_EVERY == 0:
                    # F P Fᵀ is symmetric only up to rounding; keep the drift at rounding level.
                    Pb += np.swapaxes(Pb, 1, 2)
                    Pb *= 0.5
        P = 0.5 * (P + np.swapaxes(P, 1, 2))
        inverse = np.empty_like(order)
        inverse[order] = np.arange(B)
        variances = np.ascontiguousarray(np.swapaxes(variances, 0, 1)[inverse])
        return ForecastResult(P[inverse], variances, lengths, int(steps_sorted.sum()))

    def _precompute(
        self, nominal: _Nominal, b: int, k0: int, k1: int, c: Array, R_IS: Array
    ) -> _Chunk:
        """``F`` blocks, ``Q`` and sensor information for steps ``k0 .. k1-1`` of the first ``b``."""
        R = nominal.R[k0:k1, :b]
        dt = nominal.dt[k0:k1, :b]
        blocks = transition_blocks(
            R,
            nominal.f[k0:k1, :b],
            nominal.w[k0:k1, :b],
            nominal.f[k0 + 1 : k1 + 1, :b],
            nominal.w[k0 + 1 : k1 + 1, :b],
            dt,
            Phi=nominal.Phi[k0:k1, :b],
        )
        top_t = np.ascontiguousarray(np.swapaxes(blocks.top, -1, -2))
        # Rows δr, δv, δθ of G for η_f, η_ω equal the F columns δb_f, δb_ω (see TransitionBlocks).
        GT = top_t[..., BIAS, :]
        sigma = noise_covariance(self.noise, dt)[..., WHITE_NOISE]
        Q = (blocks.top[..., BIAS] * sigma[..., None, :]) @ GT
        W = None
        if self.sensors:
            n = b * (k1 - k0)
            r_end = nominal.r[k0 + 1 : k1 + 1, :b].reshape(n, 3)
            R_end = nominal.R[k0 + 1 : k1 + 1, :b].reshape(n, 3, 3)
            rows = []
            for sensor in self.sensors:
                H, noise_var, visible = sensor.linearize(r_end, R_end, c, R_IS)
                H = H[:, :, self._cols]
                rows.append(H * np.sqrt(visible / noise_var)[..., None])
            W = rows[0] if len(rows) == 1 else np.concatenate(rows, axis=1)
            if W.shape[1] > self._cols.size:
                # More rows than columns: replace them by the square root of the information
                # Y = Wᵀ W (same Wᵀ W, so the same update), m = len(cols) rows.
                lam, vec = np.linalg.eigh(np.swapaxes(W, 1, 2) @ W)
                W = np.sqrt(np.clip(lam, 0.0, None))[..., None] * np.swapaxes(vec, 1, 2)
            W = W.reshape(k1 - k0, b, self._rows, self._cols.size)
        q_bias = dt[..., None] * noise_covariance(self.noise, 1.0)[BIAS_WALK]
        WT = None if W is None else np.ascontiguousarray(np.swapaxes(W, -1, -2))
        return _Chunk(blocks.top, top_t, Q, q_bias, W, WT)


@dataclass(frozen=True)
class _Chunk:
    top: Array  # (C, b, 9, 15)
    top_t: Array  # (C, b, 15, 9), contiguous (numpy's batched matmul is slow on transposed views)
    Q: Array  # (C, b, 9, 9)
    q_bias: Array  # (C, b, 6): bias random-walk variances of the step
    W: Array | None  # (C, b, rows, m): whitened measurement rows over the touched columns
    WT: Array | None  # (C, b, m, rows), contiguous


@dataclass(frozen=True)
class _Nominal:
    """The filter's nominal states along each (sorted, padded) trajectory, time-major (N, B, ...)."""

    r: Array
    R: Array
    f: Array
    w: Array
    dt: Array
    Phi: Array  # (N-1, B, 3, 3): Exp of the mean body rate times dt of each step

    @staticmethod
    def build(trajectories: Sequence[Trajectory], n_max: int) -> _Nominal:
        lengths = np.array([len(tr) for tr in trajectories], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(lengths[:-1])])
        t_all = np.concatenate([tr.t for tr in trajectories])
        R_all = np.concatenate([tr.R for tr in trajectories])
        a_all = np.concatenate([tr.a for tr in trajectories])
        w_all = np.concatenate([tr.omega for tr in trajectories])
        f_all = np.einsum("nji,nj->ni", R_all, a_all - GRAVITY_W)  # Trajectory.specific_force
        # Sample k of trajectory i, held at its last sample past its end: (N, B) flat indices.
        k = np.arange(n_max)[:, None]
        idx = offsets + np.minimum(k, lengths - 1)
        f = f_all[idx]
        w = w_all[idx]
        dt = np.where(k[:-1] < lengths - 1, np.diff(t_all[idx], axis=0), 1.0)
        r = np.empty((n_max, len(trajectories), 3))
        v = np.empty_like(r)
        R = np.empty((n_max, len(trajectories), 3, 3))
        r[0] = np.concatenate([tr.p[:1] for tr in trajectories])
        v[0] = np.concatenate([tr.v[:1] for tr in trajectories])
        R[0] = R_all[offsets]
        Phi = np.empty((n_max - 1, len(trajectories), 3, 3))
        if n_max > 1:
            Phi[:] = so3.exp(0.5 * (w[:-1] + w[1:]) * dt[..., None])
            for j in range(n_max - 1):
                R[j + 1] = R[j] @ Phi[j]
            a = (R @ f[..., None])[..., 0] + GRAVITY_W
            d = dt[..., None]
            dv = 0.5 * (a[:-1] + a[1:]) * d
            v[1:] = v[:1] + np.cumsum(dv, axis=0)
            dr = v[:-1] * d + (a[:-1] / 3.0 + a[1:] / 6.0) * d * d
            r[1:] = r[:1] + np.cumsum(dr, axis=0)
        return _Nominal(r, R, f, w, dt, Phi)


def _checked(P0: Array, index: IntArray) -> Array:
    """:func:`~imu_ipp_ros.core.checks.check_covariance` of a batch ``P0`` (b, 21, 21) at once (finite, symmetric to
    1e-9 relative, one batched Cholesky), symmetrized; ``index[i]`` names ``P0[i]`` in errors.

    Raises:
        CovarianceError: as :func:`~imu_ipp_ros.core.checks.check_covariance` for the first defective matrix.
    """
    Pt = np.swapaxes(P0, 1, 2)
    with np.errstate(invalid="ignore"):
        scale = np.maximum(np.abs(P0).max(axis=(1, 2)), np.finfo(float).tiny)
        asym = np.abs(P0 - Pt).max(axis=(1, 2)) / scale
    if np.all(asym <= 1e-9):  # False for any NaN/inf
        P = 0.5 * (P0 + Pt)
        try:
            np.linalg.cholesky(P)
            return P
        except np.linalg.LinAlgError:
            pass
    # Some matrix is defective: the per-matrix check names it (first in batch order).
    return np.stack(
        [check_covariance(f"P0[{i}]", M, STATE_DIM) for M, i in zip(P0, index, strict=True)]
    )


def _cholesky_left_solve(S: Array, V: Array) -> Array:
    """``Z = L⁻¹ V`` with ``S = L Lᵀ`` (batched Cholesky), so that ``Vᵀ S⁻¹ V = Zᵀ Z``.

    numpy has no batched triangular solve and its per-matrix LAPACK calls cost more than the work
    here, so ``L⁻¹`` is formed in closed form: with ``L = D (I - N)`` (``D`` its diagonal, ``N``
    strictly lower triangular, hence nilpotent), ``(I - N)⁻¹ = (I + N)(I + N²)(I + N⁴)…`` exactly
    once ``2^k ≥ m``: a handful of tiny batched products instead of ``m`` substitution steps.

    Args:
        S: symmetric positive definite matrices, (b, m, m) (here ``I + W P_cc Wᵀ`` ≥ I, so ``L``
            is well conditioned).
        V: right-hand sides, (b, m, n).

    Raises:
        EstimationError: when ``S`` is not positive definite (a non-finite covariance).
    """
    try:
        L = np.linalg.cholesky(S)
    except np.linalg.LinAlgError:
        raise EstimationError("forecast innovation covariance is not positive definite") from None
    m = S.shape[-1]
    d = 1.0 / np.diagonal(L, axis1=1, axis2=2)
    eye = np.eye(m)
    N = eye - L * d[:, :, None]  # I - D⁻¹ L, strictly lower
    inverse = eye + N
    power = 2
    while power < m:
        N = N @ N
        inverse = inverse @ (eye + N)
        power *= 2
    return (inverse * d[:, None, :]) @ V  # L⁻¹ = (I - N)⁻¹ D⁻¹
