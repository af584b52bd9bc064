"""Gaussian-process regression with derivative observations (paper §GPs for Continuous Trajectories).

A zero-mean GP ``ξ ~ GP(0, k)`` over time with the squared-exponential kernel

.. math:: k(t, t') = σ^2 \\exp(-(t - t')^2 / (2 ℓ^2)),

whose derivatives are GPs too (the paper's linear operators ``L_φ``, ``L_ζ``), and whose velocity
and acceleration observations enter through the linear functionals ``H_γ`` (paper eqs. after
``eq:operator``). :func:`se_kernel` gives every mixed-derivative block in closed form,
:class:`DerivativeGP` the exact joint posterior over any mix of position, velocity and acceleration
observations (one Gram matrix with all cross-covariance blocks), :func:`block_form_mean` the
paper's ``m_{i,j}`` form of eq. ``gp_mat`` (each observation type inverted on its own; see
docs/gp_block_form.md for how it differs), and :class:`GPConnector` the planner's ``Connect``.
"""

from __future__ import annotations

import warnings
from collections.abc import Hashable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.linalg
from numpy.polynomial.hermite_e import hermeval
from numpy.typing import ArrayLike, NDArray

from ..checks import Array
from ..config import check_fields, load_config, param_field
from ..errors import ConfigError, InputError, NonFiniteError, TrajectoryError
from .connectors import BoundaryConnector, BoundaryWeights, ConnectorConfig

MAX_ORDER = 2
"""Highest derivative order of an observation or a prediction (acceleration)."""

# Largest accepted error of a GP segment's end samples against its constraints, in normalized
# units (relative to the displacement): keeps chained segments continuous far below 1e-6.
_CONSTRAINT_TOL = 1e-8


class GramJitterWarning(UserWarning):
    """Jitter was added to the diagonal of an ill-conditioned Gram matrix (value in the message)."""


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise ConfigError(f"{name} must be a finite number > 0, got {value}")
    return value


def _check_order(order: int, name: str = "order") -> int:
    if int(order) != order or not 0 <= order <= MAX_ORDER:
        raise InputError(
            f"{name} must be 0, 1 or 2 (position, velocity, acceleration), got {order}"
        )
    return int(order)


def se_kernel(
    t1: ArrayLike,
    order1: int,
    t2: ArrayLike,
    order2: int,
    *,
    length_scale: float,
    variance: float,
) -> Array:
    """Covariance of the ``order1``-th derivative at ``t1`` with the ``order2``-th at ``t2``.

    ``∂^i_{t1} ∂^j_{t2} k(t1, t2) = σ² (-1)^i ℓ^{-(i+j)} He_{i+j}(u) exp(-u²/2)`` with
    ``u = (t1 - t2)/ℓ`` and ``He_n`` the probabilists' Hermite polynomials (``d^n/du^n e^{-u²/2} =
    (-1)^n He_n(u) e^{-u²/2}``); orders 0–2 need up to ``He_4``, the fourth mixed derivative.

    Args:
        t1: (n1,) times [s].
        order1: derivative order at ``t1`` (0 position, 1 velocity, 2 acceleration).
        t2: (n2,) times [s].
        order2: derivative order at ``t2``.
        length_scale: ℓ [s], > 0.
        variance: σ² [unit²], > 0.

    Returns:
        (n1, n2) covariance block [unit² / s^(order1 + order2)].
    """
    ell = _positive("length_scale", length_scale)
    var = _positive("variance", variance)
    i, j = _check_order(order1, "order1"), _check_order(order2, "order2")
    a = np.asarray(t1, dtype=np.float64).reshape(-1)
    b = np.asarray(t2, dtype=np.float64).reshape(-1)
    u = (a[:, None] - b[None, :]) / ell
    coef = np.zeros(i + j + 1)
    coef[-1] = 1.0
    sign = -1.0 if i % 2 else 1.0
    poly = np.asarray(hermeval(u, coef), dtype=np.float64)
    return var * sign * ell ** (-(i + j)) * poly * np.exp(-0.5 * u * u)


