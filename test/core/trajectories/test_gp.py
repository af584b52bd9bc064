"""GP regression with derivative observations (core.trajectories.gp): kernel blocks, posterior, block form."""

from __future__ import annotations

import numpy as np
import pytest

from imu_ipp_ros.core.errors import ConfigError, InputError, NonFiniteError, TrajectoryError
from imu_ipp_ros.core.trajectories.gp import (
    DerivativeGP,
    GramJitterWarning,
    block_form_mean,
    se_kernel,
)

ELL, VAR = 0.7, 2.3
# Central-difference stencils for the first and second derivative (step h).
_D = {0: ([0.0], [1.0]), 1: ([-1.0, 1.0], [-0.5, 0.5]), 2: ([-1.0, 0.0, 1.0], [1.0, -2.0, 1.0])}


def _fd_kernel(t1: np.ndarray, i: int, t2: np.ndarray, j: int, h: float) -> np.ndarray:
    """Mixed derivative of k by central differences of the order-0 kernel only."""
    out = np.zeros((t1.size, t2.size))
    for da, wa in zip(*_D[i], strict=True):
        for db, wb in zip(*_D[j], strict=True):
            k = se_kernel(t1 + da * h, 0, t2 + db * h, 0, length_scale=ELL, variance=VAR)
            out += wa * wb * k
    return out / h ** (i + j)


def _truth(t: np.ndarray, order: int) -> np.ndarray:
    """A smooth test function f(t) = sin(1.3 t) + 0.2 t² and its derivatives."""
    if order == 0:
        return np.sin(1.3 * t) + 0.2 * t**2
    if order == 1:
        return 1.3 * np.cos(1.3 * t) + 0.4 * t
    return -1.69 * np.sin(1.3 * t) + 0.4


@pytest.mark.parametrize("i", [0, 1, 2])
@pytest.mark.parametrize("j", [0, 1, 2])
def test_each_kernel_block_matches_finite_differences_of_k(i: int, j: int) -> None:
    """∂^i_{t1} ∂^j_{t2} k in closed form equals central differences of k (up to the 4th)."""
    rng = np.random.default_rng(1)
    t1, t2 = rng.uniform(-1.5, 1.5, 7), rng.uniform(-1.5, 1.5, 5)
    closed = se_kernel(t1, i, t2, j, length_scale=ELL, variance=VAR)
    numeric = _fd_kernel(t1, i, t2, j, h=1e-2 * ELL)
    scale = VAR / ELL ** (i + j)
    # Central differences err by O(h²) relative: 1e-4 for h = 0.01 ℓ.
    np.testing.assert_allclose(closed, numeric, rtol=5e-4, atol=1e-4 * scale)


def test_kernel_blocks_are_transposes_of_each_other() -> None:
    """cov(f^(i)(t1), f^(j)(t2)) is the transpose of cov(f^(j)(t2), f^(i)(t1))."""
    t1, t2 = np.linspace(0, 1, 4), np.linspace(-0.3, 0.9, 6)
    for i in range(3):
        for j in range(3):
            a = se_kernel(t1, i, t2, j, length_scale=ELL, variance=VAR)
            b = se_kernel(t2, j, t1, i, length_scale=ELL, variance=VAR)
            np.testing.assert_allclose(a, b.T, rtol=1e-13, atol=1e-13)


def test_joint_gram_matrix_is_symmetric_positive_semidefinite() -> None:
    """The Gram matrix over mixed p/v/a observations is symmetric with eigenvalues ≥ 0."""
    rng = np.random.default_rng(2)
    t = rng.uniform(0, 3, 12)
    o = rng.integers(0, 3, 12)
    G = np.block(
        [
            [
                se_kernel(t[[a]], o[a], t[[b]], o[b], length_scale=ELL, variance=VAR)
                for b in range(12)
            ]
            for a in range(12)
        ]
    )
    np.testing.assert_allclose(G, G.T, atol=1e-12)
    eig = np.linalg.eigvalsh(G)
    assert eig.min() > -1e-10 * eig.max()


def test_posterior_reproduces_its_observations_within_their_noise() -> None:
    """Mean at every observed (time, order) is within 3 noise std of the observed value."""
    t = np.array([0.0, 0.5, 1.0, 1.6, 2.0, 0.0, 2.0, 0.0, 1.0])
    o = np.array([0, 0, 0, 0, 0, 1, 1, 2, 2])
    y = np.array([_truth(t[k : k + 1], o[k])[0] for k in range(t.size)])
    noise = 1e-3
    gp = DerivativeGP(ELL, VAR).fit(t, o, y, noise)
    for k in range(t.size):
        mean, _ = gp.predict(t[k : k + 1], o[k])
        assert abs(mean[0] - y[k]) < 3 * noise


