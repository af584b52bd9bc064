"""Minimum-snap trajectories: the paper's baseline (Mellinger & Kumar 2011), solved in closed form.

Through waypoints ``x_0 … x_{M-1}`` at knot times ``t_0 < … < t_{M-1}``, each of the M - 1 segments
is a degree-7 polynomial (the Euler–Lagrange solution of ``min ∫ (x'''')² dt`` is ``x^{(8)} = 0``).
Following Richter, Bry & Roy, "Polynomial Trajectory Planning for Aggressive Quadrotor Flight in
Dense Indoor Environments" (ISRR 2013), §3, the unknowns are the derivatives of orders 0–3 at every
knot, shared by the two segments that meet there (so the result is C³ by construction); a segment's
cost is a quadratic form in its 8 end derivatives, ``J_i = d_iᵀ A⁻ᵀ Q A⁻¹ d_i``; with the waypoints and
the end conditions fixed (``d_F``), the free interior derivatives ``d_P`` minimize the sum in closed
form, ``d_P = -R_PP⁻¹ R_FPᵀ d_F`` (Richter eq. 8). Optimality makes snap continuous too.

Every segment is written in its normalized time ``s = (t - t_i) / h_i ∈ [0, 1]``, so ``A`` and ``Q``
are constant matrices and ``h_i`` only scales them (``J_i = h_i^{-7} ∫_0^1 (d⁴x/ds⁴)² ds``), which
keeps the problem well conditioned whatever the segment durations.
"""

from __future__ import annotations

from math import factorial

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from ..checks import Array, check_array
from ..errors import InputError, NonFiniteError, TimestampError, TrajectoryError
from .connectors import BoundaryConnector, BoundaryWeights

DEGREE = 7
"""Polynomial degree of a minimum-snap segment."""
_NC = DEGREE + 1  # coefficients per segment
_NK = _NC // 2  # derivative orders 0..3 fixed at each knot


def polynomial_basis(s: ArrayLike, order: int) -> Array:
    """``d^order/ds^order`` of the monomials ``s^0 … s^7`` at ``s``, shape (n, 8)."""
    x = np.asarray(s, dtype=np.float64).reshape(-1, 1)
    j = np.arange(_NC)
    fall = np.array([factorial(k) / factorial(k - order) if k >= order else 0.0 for k in j])
    power = np.clip(j - order, 0, None)
    return fall * x**power


def _boundary_matrix() -> Array:
    """(8, 8) map from coefficients to [orders 0..3 at s = 0, orders 0..3 at s = 1]."""
    rows = [polynomial_basis([0.0], k)[0] for k in range(_NK)]
    rows += [polynomial_basis([1.0], k)[0] for k in range(_NK)]
    return np.array(rows)


def _snap_gram() -> Array:
    """(8, 8) ``∫_0^1 (d⁴ s^i/ds⁴)(d⁴ s^j/ds⁴) ds``."""
    Q = np.zeros((_NC, _NC))
    c = np.array([factorial(k) / factorial(k - 4) if k >= 4 else 0.0 for k in range(_NC)])
    for i in range(4, _NC):
        for j in range(4, _NC):
            Q[i, j] = c[i] * c[j] / (i + j - 7)
    return Q


_A_INV = np.linalg.inv(_boundary_matrix())
_Q = _snap_gram()
_M = _A_INV.T @ _Q @ _A_INV  # cost as a quadratic form in normalized end derivatives


class PiecewisePolynomial:
    """A piecewise degree-7 polynomial in D dimensions (the result of :func:`minimum_snap`).

    Args:
        knots: (M,) strictly increasing knot times [s].
        coeffs: (M - 1, 8, D) monomial coefficients of each segment in its normalized time
            ``s = (t - knots[i]) / (knots[i+1] - knots[i])``.
    """

    def __init__(self, knots: ArrayLike, coeffs: ArrayLike) -> None:
        self.knots = np.array(knots, dtype=np.float64, copy=True)
        self.coeffs = np.array(coeffs, dtype=np.float64, copy=True)
        if self.coeffs.ndim != 3 or self.coeffs.shape[:2] != (self.knots.size - 1, _NC):
            raise InputError(
                f"coeffs must have shape ({self.knots.size - 1}, {_NC}, D), got {self.coeffs.shape}"
            )
        self.knots.setflags(write=False)
        self.coeffs.setflags(write=False)
        self._h = np.diff(self.knots)

    @property
    def t_start(self) -> float:
        return float(self.knots[0])

    @property
    def t_end(self) -> float:
        return float(self.knots[-1])

    @property
    def dim(self) -> int:
        """Number of dimensions D."""
        return int(self.coeffs.shape[2])

    def evaluate(self, t: ArrayLike, order: int = 0) -> Array:
        """The ``order``-th time derivative at times ``t`` (inside the knot range), (len(t), D).

        Raises:
            TrajectoryError: for a time outside ``[t_start, t_end]`` (1e-9 s slack) or a bad order.
        """
        if int(order) != order or not 0 <= order <= DEGREE:
            raise TrajectoryError(f"order must be an integer in [0, {DEGREE}], got {order}")
        tq = np.asarray(t, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(tq)):
            raise NonFiniteError("evaluate() times contain NaN or inf")
        if tq.size and (tq.min() < self.t_start - 1e-9 or tq.max() > self.t_end + 1e-9):
            raise TrajectoryError(
                f"times [{tq.min():.9g}, {tq.max():.9g}] s leave the polynomial's "
                f"[{self.t_start:.9g}, {self.t_end:.9g}] s"
            )
        k = np.clip(np.searchsorted(self.knots, tq, side="right") - 1, 0, self._h.size - 1)
        h = self._h[k]
        s = (tq - self.knots[k]) / h
        basis = polynomial_basis(s, int(order))
        return np.einsum("nj,njd->nd", basis, self.coeffs[k]) / h[:, None] ** order

    def cost(self) -> float:
        """``∫ Σ_d (d⁴x_d/dt⁴)² dt`` over the whole polynomial [unit² / s^7]."""
        per_segment = np.einsum("sid,ij,sjd->s", self.coeffs, _Q, self.coeffs)
        return float(np.sum(per_segment / self._h**7))