def _gram(
    ta: Array, oa: NDArray[np.int_], tb: Array, ob: NDArray[np.int_], ell: float, var: float
) -> Array:
    """Joint covariance of observations ``(ta, oa)`` with ``(tb, ob)``, all order pairs."""
    K = np.empty((ta.size, tb.size))
    for i in np.unique(oa):
        ri = oa == i
        for j in np.unique(ob):
            cj = ob == j
            K[np.ix_(ri, cj)] = se_kernel(
                ta[ri], int(i), tb[cj], int(j), length_scale=ell, variance=var
            )
    return K


def _observations(
    times: ArrayLike, orders: ArrayLike, noise_std: ArrayLike
) -> tuple[Array, NDArray[np.int_], Array]:
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    if t.size == 0:
        raise InputError("a GP needs at least one observation, got 0")
    if not np.all(np.isfinite(t)):
        raise NonFiniteError("observation times contain NaN or inf")
    o_raw = np.asarray(orders).reshape(-1)
    if o_raw.shape != t.shape:
        raise InputError(f"orders must have shape {t.shape} like times, got {o_raw.shape}")
    bad = ~np.isin(o_raw, (0, 1, 2))
    if np.any(bad):
        raise InputError(
            f"orders must be 0, 1 or 2 (position, velocity, acceleration), got {o_raw[bad][0]}"
        )
    o = o_raw.astype(int)
    noise = np.broadcast_to(np.asarray(noise_std, dtype=np.float64), t.shape).copy()
    if not np.all(np.isfinite(noise)) or np.any(noise < 0):
        raise InputError(f"noise_std must be finite and ≥ 0, got {noise.min()}")
    return t, o, noise


