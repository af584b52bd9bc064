"""Tests of the information utilities and the adaptive trace (paper eq. utility_fxn)."""

from __future__ import annotations

import numpy as np
import pytest

from imu_ipp_ros.core.errors import ConfigError, CovarianceError, InputError, NonFiniteError
from imu_ipp_ros.core.estimation.state import BIAS
from imu_ipp_ros.core.planning import cost
from imu_ipp_ros.core.planning.cost import CostConfig


def _random_spd(rng: np.random.Generator, B: int) -> np.ndarray:
    A = rng.standard_normal((B, 21, 21)) * 0.1
    return A @ np.swapaxes(A, 1, 2) + 1e-3 * np.eye(21)


def _diag_cov(bias_std: float, position_std: float) -> np.ndarray:
    stds = np.full(21, 0.01)
    stds[0:3] = position_std
    stds[9:15] = bias_std
    return np.diag(stds**2)


def test_block_traces_equal_numpy_trace_of_each_block() -> None:
    """tr(P_b) is the trace of rows/cols 9:15 and tr(P_r) of 0:3, for every matrix of a batch."""
    P = _random_spd(np.random.default_rng(0), 7)
    np.testing.assert_allclose(cost.bias_trace(P), [np.trace(p[9:15, 9:15]) for p in P])
    np.testing.assert_allclose(cost.position_trace(P), [np.trace(p[:3, :3]) for p in P])
    assert cost.bias_trace(P[0]).shape == (1,)


def test_logdet_equals_slogdet_of_the_block() -> None:
    """The Cholesky log-determinant (D-optimality) equals numpy's slogdet on each block."""
    P = _random_spd(np.random.default_rng(1), 5)
    expected = [np.linalg.slogdet(p[9:15, 9:15])[1] for p in P]
    np.testing.assert_allclose(cost.block_logdet(P, BIAS), expected, rtol=1e-12)


def test_delta_definitions_match_their_formulas() -> None:
    """δ is sqrt(tr P_b), the largest bias std, or the largest accelerometer-bias std."""
    P = _random_spd(np.random.default_rng(2), 4)
    d = np.diagonal(P[:, 9:15, 9:15], axis1=1, axis2=2)
    np.testing.assert_allclose(cost.bias_uncertainty(P, "sqrt_trace"), np.sqrt(d.sum(1)))
    np.testing.assert_allclose(cost.bias_uncertainty(P, "max_std"), np.sqrt(d.max(1)))
    np.testing.assert_allclose(
        cost.bias_uncertainty(P, "max_accel_bias_std"), np.sqrt(d[:, :3].max(1))
    )


def test_adaptive_cost_switches_from_bias_to_position_trace_below_lambda() -> None:
    """While δ ≥ λ the cost is Δtr(P_b); once δ(P_k) < λ it is Δtr(P_r) (eq. utility_fxn)."""
    config = CostConfig(mode="adaptive", delta="max_std", threshold=0.02)
    high, low = _diag_cov(0.05, 0.1), _diag_cov(0.01, 0.1)
    end_high, end_low = _diag_cov(0.04, 0.12), _diag_cov(0.009, 0.12)
    c = cost.edge_cost(np.stack([high, low]), np.stack([end_high, end_low]), config)
    assert c[0] == pytest.approx(6 * (0.04**2 - 0.05**2))
    assert c[1] == pytest.approx(3 * (0.12**2 - 0.1**2))
    # Exactly at λ the bias block still counts (δ ≥ λ).
    at = _diag_cov(0.02, 0.1)
    assert cost.edge_cost(at, end_high[None], config)[0] == pytest.approx(6 * (0.04**2 - 0.02**2))


def test_position_mode_ignores_the_bias_block_and_bias_mode_ignores_position() -> None:
    """The non-adaptive baseline scores Δtr(P_r) always; "bias" scores Δtr(P_b) always."""
    start, end = _diag_cov(0.05, 0.1), _diag_cov(0.04, 0.12)
    assert cost.edge_cost(start, end[None], CostConfig(mode="position"))[0] == pytest.approx(
        3 * (0.12**2 - 0.1**2)
    )
    assert cost.edge_cost(_diag_cov(0.001, 0.1), end[None], CostConfig(mode="bias"))[
        0
    ] == pytest.approx(6 * (0.04**2 - 0.001**2))


def test_d_optimality_cost_is_the_log_det_change_of_the_active_block() -> None:
    """criterion D scores log det(P_b,k+1) − log det(P_b,k) (here 6·log of the variance ratio)."""
    start, end = _diag_cov(0.05, 0.1), _diag_cov(0.04, 0.1)
    c = cost.edge_cost(start, end[None], CostConfig(criterion="D", threshold=0.01))
    assert c[0] == pytest.approx(6 * np.log(0.04**2 / 0.05**2))


def test_batched_cost_equals_one_by_one() -> None:
    """edge_cost over a batch equals edge_cost of each pair alone (mixed phases in one batch)."""
    rng = np.random.default_rng(3)
    P0, P1 = _random_spd(rng, 6), _random_spd(rng, 6)
    config = CostConfig(threshold=float(np.median(cost.bias_uncertainty(P0))))
    batched = cost.edge_cost(P0, P1, config)
    single = [cost.edge_cost(P0[i], P1[i][None], config)[0] for i in range(6)]
    np.testing.assert_allclose(batched, single)
    assert len(set(cost.bias_phase(P0, config).tolist())) == 2


def test_bad_covariances_and_configs_raise_named_errors() -> None:
    """NaN, wrong shapes, a non-PD block and out-of-range config values raise clear errors."""
    P = _diag_cov(0.05, 0.1)
    bad = P.copy()
    bad[3, 3] = np.nan
    with pytest.raises(NonFiniteError, match=r"P\[0\] holds NaN"):
        cost.bias_trace(bad)
    with pytest.raises(InputError, match=r"shape \(21, 21\) or \(B, 21, 21\)"):
        cost.position_trace(np.eye(20))
    notpd = P.copy()
    notpd[9, 9] = -1.0
    with pytest.raises(CovarianceError, match="not positive definite at batch indices"):
        cost.block_logdet(notpd, BIAS)
    with pytest.raises(InputError, match="same number of matrices"):
        cost.edge_cost(np.stack([P, P]), np.stack([P, P, P]), CostConfig())
    with pytest.raises(
        ConfigError,
        match=r"cost.threshold = 0.0 is out of range: allowed \[1e-12, 1e\+06\] \(lambda",
    ):
        CostConfig(threshold=0)
    with pytest.raises(
        ConfigError,
        match=r"cost\.mode = 'entropy' is out of range: allowed one of 'adaptive', 'position', 'bias'",
    ):
        CostConfig(mode="entropy")  # type: ignore[arg-type]
    with pytest.raises(
        ConfigError, match=r"cost\.criterion = 'E' is out of range: allowed one of 'A', 'D'"
    ):
        CostConfig(criterion="E")  # type: ignore[arg-type]
