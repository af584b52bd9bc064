"""Minimum snap (core.trajectories.minsnap), the time allocation, and GP vs minimum snap accelerations."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.integrate import quad

from imu_ipp_ros.core.errors import (
    ConfigError,
    InputError,
    NonFiniteError,
    TimestampError,
    TrajectoryError,
)
from imu_ipp_ros.core.trajectories.connectors import ConnectorConfig
from imu_ipp_ros.core.trajectories.gp import GPConnector
from imu_ipp_ros.core.trajectories.minsnap import DEGREE, PiecewisePolynomial, minimum_snap
from imu_ipp_ros.core.trajectories.time_allocation import allocate_times, trapezoid_duration
from imu_ipp_ros.core.trajectories.trajectory import KinematicState, Trajectory


def _problem(seed: int, M: int = 6, D: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1.0, 1.0, (M, D))
    return pts, np.concatenate([[0.3], 0.3 + np.cumsum(rng.uniform(0.4, 2.0, M - 1))])


def _kkt_minimum_snap(
    pts: np.ndarray, times: np.ndarray, start: np.ndarray, end: np.ndarray
) -> tuple[float, list[np.ndarray]]:
    """Independent truth: the equality-constrained QP over monomial coefficients in local time
    ``τ = t - t_i`` (not normalized), solved through its KKT system.

    Constraints: waypoints at both ends of each segment, start/end derivatives 1–3 (rows of
    ``start``/``end``, (3, D)), continuity of derivatives 1–3 at interior knots.
    """
    M, D = pts.shape
    n, nc = M - 1, DEGREE + 1
    h = np.diff(times)

    def row(tau: float, k: int) -> np.ndarray:
        j = np.arange(nc)
        fall = np.array([np.prod(np.arange(q - k + 1, q + 1)) if q >= k else 0.0 for q in j])
        return fall * tau ** np.clip(j - k, 0, None)

    H = np.zeros((n * nc, n * nc))
    for i in range(n):
        for a in range(4, nc):
            for b in range(4, nc):
                ca, cb = row(1.0, 4)[a], row(1.0, 4)[b]
                H[i * nc + a, i * nc + b] = ca * cb * h[i] ** (a + b - 7) / (a + b - 7)
    A, rhs = [], []

    def constrain(i: int, tau: float, k: int, value: np.ndarray, j: int | None = None) -> None:
        r = np.zeros(n * nc)
        r[i * nc : (i + 1) * nc] = row(tau, k)
        if j is not None:
            r[j * nc : (j + 1) * nc] -= row(0.0, k)
        A.append(r)
        rhs.append(value)

    for i in range(n):
        constrain(i, 0.0, 0, pts[i])
        constrain(i, h[i], 0, pts[i + 1])
    for k in range(1, 4):
        constrain(0, 0.0, k, start[k - 1])
        constrain(n - 1, h[-1], k, end[k - 1])
        for i in range(n - 1):
            constrain(i, h[i], k, np.zeros(D), j=i + 1)
    Am, b = np.array(A), np.array(rhs)
    K = np.block([[2 * H, Am.T], [Am, np.zeros((len(A), len(A)))]])
    sol = np.linalg.solve(K, np.vstack([np.zeros((n * nc, D)), b]))
    c = sol[: n * nc]
    cost = float(np.einsum("id,ij,jd->", c, H, c))
    return cost, [c[i * nc : (i + 1) * nc] for i in range(n)]


@pytest.mark.parametrize("seed", [0, 1])
def test_cost_equals_the_optimum_of_an_independent_kkt_qp(seed: int) -> None:
    """Closed-form cost = KKT optimum of the equality-constrained QP, and so are the polynomials."""
    pts, times = _problem(seed)
    rng = np.random.default_rng(seed + 10)
    start, end = rng.normal(0, 0.5, (3, 3)), rng.normal(0, 0.5, (3, 3))
    poly = minimum_snap(
        pts,
        times,
        start_v=start[0],
        start_a=start[1],
        start_j=start[2],
        end_v=end[0],
        end_a=end[1],
        end_j=end[2],
    )
    cost, coeffs = _kkt_minimum_snap(pts, times, start, end)
    assert poly.cost() == pytest.approx(cost, rel=1e-8)
    for i, c in enumerate(coeffs):
        tau = np.linspace(0.0, times[i + 1] - times[i], 7)
        powers = tau[:, None] ** np.arange(DEGREE + 1)
        np.testing.assert_allclose(poly.evaluate(times[i] + tau), powers @ c, atol=1e-8)


def test_cost_equals_numerical_quadrature_of_the_squared_snap() -> None:
    """cost() = ∫ Σ_d (d⁴x_d/dt⁴)² dt computed by adaptive quadrature per segment."""
    pts, times = _problem(2, M=4, D=2)
    poly = minimum_snap(pts, times)

    def integrand(t: float) -> float:
        return float(np.sum(poly.evaluate([t], 4) ** 2))

    total = sum(
        quad(integrand, a, b, epsabs=0, epsrel=1e-11)[0] for a, b in itertools.pairwise(times)
    )
    assert poly.cost() == pytest.approx(total, rel=1e-8)


def test_waypoints_are_hit_and_end_derivatives_default_to_zero() -> None:
    """x(t_i) = waypoint i; v, a, jerk are zero at both ends unless given."""
    pts, times = _problem(3, M=10)
    poly = minimum_snap(pts, times, end_v=[0.1, 0.2, 0.3])
    np.testing.assert_allclose(poly.evaluate(times), pts, atol=1e-10)
    for order in (1, 2, 3):
        np.testing.assert_allclose(poly.evaluate(times[:1], order), 0.0, atol=1e-10)
    np.testing.assert_allclose(poly.evaluate(times[-1:], 1), [[0.1, 0.2, 0.3]], atol=1e-10)
    np.testing.assert_allclose(poly.evaluate(times[-1:], 2), 0.0, atol=1e-9)


def test_derivatives_one_to_four_are_continuous_at_interior_knots() -> None:
    """Each segment's end derivative (orders 1–4) equals the next segment's start (C⁴ optimum)."""
    pts, times = _problem(4, M=8)
    poly = minimum_snap(pts, times)
    for i in range(1, len(times) - 1):
        left = PiecewisePolynomial(times[i - 1 : i + 1], poly.coeffs[i - 1 : i])
        right = PiecewisePolynomial(times[i : i + 2], poly.coeffs[i : i + 1])
        for order in range(1, 5):
            a, b = left.evaluate(times[i : i + 1], order), right.evaluate(times[i : i + 1], order)
            scale = 1.0 + np.abs(a).max()
            np.testing.assert_allclose(
                a, b, atol=1e-8 * scale, err_msg=f"order {order} at knot {i}"
            )


def test_evaluate_derivatives_equal_numerical_derivatives() -> None:
    """evaluate(order = k + 1) equals central differences of evaluate(order = k)."""
    pts, times = _problem(5, M=5)
    poly = minimum_snap(pts, times)
    t, h = np.linspace(times[0] + 0.01, times[-1] - 0.01, 23), 1e-6
    for order in range(4):
        fd = (poly.evaluate(t + h, order) - poly.evaluate(t - h, order)) / (2 * h)
        np.testing.assert_allclose(poly.evaluate(t, order + 1), fd, rtol=1e-5, atol=1e-5)


def test_bad_minimum_snap_inputs_are_errors_naming_the_value() -> None:
    """Non-increasing or repeated times, NaN, bad shapes, out-of-range evaluation."""
    pts, times = _problem(6, M=4)
    with pytest.raises(
        TimestampError, match=r"times\[1\] = .* times\[2\] = .* \(times going backwards\)"
    ):
        minimum_snap(pts, times[[0, 2, 1, 3]])
    with pytest.raises(TimestampError, match=r"zero-duration segment"):
        minimum_snap(pts, times[[0, 1, 1, 3]])
    bad = pts.copy()
    bad[2, 1] = np.nan
    with pytest.raises(NonFiniteError, match="waypoints contain NaN"):
        minimum_snap(bad, times)
    with pytest.raises(NonFiniteError, match="times contain NaN"):
        minimum_snap(pts, [0.0, np.nan, 2.0, 3.0])
    with pytest.raises(InputError, match=r"times must have shape \(4,\)"):
        minimum_snap(pts, times[:3])
    with pytest.raises(InputError, match=r"waypoints must have shape \(M >= 2, D\), got \(1, 3\)"):
        minimum_snap(pts[:1], times[:1])
    with pytest.raises(InputError, match=r"start_a must have shape \(3,\)"):
        minimum_snap(pts, times, start_a=[1.0, 2.0])
    poly = minimum_snap(pts, times)
    with pytest.raises(TrajectoryError, match="leave the polynomial's"):
        poly.evaluate([times[-1] + 0.1])
    with pytest.raises(TrajectoryError, match=r"order must be an integer in \[0, 7\], got 8"):
        poly.evaluate(times, 8)


def test_trapezoid_duration_matches_its_closed_form() -> None:
    """Short moves: 2√(d/a); long moves: d/v + v/a; continuous at d = v²/a; errors named."""
    v, a = 0.5, 1.0
    assert trapezoid_duration(0.1, v, a) == pytest.approx(2 * np.sqrt(0.1))
    assert trapezoid_duration(2.0, v, a) == pytest.approx(2.0 / v + v / a)
    ramp = v * v / a
    assert trapezoid_duration(ramp * (1 - 1e-12), v, a) == pytest.approx(
        trapezoid_duration(ramp * (1 + 1e-12), v, a)
    )
    with pytest.raises(ConfigError, match=r"v_max must be a finite number > 0, got 0.0"):
        trapezoid_duration(1.0, 0.0, a)
    with pytest.raises(InputError, match="distance must be ≥ 0, got -1"):
        trapezoid_duration(-1.0, v, a)
    with pytest.raises(InputError, match="waypoints 1 and 2 coincide"):
        allocate_times([[0, 0], [1, 0], [1, 0]], v, a)
    np.testing.assert_allclose(allocate_times([[0, 0], [2, 0], [2, 0.1]], v, a, t0=1.0)[0], 1.0)


def _acceleration_stats(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.abs(a).max(axis=0), np.sqrt(np.mean(a * a, axis=0))


def test_gp_accelerations_exceed_minimum_snap_on_the_same_waypoints_and_times() -> None:
    """Paper Fig. "Accelerations on x, y and z": on the same waypoints and time allocation (same
    v_max, a_max), the GP chain (v = a = 0 at nodes, as the planner connects them) has larger
    peak and RMS accelerations on every axis than the minimum-snap trajectory."""
    cfg = ConnectorConfig()
    rng = np.random.default_rng(11)
    pts = rng.uniform([0.2, -0.4, 0.2], [0.7, 0.4, 0.7], (8, 3))
    times = allocate_times(pts, cfg.v_max, cfg.a_max, min_duration=cfg.min_duration)
    gp = GPConnector(cfg)
    state, parts = KinematicState.at_rest(pts[0]), []
    for k in range(1, len(pts)):
        parts.append(gp.connect(state, pts[k], np.eye(3), times[k] - times[k - 1]))
        state = parts[-1].final_state
    gp_traj = Trajectory.concatenate(parts)
    ms_acc = minimum_snap(pts, times).evaluate(gp_traj.t, 2)
    gp_peak, gp_rms = _acceleration_stats(gp_traj.a)
    ms_peak, ms_rms = _acceleration_stats(ms_acc)
    assert np.all(gp_peak > ms_peak), (gp_peak, ms_peak)
    assert np.all(gp_rms > ms_rms), (gp_rms, ms_rms)