class DerivativeGP:
    """Exact GP posterior from position, velocity and acceleration observations (paper §GP).

    Internally time is scaled to ``τ = (t - t_ref) / ℓ`` so that the kernel has unit length scale
    and every Gram block is O(σ²) whatever the order (an order-k observation is multiplied by
    ``ℓ^k``); the Gram matrix ``K + Σ_e`` over all observations (with the cross-covariance blocks)
    is factorized by Cholesky in float64. When its condition number exceeds ``max_condition``, the
    smallest diagonal jitter that brings it back is added, reported in :attr:`jitter` (relative to
    σ²) and by a :class:`GramJitterWarning`; beyond ``max_jitter`` the fit fails.

    Args:
        length_scale: ℓ [s], > 0.
        variance: σ² [unit²], > 0 (prior variance of the position).
        max_condition: largest accepted condition number of the scaled Gram matrix.
        max_jitter: largest accepted jitter relative to σ² (0 forbids jitter).
    """

    def __init__(
        self,
        length_scale: float,
        variance: float,
        *,
        max_condition: float = 1e12,
        max_jitter: float = 1e-6,
    ) -> None:
        self.length_scale = _positive("length_scale", length_scale)
        self.variance = _positive("variance", variance)
        self.max_condition = _positive("max_condition", max_condition)
        if not (np.isfinite(max_jitter) and max_jitter >= 0):
            raise ConfigError(f"max_jitter must be finite and ≥ 0, got {max_jitter}")
        self.max_jitter = float(max_jitter)
        self.jitter = 0.0
        self.condition_number = float("nan")
        self._tau: Array | None = None
        self._values: Array | None = None

    # -- conditioning ---------------------------------------------------------------------------
    def factorize(self, times: ArrayLike, orders: ArrayLike, noise_std: ArrayLike = 0.0) -> None:
        """Build and factorize the Gram matrix of the observation layout (no values needed).

        Args:
            times: (n,) observation times [s] (repeats allowed: p and v at the same time).
            orders: (n,) observation orders, each 0, 1 or 2.
            noise_std: scalar or (n,) noise standard deviation of each observation, in its own
                unit ([m], [m/s], [m/s^2]), ≥ 0.

        Raises:
            TrajectoryError: when the Gram matrix stays ill-conditioned with ``max_jitter``.
        """
        t, o, noise = _observations(times, orders, noise_std)
        ell = self.length_scale
        t_ref = float(t.min())
        tau = (t - t_ref) / ell
        obs_scale = ell**o
        G = _gram(tau, o, tau, o, 1.0, self.variance)
        G[np.diag_indices_from(G)] += (noise * obs_scale) ** 2
        eig = np.linalg.eigvalsh(G)
        lam_min, lam_max = float(eig[0]), float(eig[-1])
        C = self.max_condition
        jitter = 0.0
        if lam_min <= 0 or lam_max / lam_min > C:
            # Smallest j with (λmax + j) / (λmin + j) <= C.
            jitter = (lam_max - C * lam_min) / (C - 1.0)
            rel = jitter / self.variance
            if rel > self.max_jitter:
                cond = lam_max / lam_min if lam_min > 0 else float("inf")
                raise TrajectoryError(
                    f"GP Gram matrix of {t.size} observations is ill-conditioned: condition "
                    f"number {cond:.3g} > max_condition {C:.3g}, and the jitter needed "
                    f"({rel:.3g}·σ²) exceeds max_jitter {self.max_jitter:.3g}; check for repeated "
                    "(time, order) observations or raise noise_std"
                )
            warnings.warn(
                f"GP Gram matrix of {t.size} observations is ill-conditioned (smallest eigenvalue "
                f"{lam_min:.3g}, largest {lam_max:.3g}); added jitter {rel:.3g}·σ² to its diagonal",
                GramJitterWarning,
                stacklevel=2,
            )
            G[np.diag_indices_from(G)] += jitter
        self._chol = scipy.linalg.cho_factor(G, lower=True)
        # Only a successful factorization replaces the previous conditioning.
        self.jitter = jitter / self.variance
        self.condition_number = (lam_max + jitter) / (lam_min + jitter)
        self._t_ref, self._tau, self._orders, self._obs_scale = t_ref, tau, o, obs_scale
        self._values = None

    def fit(
        self, times: ArrayLike, orders: ArrayLike, values: ArrayLike, noise_std: ArrayLike = 0.0
    ) -> DerivativeGP:
        """Condition on observations ``values`` (n,) or (n, D) of the given orders at ``times``.

        See :meth:`factorize` for ``times``, ``orders``, ``noise_std``. Returns ``self``.
        """
        self.factorize(times, orders, noise_std)
        assert self._tau is not None
        y = np.asarray(values, dtype=np.float64)
        if y.ndim not in (1, 2) or y.shape[0] != self._tau.size:
            raise InputError(
                f"values must have shape ({self._tau.size},) or ({self._tau.size}, D), got {y.shape}"
            )
        if not np.all(np.isfinite(y)):
            raise NonFiniteError("observation values contain NaN or inf")
        self._values = y.copy()
        return self

    # -- prediction ------------------------------------------------------------------------------
    def posterior_weights(
        self, times: ArrayLike, order: int, *, diagonal: bool = False
    ) -> tuple[Array, Array]:
        """``W`` (m, n) with ``mean = W @ values`` and the posterior covariance (m, m).

        Both in physical units: the mean of the ``order``-th derivative at ``times`` [s] is
        ``W @ values`` for any values of the factorized layout; the covariance is independent of
        the values (GP property). With ``diagonal`` only the variances (m,) are computed (O(m n²)
        instead of O(m² n)).
        """
        if self._tau is None:
            raise TrajectoryError("the GP has no observations: call fit() or factorize() first")
        o = _check_order(order)
        ts = np.asarray(times, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(ts)):
            raise NonFiniteError("prediction times contain NaN or inf")
        tau = (ts - self._t_ref) / self.length_scale
        Ks = _gram(tau, np.full(tau.size, o), self._tau, self._orders, 1.0, self.variance)
        A = scipy.linalg.cho_solve(self._chol, Ks.T).T  # K(t*, t) [K(t, t) + Σ_e]⁻¹, scaled
        out_scale = self.length_scale ** (-o)
        W = A * self._obs_scale[None, :] * out_scale
        if diagonal:
            prior_var = se_kernel([0.0], o, [0.0], o, length_scale=1.0, variance=self.variance)
            return W, (prior_var[0, 0] - np.einsum("ij,ij->i", A, Ks)) * out_scale**2
        prior = se_kernel(tau, o, tau, o, length_scale=1.0, variance=self.variance)
        cov = prior - A @ Ks.T
        return W, 0.5 * (cov + cov.T) * out_scale**2

    def predict(self, times: ArrayLike, order: int = 0) -> tuple[Array, Array]:
        """Posterior mean and covariance of the ``order``-th derivative at ``times`` [s].

        Returns:
            mean (m,) or (m, D) like the fitted values [unit / s^order], and covariance (m, m)
            [unit² / s^(2 order)] (shared by the D columns, which have the same kernel).
        """
        if self._values is None:
            raise TrajectoryError("the GP has no observation values: call fit() first")
        W, cov = self.posterior_weights(times, order)
        return W @ self._values, cov