def _end_values(x: ArrayLike | None, D: int, name: str) -> Array:
    """An end derivative, flattened to (D,) like a waypoint and checked; zeros when ``None``."""
    return np.zeros(D) if x is None else check_array(name, np.ravel(x), (D,))


def minimum_snap(
    waypoints: ArrayLike,
    times: ArrayLike,
    *,
    start_v: ArrayLike | None = None,
    start_a: ArrayLike | None = None,
    start_j: ArrayLike | None = None,
    end_v: ArrayLike | None = None,
    end_a: ArrayLike | None = None,
    end_j: ArrayLike | None = None,
) -> PiecewisePolynomial:
    """The minimum-snap piecewise polynomial through ``waypoints`` at ``times`` (module docstring).

    Args:
        waypoints: (M ≥ 2, D) points hit exactly [m].
        times: (M,) strictly increasing knot times [s].
        start_v, start_a, start_j: (D,) velocity [m/s], acceleration [m/s^2], jerk [m/s^3] at the
            first waypoint, zero when None; ``end_*`` likewise at the last.

    Returns:
        the C⁴ (snap-continuous) optimum, with ``cost()`` its snap cost.

    Raises:
        InputError: for a waypoint array that is not (M ≥ 2, D) or ``times`` not (M,);
            NonFiniteError for NaN; TimestampError for non-increasing or repeated times
            (a zero-duration segment).
    """
    pts = np.asarray(waypoints, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[0] < 2:
        raise InputError(f"waypoints must have shape (M >= 2, D), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise NonFiniteError("waypoints contain NaN or inf")
    M, D = pts.shape
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    if t.shape != (M,):
        raise InputError(f"times must have shape ({M},) like the waypoints, got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise NonFiniteError("times contain NaN or inf")
    h = np.diff(t)
    if np.any(h <= 0):
        k = int(np.argmax(h <= 0))
        what = "a zero-duration segment" if h[k] == 0 else "times going backwards"
        raise TimestampError(
            f"times must be strictly increasing: times[{k}] = {t[k]:.9g} s, "
            f"times[{k + 1}] = {t[k + 1]:.9g} s ({what})"
        )
    # Physical end derivatives d_phys relate to normalized ones by d_s = S d_phys, S = diag(h^k).
    S = h[:, None] ** np.tile(np.arange(_NK), 2)[None, :]  # (M-1, 8)
    blocks = (S[:, :, None] * _M[None] * S[:, None, :]) / h[:, None, None] ** 7
    n = _NK * M
    Rm = np.zeros((n, n))
    idx = _NK * np.arange(M - 1)[:, None] + np.arange(2 * _NK)[None, :]
    np.add.at(Rm, (idx[:, :, None], idx[:, None, :]), blocks)
    d = np.zeros((n, D))
    d[0::_NK] = pts
    for k, (x0, x1) in enumerate(((start_v, end_v), (start_a, end_a), (start_j, end_j)), start=1):
        d[k] = _end_values(x0, D, ("start_v", "start_a", "start_j")[k - 1])
        d[n - _NK + k] = _end_values(x1, D, ("end_v", "end_a", "end_j")[k - 1])
    free = np.zeros(n, dtype=bool)
    free[_NK:-_NK] = True
    free[_NK:-_NK:_NK] = False  # interior positions are fixed waypoints
    if np.any(free):
        rhs = -Rm[np.ix_(free, ~free)] @ d[~free]
        d[free] = scipy.linalg.cho_solve(scipy.linalg.cho_factor(Rm[np.ix_(free, free)]), rhs)
    seg = d[idx] * S[:, :, None]  # (M-1, 8, D) normalized end derivatives per segment
    return PiecewisePolynomial(t, np.einsum("ij,sjd->sid", _A_INV, seg))


class MinSnapConnector(BoundaryConnector):
    """The minimum-snap ``Connect`` with the interface of :class:`~imu_ipp_ros.core.trajectories.gp.GPConnector`.

    One segment with all end derivatives of orders 0–3 fixed: p, v, a from the states and jerk
    zero; the rotation vector ``φ`` (same scheme as the GP, ``core.trajectories.connectors``) with ``φ, φ'``
    from the poses and angular rates and ``φ'' = φ''' = 0``. Such a segment is the degree-7
    polynomial :func:`minimum_snap` returns for two waypoints with those end conditions.
    The trajectories carry no standard deviations.
    """

    position_orders = (0, 1, 2, 3)
    rotation_orders = (0, 1, 2, 3)

    def _compute_weights(self, s: Array, duration: float) -> BoundaryWeights:
        W = np.stack([polynomial_basis(s, o) @ _A_INV for o in range(3)])
        return BoundaryWeights(s=s, position=W, rotation=W[:2])
