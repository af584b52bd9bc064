"""The compiled forecast kernel: the whole covariance recursion of a batch of trajectories in one
call, parallel over the trajectories (:mod:`.forecast` prepares its inputs and reads its outputs).

Per trajectory and per filter step the kernel does, in place on one 21×21 ``P`` held in cache:

1. the filter's nominal state (the trajectory's first state dead-reckoned with the noise-free,
   bias-corrected IMU reading of the motion, as :func:`imu.strapdown_step`);
2. the non-identity blocks of ``F`` (:func:`eskf.transition_blocks`): ``F = E + D`` with ``E`` the
   identities and ``dt I`` of rows ``δr, δv`` and ``D`` dense over rows ``δr, δv, δθ`` × columns
   ``δθ, δb_f, δb_ω`` (9×9), and ``Q = G Σ Gᵀ`` whose ``G`` rows are ``D``'s bias columns;
3. the structured prediction ``P ← F P Fᵀ + Q`` (eq. 15): only rows and columns ``δr, δv, δθ``
   change, ``F P`` costs a 9×9 by 9×21 product instead of two 21³ ones;
4. every ``update_every`` steps the whitened measurement update (eq. 16) with zero innovation:
   the visible landmarks' rows ``W = R^{-1/2} H[:, c]`` over the sensors' columns ``c``,
   ``P ← P - Zᵀ Z`` with ``Z = L⁻¹ W P[c, :]`` and ``L Lᵀ = I + W P_cc Wᵀ`` (≥ I, so the
   Cholesky factor is well conditioned) — the Kalman update ``P - P Hᵀ (H P Hᵀ + R)⁻¹ H P``.
   More visible rows than columns (many camera features) are first replaced by the square root
   of their information ``Wᵀ W`` (an eigendecomposition), so ``L`` is at most ``len(c)`` square.

Each changed block is mirrored (or averaged with its transpose) after the step, so ``P`` stays
exactly symmetric. Step 4's sensor rows and update are compiled in :mod:`.forecast_update` (for
:class:`~.sensors.RangeSensor` and :class:`~.sensors.PinholeCamera`; its two large products call
BLAS from the compiled code), so no per-step work is left to numpy.

:func:`forecast_slot` forecasts every ``slots``-th trajectory of the batch sorted by length;
:func:`forecast_parallel` runs ``slots`` of them in parallel (one per thread: balanced, and a
trajectory's result does not depend on the thread count), ``forecast_slot(0, 1, ...)`` all of them
on the calling thread. Launch them through :func:`.forecast_threads.launch`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit, prange

from ..checks import Array
from ..so3_compiled import FASTMATH, exp_and_right_jacobian, mat3
from .forecast_update import camera_rows, cholesky, range_rows, update
from .state import STATE_DIM

STATUS_OK = 0
STATUS_NOT_PD = 1  # the innovation covariance of an update was not positive definite (NaN input)
STATUS_BAD_PRIOR = 2  # the trajectory's P0 is not finite, symmetric (1e-9 relative) and PD

PRIOR_RTOL = 1e-9  # asymmetry tolerated in a P0, relative to max |P0| (as checks.check_covariance)


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _rotation_step(w: Array, k: int, dt: float, small: float, Phi: Array, J: Array) -> None:
    """``Φ = Exp(φ)`` and ``J = J_r(φ)`` of ``φ = (ω_k + ω_k+1) dt / 2`` into ``Phi``, ``J``.
    Samples are read by index: a slice in the step loop would cost a reference count per step."""
    p0 = 0.5 * (w[k, 0] + w[k + 1, 0]) * dt
    p1 = 0.5 * (w[k, 1] + w[k + 1, 1]) * dt
    p2 = 0.5 * (w[k, 2] + w[k + 1, 2]) * dt
    exp_and_right_jacobian(p0, p1, p2, small, Phi, J)


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _accel(R: Array, f: Array, k: int, gravity: Array, out: Array) -> None:
    """World acceleration ``R f_k + g`` of the nominal state [m/s^2]."""
    for i in range(3):
        out[i] = R[i, 0] * f[k, 0] + R[i, 1] * f[k, 1] + R[i, 2] * f[k, 2] + gravity[i]


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _transition(
    R: Array, R1: Array, Phi: Array, J: Array, f: Array, k: int, dt: float, D: Array, C: Array
) -> None:
    """The dense part ``D`` (9×9: rows δr, δv, δθ; columns δθ, δb_f, δb_ω) of ``F`` for the step
    from sample ``k`` of the specific forces ``f``, as :func:`eskf.transition_blocks` (see
    :class:`eskf.TransitionBlocks`); ``C`` is 3×3 scratch."""
    f10, f11, f12 = f[k + 1, 0], f[k + 1, 1], f[k + 1, 2]
    # g = Φ f1; rows δr take R [2 f0 + g]×, rows δv R [f0 + g]× (row i of M [x]× is M[i] × x).
    g0 = Phi[0, 0] * f10 + Phi[0, 1] * f11 + Phi[0, 2] * f12
    g1 = Phi[1, 0] * f10 + Phi[1, 1] * f11 + Phi[1, 2] * f12
    g2 = Phi[2, 0] * f10 + Phi[2, 1] * f11 + Phi[2, 2] * f12
    y0, y1, y2 = f[k, 0] + g0, f[k, 1] + g1, f[k, 2] + g2
    x0, x1, x2 = 2.0 * f[k, 0] + g0, 2.0 * f[k, 1] + g1, 2.0 * f[k, 2] + g2
    sr = -dt * dt / 6.0
    sv = -0.5 * dt
    for i in range(3):
        D[i, 0] = sr * (R[i, 1] * x2 - R[i, 2] * x1)
        D[i, 1] = sr * (R[i, 2] * x0 - R[i, 0] * x2)
        D[i, 2] = sr * (R[i, 0] * x1 - R[i, 1] * x0)
        D[3 + i, 0] = sv * (R[i, 1] * y2 - R[i, 2] * y1)
        D[3 + i, 1] = sv * (R[i, 2] * y0 - R[i, 0] * y2)
        D[3 + i, 2] = sv * (R[i, 0] * y1 - R[i, 1] * y0)
        # C = R1 [f1]× J (= -N1 / dt).
        m0 = R1[i, 1] * f12 - R1[i, 2] * f11
        m1 = R1[i, 2] * f10 - R1[i, 0] * f12
        m2 = R1[i, 0] * f11 - R1[i, 1] * f10
        for j in range(3):
            C[i, j] = m0 * J[0, j] + m1 * J[1, j] + m2 * J[2, j]
    for i in range(3):
        for j in range(3):
            D[i, 3 + j] = (2.0 * R[i, j] + R1[i, j]) * sr
            D[i, 6 + j] = C[i, j] * (dt * dt * dt / 6.0)
            D[3 + i, 3 + j] = (R[i, j] + R1[i, j]) * sv
            D[3 + i, 6 + j] = C[i, j] * (0.5 * dt * dt)
            D[6 + i, j] = Phi[j, i]
            D[6 + i, 3 + j] = 0.0
            D[6 + i, 6 + j] = -J[i, j] * dt


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _predict(
    P: Array, D: Array, dt: float, sigma: Array, q_bias: Array, FP: Array, DG: Array
) -> None:
    """``P ← F P Fᵀ + Q`` in place, ``F = E + D`` (module docstring), ``Q = G diag(σ) Gᵀ`` with
    ``G`` = columns δb_f, δb_ω of ``D``; then the bias random walk ``q_bias`` on the bias diagonal.

    The 9×9 by 9×21 product ``D P[6:15, :]`` is one BLAS call (twice as fast as the loop at this
    size, see :func:`.forecast_update.update`); the 9×9 block's loops accumulate independent
    entries along contiguous rows. ``FP`` (9, 21) and ``DG`` (9, 9) are scratch."""
    n = STATE_DIM
    # FP = F[0:9, 0:15] P[0:15, :] = D P[6:15, :] (BLAS, as in forecast_update.update) + E's rows.
    np.dot(D, P[6:15], FP)
    for a in range(3):
        for j in range(n):
            FP[a, j] += P[a, j] + dt * P[a + 3, j]
    for a in range(3, 6):
        for j in range(n):
            FP[a, j] += P[a, j]
    # Rows/columns δr, δv, δθ against the others: F P (the lower-right block is unchanged).
    for a in range(9):
        for j in range(9, n):
            P[a, j] = FP[a, j]
            P[j, a] = FP[a, j]
    # The 9×9 block (F P) Fᵀ + Q = E-part + (FP[:, 6:15] + D[:, 3:9] σ) Dᵀ, with Dᵀ in DG.
    for k in range(9):
        for b in range(9):
            DG[k, b] = D[b, k]
    for a in range(9):
        for b in range(9):
            P[a, b] = FP[a, b] if b < 6 else 0.0
        for b in range(3):
            P[a, b] += dt * FP[a, b + 3]
        for k in range(9):
            coef = FP[a, 6 + k]
            if k >= 3:
                coef += D[a, k] * sigma[k - 3]
            for b in range(9):
                P[a, b] += coef * DG[k, b]
    # Symmetric up to rounding: keep the mean.
    for a in range(9):
        for b in range(a):
            mean = 0.5 * (P[a, b] + P[b, a])
            P[a, b] = mean
            P[b, a] = mean
    for k in range(6):
        P[9 + k, 9 + k] += q_bias[k]


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _load_prior(P0: Array, P: Array, L: Array) -> bool:
    """``P = (P0 + P0ᵀ) / 2`` if ``P0`` is finite, symmetric to :data:`PRIOR_RTOL` relative and
    positive definite (its Cholesky factor, into scratch ``L``, exists); else False. The checks of
    :func:`~imu_ipp_ros.core.checks.check_covariance`, here at the cost of about one filter step
    instead of a batched numpy pass per call (the caller names the defect when one is found)."""
    n = STATE_DIM
    scale = 0.0
    asym = 0.0
    for i in range(n):
        for j in range(n):
            x = P0[i, j]
            if not np.isfinite(x):
                return False
            scale = max(scale, abs(x))
            asym = max(asym, abs(x - P0[j, i]))
    if asym > PRIOR_RTOL * max(scale, 1e-300):
        return False
    for i in range(n):
        for j in range(n):
            P[i, j] = 0.5 * (P0[i, j] + P0[j, i])
    return cholesky(P, L, n)


@njit(cache=True, nogil=True, parallel=True)
def forecast_parallel(slots: int, *args: Any) -> None:
    """:func:`forecast_slot` ``(slot, slots, *args)`` for every slot, one per thread (the parallel
    loop holds only the call: numba compiles a large parallel body far slower than a serial one)."""
    for slot in prange(slots):
        forecast_slot(slot, slots, *args)


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def forecast_slot(
    slot: int,
    slots: int,
    P0: Array,
    t: Array,
    R: Array,
    f: Array,
    w: Array,
    p0: Array,
    v0: Array,
    offsets: Array,
    lengths: Array,
    order: Array,
    gravity: Array,
    small_angle: float,
    noise: Array,
    update_every: int,
    c: Array,
    R_IS: Array,
    beacons: Array,
    beacon_cols: Array,
    features: Array,
    feature_cols: Array,
    cols: Array,
    P_out: Array,
    variances: Array,
    status: Array,
) -> None:
    """Forecast trajectories ``order[slot::slots]`` (module docstring): samples ``t, R, f, w`` of
    all trajectories concatenated (trajectory ``i`` at ``offsets[i]``, ``lengths[i]`` samples,
    starting at ``p0[i], v0[i]``), ``P0`` (1 or B, 21, 21), ``noise`` = ``Σ_ε`` of a 1 s step
    (12,), sensors as :func:`~.forecast_update.range_rows` / :func:`~.forecast_update.camera_rows`,
    ``cols`` the columns their rows touch. Writes ``P_out`` (B, 21, 21), ``variances`` (B, N, 21)
    and ``status`` (B,)."""
    B = lengths.size
    n_max = variances.shape[1]
    m = cols.size
    rows = max(beacons.shape[0] + 2 * features.shape[0], m)
    P = np.empty((STATE_DIM, STATE_DIM))
    L = np.empty((STATE_DIM, STATE_DIM))
    FP = np.empty((9, STATE_DIM))
    D = np.empty((9, 9))
    DG = np.empty((9, 9))
    W = np.zeros((rows, max(m, 1)))
    V = np.empty((max(m, 1), STATE_DIM))
    S = np.empty((max(m, 1), max(m, 1)))
    WT = np.empty((max(m, 1), max(m, 1)))
    Pc = np.empty((max(m, 1), STATE_DIM))
    ZZ = np.empty((STATE_DIM, STATE_DIM))
    Phi = np.empty((3, 3))
    J = np.empty((3, 3))
    Rn = np.empty((3, 3))
    R1 = np.empty((3, 3))
    C = np.empty((3, 3))
    sigma = np.empty(6)
    q_bias = np.empty(6)
    r = np.empty(3)
    vel = np.empty(3)
    a0 = np.empty(3)
    a1 = np.empty(3)
    for idx in range(slot, B, slots):
        i = order[idx]
        if not _load_prior(P0[i if P0.shape[0] > 1 else 0], P, L):
            status[i] = STATUS_BAD_PRIOR
            continue
        o = offsets[i]
        n = lengths[i]
        for j in range(STATE_DIM):
            variances[i, 0, j] = P[j, j]
        r[:] = p0[i]
        vel[:] = v0[i]
        for j in range(3):
            for jj in range(3):
                Rn[j, jj] = R[o, j, jj]
        _accel(Rn, f, o, gravity, a0)
        status[i] = STATUS_OK
        for k in range(n - 1):
            dt = t[o + k + 1] - t[o + k]
            _rotation_step(w, o + k, dt, small_angle, Phi, J)
            mat3(Rn, Phi, R1)
            _accel(R1, f, o + k + 1, gravity, a1)
            _transition(Rn, R1, Phi, J, f, o + k, dt, D, C)
            for j in range(6):
                sigma[j] = noise[j] / dt  # white noise averaged over the step
                q_bias[j] = noise[6 + j] * dt  # bias random-walk increments
            _predict(P, D, dt, sigma, q_bias, FP, DG)
            for j in range(3):
                r[j] += vel[j] * dt + (a0[j] / 3.0 + a1[j] / 6.0) * dt * dt
                vel[j] += 0.5 * (a0[j] + a1[j]) * dt
            for j in range(3):
                a0[j] = a1[j]
                for jj in range(3):
                    Rn[j, jj] = R1[j, jj]
            if m > 0 and (k + 1) % update_every == 0:
                nv = range_rows(r, Rn, c, beacons, beacon_cols, W, 0)
                nv = camera_rows(r, Rn, c, R_IS, features, feature_cols, W, nv)
                if nv > 0 and not update(P, W, nv, cols, V, S, WT, Pc, ZZ):
                    status[i] = STATUS_NOT_PD
                    break
            for j in range(STATE_DIM):
                variances[i, k + 1, j] = P[j, j]
        for k in range(n, n_max):
            for j in range(STATE_DIM):
                variances[i, k, j] = variances[i, n - 1, j]
        P_out[i] = P
