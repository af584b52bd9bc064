"""The one quintic Hermite segment: boundary conditions, exactness, derivatives, broadcasting."""

from __future__ import annotations

import numpy as np

from imu_ipp_ros.core.trajectories.hermite import (
    quintic_coefficients,
    quintic_derivatives,
    quintic_hermite,
)

# The normalized quintic Hermite basis the arm's spline used before (row i: power-series
# coefficients in s = tau / h of the function multiplying x0, h v0, h^2 a0, x1, h v1, h^2 a1).
BASIS = np.array(
    [
        [1, 0, 0, -10, 15, -6],
        [0, 1, 0, -6, 8, -3],
        [0, 0, 0.5, -1.5, 1.5, -0.5],
        [0, 0, 0, 10, -15, 6],
        [0, 0, 0, -4, 7, -3],
        [0, 0, 0, 0.5, -1, 0.5],
    ]
)


def _ends(rng: np.random.Generator, shape: tuple[int, ...]) -> list[np.ndarray]:
    return [rng.normal(size=shape) for _ in range(6)]


def test_coefficients_solve_the_six_boundary_conditions() -> None:
    """Against a generic linear solve of x, x', x'' at tau = 0 and tau = h, for random segments."""
    rng = np.random.default_rng(0)
    for h in (0.01, 0.05, 0.7, 3.0):
        x0, v0, a0, x1, v1, a1 = _ends(rng, (4,))
        # Row (tau, d): the d-th derivative of tau^k at tau, for k = 0..5.
        A = np.array(
            [
                [np.polynomial.Polynomial.basis(k).deriv(d)(tau) for k in range(6)]
                for tau in (0.0, h)
                for d in range(3)
            ]
        )
        truth = np.linalg.solve(A, np.stack([x0, v0, a0, x1, v1, a1]))
        c = quintic_coefficients(x0, v0, a0, x1, v1, a1, h)
        np.testing.assert_allclose(c, truth, rtol=1e-9, atol=1e-9 * np.abs(truth).max())
        end = quintic_derivatives(c, h)
        np.testing.assert_allclose(np.stack(end), np.stack([x1, v1, a1]), atol=1e-9)


def test_the_start_values_are_returned_exactly() -> None:
    """At tau = 0 the value, velocity and acceleration are the start's, bit for bit."""
    rng = np.random.default_rng(1)
    x0, v0, a0, x1, v1, a1 = _ends(rng, (5, 3))
    x, v, a = quintic_hermite(x0, v0, a0, x1, v1, a1, rng.uniform(0.01, 1.0, (5, 1)), 0.0)
    assert np.array_equal(x, x0) and np.array_equal(v, v0) and np.array_equal(a, a0)


def test_a_quintic_is_reproduced_between_its_samples() -> None:
    """Through exact (x, x', x'') samples of a degree-5 polynomial the segment is that polynomial."""
    rng = np.random.default_rng(2)
    p = np.polynomial.Polynomial(rng.normal(size=6))
    t0, t1 = 0.3, 1.1
    ends = [p.deriv(d)(t) if d else p(t) for t in (t0, t1) for d in (0, 1, 2)]
    tau = np.linspace(0.0, t1 - t0, 13)
    x, v, a = quintic_hermite(*ends, t1 - t0, tau)
    np.testing.assert_allclose(x, p(t0 + tau), atol=1e-12)
    np.testing.assert_allclose(v, p.deriv()(t0 + tau), atol=1e-11)
    np.testing.assert_allclose(a, p.deriv(2)(t0 + tau), atol=1e-10)


def test_derivatives_match_central_differences() -> None:
    """The velocity and acceleration are the derivatives of the value (finite differences)."""
    rng = np.random.default_rng(3)
    ends = _ends(rng, (3,))
    h, eps = 0.4, 1e-5
    tau = np.linspace(0.02, 0.38, 9)[:, None]
    _, v, a = quintic_hermite(*ends, h, tau)
    xp, vp, _ = quintic_hermite(*ends, h, tau + eps)
    xm, vm, _ = quintic_hermite(*ends, h, tau - eps)
    np.testing.assert_allclose(v, (xp - xm) / (2 * eps), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(a, (vp - vm) / (2 * eps), rtol=1e-6, atol=1e-5)


def test_equals_the_normalized_basis_form_it_replaces() -> None:
    """Same values as the basis-matrix spline the arm used (scaled derivatives), to rounding."""
    rng = np.random.default_rng(4)
    x0, v0, a0, x1, v1, a1 = _ends(rng, (7, 6))
    h = rng.uniform(0.02, 0.5, 7)
    s = rng.uniform(0.0, 1.0, 7)
    H = h[:, None]
    coef = np.stack([x0, H * v0, H**2 * a0, x1, H * v1, H**2 * a1], axis=1)  # (7, 6, D)
    powers = np.arange(6)
    sp = s[:, None] ** powers
    dsp = powers * s[:, None] ** np.maximum(powers - 1, 0)
    ddsp = powers * (powers - 1) * s[:, None] ** np.maximum(powers - 2, 0)
    old = [np.einsum("mp,bp,mbd->md", w, BASIS, coef) for w in (sp, dsp, ddsp)]
    old[1], old[2] = old[1] / H, old[2] / H**2
    new = quintic_hermite(x0, v0, a0, x1, v1, a1, H, (s * h)[:, None])
    for got, want in zip(new, old, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)


def test_a_grid_of_instants_per_segment_broadcasts_like_pointwise_calls() -> None:
    """Ends (K, 1, D), h (K, 1, 1), tau (K, S, 1) equal K * S separate evaluations."""
    rng = np.random.default_rng(5)
    ends = _ends(rng, (4, 1, 2))
    h = rng.uniform(0.1, 1.0, (4, 1, 1))
    tau = rng.uniform(0.0, 1.0, (4, 3, 1)) * h
    grid = quintic_hermite(*ends, h, tau)
    assert all(g.shape == (4, 3, 2) for g in grid)
    for k in range(4):
        for j in range(3):
            point = quintic_hermite(*(e[k, 0] for e in ends), h[k, 0, 0], tau[k, j, 0])
            for g, p in zip(grid, point, strict=True):
                np.testing.assert_allclose(g[k, j], p, rtol=1e-14, atol=1e-14)