def block_form_mean(
    times: ArrayLike,
    orders: ArrayLike,
    values: ArrayLike,
    noise_std: ArrayLike,
    times_star: ArrayLike,
    order_star: int,
    *,
    length_scale: float,
    variance: float,
) -> Array:
    """The paper's block form (eq. ``gp_mat``): ``Σ_j m_{i,j} γ^{(j)}`` with each observation type
    ``j`` inverted on its own, ``m_{i,j} = L_i K(t*, t_j) H_j [H_j K(t_j, t_j) H_j + Σ_e]^{-1}``.

    It drops the cross-covariances between observation types from the Gram matrix, so it is *not*
    the GP posterior; kept to quantify the difference (docs/gp_block_form.md).

    Returns:
        (m,) or (m, D) mean of the ``order_star``-th derivative at ``times_star``.
    """
    t, o, noise = _observations(times, orders, noise_std)
    y = np.asarray(values, dtype=np.float64)
    ts = np.asarray(times_star, dtype=np.float64).reshape(-1)
    os = _check_order(order_star, "order_star")
    kw = {"length_scale": length_scale, "variance": variance}
    mean = np.zeros((ts.size, *y.shape[1:]))
    for j in np.unique(o):
        sel = o == j
        G = se_kernel(t[sel], int(j), t[sel], int(j), **kw) + np.diag(noise[sel] ** 2)
        Ks = se_kernel(ts, os, t[sel], int(j), **kw)
        mean += Ks @ scipy.linalg.cho_solve(scipy.linalg.cho_factor(G, lower=True), y[sel])
    return mean


@dataclass(frozen=True)
class GPConfig:
    """GP hyperparameters of :class:`GPConnector` (``config/trajectory.yaml``, section ``gp``);
    each field's description and range: its ``param_field``."""

    length_scale_ratio: float = param_field(
        0.5,
        "Length scale l = ratio * T for a segment of duration T, used when length_scale is unset "
        "[-]; above 2 the Gram matrix of the boundary constraints is near singular",
        low=0.05,
        high=2.0,
    )
    length_scale: float | None = param_field(
        None,
        "Fixed length scale l for every segment [s]; unset: derived from the duration",
        low=1e-6,
        high=3600.0,
    )
    position_std: float = param_field(
        0.3, "Prior std of the displacement per axis [m]", low=1e-9, high=100.0
    )
    rotation_std: float = param_field(
        0.5, "Prior std of the rotation vector per axis [rad]", low=1e-9, high=100.0
    )
    constraint_noise: float = param_field(
        1e-8,
        "Noise std of every boundary constraint relative to the prior std, in normalized time "
        "(an order-k constraint's physical noise std is constraint_noise * std / T^k) [-]",
        low=0.0,
        high=1e-3,
        low_open=True,
    )

    def __post_init__(self) -> None:
        check_fields(self, "gp")