def test_posterior_velocity_and_acceleration_equal_derivatives_of_the_posterior_mean() -> None:
    """Predicted order 1 and 2 equal central differences of the predicted order 0 and 1 means."""
    t = np.array([0.0, 0.8, 2.0, 0.0, 2.0, 2.0])
    o = np.array([0, 0, 0, 1, 1, 2])
    y = np.array([0.1, 0.5, -0.3, 0.2, 0.0, 0.4])
    gp = DerivativeGP(ELL, VAR).fit(t, o, y, 1e-4)
    ts, h = np.linspace(0.1, 1.9, 13), 1e-5
    for order in (1, 2):
        up, _ = gp.predict(ts + h, order - 1)
        down, _ = gp.predict(ts - h, order - 1)
        mean, _ = gp.predict(ts, order)
        np.testing.assert_allclose(mean, (up - down) / (2 * h), atol=1e-5)


def test_posterior_variance_is_zero_at_observations_and_grows_between_them() -> None:
    """Near-noise-free observations: variance ≈ 0 on them, larger mid-way, → σ² far away."""
    t = np.array([0.0, 1.0, 2.0, 3.0])
    gp = DerivativeGP(ELL, VAR).fit(t, np.zeros(4, int), np.sin(t), 1e-6)
    _, cov_obs = gp.predict(t, 0)
    _, cov_mid = gp.predict(t[:-1] + 0.5, 0)
    _, cov_far = gp.predict([50.0], 0)
    assert np.all(np.diag(cov_obs) < 1e-9 * VAR)
    assert np.all(np.diag(cov_mid) > 1e-4 * VAR)
    assert cov_far[0, 0] == pytest.approx(VAR, rel=1e-9)
    assert np.linalg.eigvalsh(cov_mid).min() > -1e-12


def test_posterior_of_vector_values_equals_per_column_fits() -> None:
    """Values (n, D) give the same means as D separate fits of (n,) values."""
    t = np.array([0.0, 1.0, 0.0, 1.0])
    o = np.array([0, 0, 1, 1])
    Y = np.array([[0.0, 1.0], [1.0, -1.0], [0.5, 0.0], [0.0, 0.3]])
    ts = np.linspace(0, 1, 5)
    joint, _ = DerivativeGP(ELL, VAR).fit(t, o, Y, 1e-5).predict(ts, 1)
    for d in range(2):
        col, _ = DerivativeGP(ELL, VAR).fit(t, o, Y[:, d], 1e-5).predict(ts, 1)
        np.testing.assert_allclose(joint[:, d], col, atol=1e-12)


def test_fit_is_invariant_to_a_large_time_offset() -> None:
    """Shifting every time by 1e6 s changes nothing (time is scaled and centred internally)."""
    t = np.array([0.0, 0.5, 1.0, 0.0, 1.0])
    o = np.array([0, 0, 0, 1, 2])
    y = np.array([0.0, 0.4, 1.0, 0.3, -0.2])
    ts = np.linspace(0.0, 1.0, 7)
    base, cov = DerivativeGP(0.05, VAR).fit(t, o, y, 1e-6).predict(ts, 2)
    shifted, cov2 = DerivativeGP(0.05, VAR).fit(t + 1e6, o, y, 1e-6).predict(ts + 1e6, 2)
    np.testing.assert_allclose(shifted, base, rtol=1e-6, atol=1e-6 * np.abs(base).max())
    np.testing.assert_allclose(cov2, cov, rtol=1e-5, atol=1e-6 * np.abs(cov).max())


def test_paper_block_form_equals_the_exact_posterior_for_one_observation_type() -> None:
    """With positions only, the m_{i,j} form has one block and is the exact posterior."""
    t = np.array([0.0, 0.7, 1.5])
    y = np.array([0.2, -0.1, 0.6])
    ts = np.linspace(0, 1.5, 9)
    exact, _ = DerivativeGP(ELL, VAR).fit(t, np.zeros(3, int), y, 1e-3).predict(ts, 1)
    block = block_form_mean(t, np.zeros(3, int), y, 1e-3, ts, 1, length_scale=ELL, variance=VAR)
    np.testing.assert_allclose(block, exact, atol=1e-10)


def test_paper_block_form_does_not_reproduce_the_boundary_constraints() -> None:
    """For the connector layout (p, v, a at both ends) the exact posterior meets every constraint
    to < 1e-9 while the block form misses them by O(1) (numbers in docs/gp_block_form.md)."""
    t = np.repeat([0.0, 1.0], 3)
    o = np.tile([0, 1, 2], 2)
    y = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])  # rest to rest over a unit displacement
    noise = 1e-6
    gp = DerivativeGP(0.5, 1.0).fit(t, o, y, noise)
    exact = np.array([gp.predict(t[k : k + 1], o[k])[0][0] for k in range(6)])
    block = np.array(
        [
            block_form_mean(
                t, o, y, noise, t[k : k + 1], int(o[k]), length_scale=0.5, variance=1.0
            )[0]
            for k in range(6)
        ]
    )
    assert np.abs(exact - y).max() < 1e-9
    errors = np.abs(block - y)
    assert errors[3] == pytest.approx(0.0, abs=1e-9)  # p(1) alone: its own block reproduces it
    assert errors.max() > 0.1  # but the position block leaks velocity / acceleration
    assert np.count_nonzero(errors > 1e-3) >= 4