@dataclass(frozen=True)
class TrajectoryFile:
    """The sections of ``config/trajectory.yaml``."""

    connector: ConnectorConfig = field(default_factory=ConnectorConfig)
    gp: GPConfig = field(default_factory=GPConfig)


def load_trajectory_config(path: str | Path) -> tuple[ConnectorConfig, GPConfig]:
    """Read ``config/trajectory.yaml`` (sections ``connector`` and ``gp``).

    Raises:
        ConfigError: for a missing or unreadable file, an unknown section or key, or a bad value.
    """
    sections = load_config(TrajectoryFile, path)
    return sections.connector, sections.gp


class GPConnector(BoundaryConnector):
    """The paper's GP ``Connect``: p, v, a at both ends per position axis; φ, φ' per rotation axis.

    Per segment of duration T the GP lives in normalized time ``s = t/T`` with length scale
    ``ℓ/T`` (constant when ℓ is derived from T), so all segments of the same sample count share
    one Gram matrix, one Cholesky factor and one prediction matrix (cached). The trajectory's
    ``p_std``, ``v_std``, ``a_std`` are the posterior standard deviations (zero-ish at the ends,
    largest mid-segment).

    Args:
        config: sampling and time allocation.
        gp: hyperparameters.
    """

    position_orders = (0, 1, 2)
    rotation_orders = (0, 1)

    def __init__(self, config: ConnectorConfig | None = None, gp: GPConfig | None = None) -> None:
        super().__init__(config)
        self.gp = GPConfig() if gp is None else gp

    def _length_ratio(self, duration: float) -> float:
        ell = self.gp.length_scale
        return self.gp.length_scale_ratio if ell is None else ell / duration

    def _weights_identity(self) -> Hashable:
        return (super()._weights_identity(), self.gp)

    def _weights_key(self, duration: float) -> Hashable:
        return (round(duration * self.rate_hz, 9), round(self._length_ratio(duration), 12))

    def _posterior(
        self, s: Array, duration: float, std: float, orders: tuple[int, ...], out: int
    ) -> tuple[Array, Array]:
        gp = DerivativeGP(self._length_ratio(duration), std * std)
        k = len(orders)
        gp.factorize(np.repeat([0.0, 1.0], k), np.tile(orders, 2), self.gp.constraint_noise * std)
        Ws, var = [], []
        for o in range(out):
            W, v = gp.posterior_weights(s, o, diagonal=True)
            Ws.append(W)
            var.append(v)
        # The ends must reproduce their constraints (continuity at the joints): row s = 0 of the
        # order-o map must pick the start's order-o value, row s = 1 the end's.
        eye = np.eye(2 * k)
        worst = max(
            float(np.abs(Ws[o][[0, -1]] - eye[[i, k + i]]).max())
            for i, o in enumerate(orders)
            if o < out
        )
        if worst > _CONSTRAINT_TOL:
            raise TrajectoryError(
                f"GP segment does not reproduce its boundary constraints (error {worst:.3g} > "
                f"{_CONSTRAINT_TOL:g}) with length_scale/T = {self._length_ratio(duration):.6g} "
                f"and constraint_noise {self.gp.constraint_noise:g}: lower one of them"
            )
        return np.stack(Ws), np.stack(var)

    def _compute_weights(self, s: Array, duration: float) -> BoundaryWeights:
        Wp, var = self._posterior(s, duration, self.gp.position_std, self.position_orders, 3)
        Wr, _ = self._posterior(s, duration, self.gp.rotation_std, self.rotation_orders, 2)
        std = np.sqrt(np.clip(var, 0.0, None))  # round-off makes the end variances ~ -1e-17
        return BoundaryWeights(s=s, position=Wp, rotation=Wr, position_std=std)