def test_repeated_noise_free_observations_get_jitter_with_a_warning() -> None:
    """The same (time, order) observed twice without noise: jitter is added, warned, reported."""
    gp = DerivativeGP(ELL, VAR)
    with pytest.warns(GramJitterWarning, match="added jitter .*σ² to its diagonal"):
        gp.fit([0.0, 0.0, 1.0], [0, 0, 0], [1.0, 1.0, 0.0], 0.0)
    assert 0 < gp.jitter <= 1e-6
    assert gp.condition_number <= gp.max_condition * (1 + 1e-6)
    mean, cov = gp.predict(np.linspace(0, 1, 5), 2)
    assert np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))
    assert gp.predict([0.0], 0)[0][0] == pytest.approx(1.0, abs=1e-5)


def test_ill_conditioned_gram_without_allowed_jitter_is_an_error_naming_the_condition() -> None:
    """max_jitter = 0 turns the singular Gram matrix into a TrajectoryError with its numbers."""
    gp = DerivativeGP(ELL, VAR, max_jitter=0.0)
    with pytest.raises(
        TrajectoryError, match=r"ill-conditioned: condition number .* > max_condition"
    ):
        gp.fit([0.0, 0.0], [1, 1], [1.0, 1.0], 0.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"length_scale": 0.0, "variance": 1.0},
            r"length_scale must be a finite number > 0, got 0.0",
        ),
        (
            {"length_scale": -1.0, "variance": 1.0},
            r"length_scale must be a finite number > 0, got -1.0",
        ),
        ({"length_scale": 1.0, "variance": 0.0}, r"variance must be a finite number > 0, got 0.0"),
        (
            {"length_scale": np.nan, "variance": 1.0},
            r"length_scale must be a finite number > 0, got nan",
        ),
    ],
)
def test_bad_hyperparameters_are_config_errors_naming_the_value(
    kwargs: dict[str, float], match: str
) -> None:
    """length scale or variance ≤ 0 or NaN, in the GP and in se_kernel, name the value."""
    with pytest.raises(ConfigError, match=match):
        DerivativeGP(**kwargs)
    with pytest.raises(ConfigError, match=match):
        se_kernel([0.0], 0, [1.0], 0, **kwargs)


def test_bad_observations_are_errors_naming_the_input() -> None:
    """NaN times or values, a 3rd-order observation, shape mismatches, predicting unfitted."""
    gp = DerivativeGP(ELL, VAR)
    with pytest.raises(TrajectoryError, match="call fit"):
        gp.predict([0.0], 0)
    with pytest.raises(NonFiniteError, match="observation times contain NaN"):
        gp.fit([0.0, np.nan], [0, 0], [0.0, 1.0])
    with pytest.raises(NonFiniteError, match="observation values contain NaN"):
        gp.fit([0.0, 1.0], [0, 0], [0.0, np.nan])
    with pytest.raises(InputError, match=r"orders must be 0, 1 or 2 .* got 3"):
        gp.fit([0.0, 1.0], [0, 3], [0.0, 1.0])
    with pytest.raises(InputError, match=r"values must have shape \(2,\) or \(2, D\), got \(3,\)"):
        gp.fit([0.0, 1.0], [0, 0], [0.0, 1.0, 2.0])
    with pytest.raises(InputError, match="noise_std must be finite and ≥ 0, got -1"):
        gp.fit([0.0, 1.0], [0, 0], [0.0, 1.0], -1.0)
    gp.fit([0.0, 1.0], [0, 0], [0.0, 1.0])
    with pytest.raises(InputError, match=r"order must be 0, 1 or 2 .* got 4"):
        gp.predict([0.5], 4)
    with pytest.raises(NonFiniteError, match="prediction times contain NaN"):
        gp.predict([np.nan], 0)


def test_posterior_weights_reproduce_predict_and_its_variances() -> None:
    """W @ values is the predicted mean; the diagonal option returns diag of the covariance."""
    t = np.array([0.0, 1.0, 0.0, 1.0, 0.5])
    o = np.array([0, 0, 1, 2, 0])
    y = np.array([0.0, 1.0, 0.2, -0.4, 0.3])
    gp = DerivativeGP(ELL, VAR).fit(t, o, y, 1e-4)
    ts = np.linspace(-0.2, 1.2, 8)
    for order in range(3):
        mean, cov = gp.predict(ts, order)
        W, var = gp.posterior_weights(ts, order, diagonal=True)
        np.testing.assert_allclose(W @ y, mean, atol=1e-12)
        np.testing.assert_allclose(var, np.diag(cov), atol=1e-12 * VAR)
