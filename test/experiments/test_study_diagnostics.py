"""Diagnostics of a study: the per-decision cost comparison, the λ crossing, NEES and divergence."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import stats

from imu_ipp_ros.core.errors import ExperimentError
from imu_ipp_ros.core.estimation.state import BIAS, POSITION, STATE_DIM
from imu_ipp_ros.core.planning.belief import Edge, NodeData
from imu_ipp_ros.core.planning.cost import CostConfig, edge_cost
from imu_ipp_ros.core.trajectories.trajectory import KinematicState, Trajectory
from imu_ipp_ros.experiments.consistency import (
    diverged,
    divergence_limit,
    nees,
    nees_band,
    plannable_covariance,
    step_nees,
)
from imu_ipp_ros.experiments.diagnostics import (
    DecisionLog,
    DecisionRecorder,
    choices,
    decisions_differ_fraction,
    lambda_crossing_s,
    median_crossing_s,
)

ADAPTIVE = CostConfig(mode="adaptive", threshold=0.02)
POSITION_TRACE = CostConfig(mode="position", threshold=0.02)


def _covariance(bias_var: float, position_var: float) -> np.ndarray:
    P = np.eye(STATE_DIM) * 1e-4
    P[BIAS, BIAS] = np.eye(6) * bias_var
    P[POSITION, POSITION] = np.eye(3) * position_var
    return P


def _hand_built_candidates() -> tuple[np.ndarray, np.ndarray]:
    """Start in the bias phase (δ = sqrt(6 · 1e-3) ≈ 0.077 > λ); candidate 0 shrinks the bias
    block most, candidate 1 the position block most, candidate 2 neither."""
    start = _covariance(1e-3, 1e-2)
    ends = np.stack([_covariance(2e-4, 9e-3), _covariance(9e-4, 1e-3), _covariance(9.5e-4, 9.5e-3)])
    return start, ends


def test_identical_costs_never_differ_and_different_costs_do_on_a_hand_built_case() -> None:
    """Two identical costs choose the same candidate; the adaptive and the position trace choose
    the bias-shrinking and the position-shrinking candidate, as their traces say."""
    start, ends = _hand_built_candidates()
    assert choices(start, ends, [ADAPTIVE, ADAPTIVE]) == [0, 0]
    assert choices(start, ends, [POSITION_TRACE, POSITION_TRACE]) == [1, 1]
    assert choices(start, ends, [ADAPTIVE, POSITION_TRACE]) == [0, 1]
    # Independent truth: the traces themselves.
    assert int(np.argmin(np.trace(ends[:, BIAS, BIAS], axis1=1, axis2=2))) == 0
    assert int(np.argmin(np.trace(ends[:, POSITION, POSITION], axis1=1, axis2=2))) == 1
    # Once δ < λ the adaptive cost is the position trace: no decision differs.
    converged = dataclasses.replace(ADAPTIVE, threshold=1.0)
    assert choices(start, ends, [converged, POSITION_TRACE]) == [1, 1]


class _FixedModel:
    """An edge model returning given end covariances (and one rejection) for any call."""

    def __init__(self, ends: np.ndarray) -> None:
        self.ends = ends
        self.filter_steps = 0

    def edges(self, starts, goal_p, goal_R, trajectories=None, verdicts=None):  # type: ignore[no-untyped-def]
        self.filter_steps += 10
        out: list[Edge | str] = ["collision"]
        for P in self.ends:
            traj = Trajectory(
                np.array([0.0, 0.1]),
                np.zeros((2, 3)),
                np.zeros((2, 3)),
                np.zeros((2, 3)),
                np.stack([np.eye(3)] * 2),
                np.zeros((2, 3)),
            )
            out.append(Edge(traj, float(edge_cost(starts[0].P, P[None], ADAPTIVE)[0]), P))
        return out


def test_decision_recorder_counts_the_decisions_where_the_costs_choose_differently() -> None:
    """Single-start calls are decisions: two differing costs differ at each; identical never."""
    start, ends = _hand_built_candidates()
    node = NodeData(KinematicState.at_rest(np.zeros(3), np.eye(3), 4.0), start)
    for costs, expected in (
        ({"adaptive": ADAPTIVE, "position": POSITION_TRACE}, 1.0),
        ({"a": ADAPTIVE, "b": ADAPTIVE}, 0.0),
    ):
        log = DecisionLog(costs)
        rec = DecisionRecorder(_FixedModel(ends), log)
        for _ in range(3):
            results = rec.edges([node] * 4, np.zeros((4, 3)), np.stack([np.eye(3)] * 4))
            assert len(results) == 4  # the planner sees the wrapped model's answer unchanged
        # A multi-start call (an RRT* batch) is not a decision.
        other = NodeData(node.state, start.copy())
        rec.edges([node, other], np.zeros((2, 3)), np.stack([np.eye(3)] * 2))
        record = log.record()
        assert record["count"] == 3 and record["t"] == [4.0, 4.0, 4.0]
        assert record["differ"] == round(3 * expected)
        assert rec.filter_steps == 40
        assert decisions_differ_fraction([{"decisions": record}, {}]) == expected
    assert decisions_differ_fraction([{}]) is None


def test_lambda_crossing_is_the_first_planned_sample_below_the_threshold() -> None:
    t = np.arange(0.0, 10.0, 0.5)
    delta = np.linspace(0.05, 0.005, t.size)
    first = t[np.argmax(delta < 0.02)]
    assert lambda_crossing_s(t, delta, 0.02, 2.0) == pytest.approx(first - 2.0)
    assert lambda_crossing_s(t, delta, 0.06, 2.0) == 0.0
    assert lambda_crossing_s(t, delta, 0.001, 2.0) is None
    # A dip during the prior (before planning) does not count.
    dip = delta.copy()
    dip[1] = 0.0
    assert lambda_crossing_s(t, dip, 0.02, 2.0) == pytest.approx(first - 2.0)
    with pytest.raises(ExperimentError, match=r"t and delta must have the same length"):
        lambda_crossing_s(t, delta[:-1], 0.02, 2.0)
    assert median_crossing_s([1.0, 3.0, None]) == 3.0
    assert median_crossing_s([1.0, None, None]) is None
    assert median_crossing_s([]) is None


def test_nees_equals_the_quadratic_form_with_the_explicit_inverse() -> None:
    rng = np.random.default_rng(0)
    A = rng.normal(size=(5, 4, 4))
    P = A @ np.swapaxes(A, 1, 2) + 0.1 * np.eye(4)
    e = rng.normal(size=(5, 4))
    expected = np.einsum("bi,bij,bj->b", e, np.linalg.inv(P), e)
    np.testing.assert_allclose(nees(e, P), expected, rtol=1e-10)
    with pytest.raises(ExperimentError, match=r"not positive definite"):
        nees(e[0], -P[0])
    with pytest.raises(ExperimentError, match=r"covariance must have shape"):
        nees(e, P[:, :3, :3])


def test_nees_band_is_the_chi_square_quantile_of_the_run_sum() -> None:
    lo, hi = nees_band(3, 50)
    assert lo == pytest.approx(stats.chi2.ppf(0.025, 150) / 50)
    assert hi == pytest.approx(stats.chi2.ppf(0.975, 150) / 50)
    assert lo < 3.0 < hi
    with pytest.raises(ExperimentError, match=r"dof and runs must be >= 1"):
        nees_band(0, 50)


def _gaussian_filter_runs(
    rng: np.random.Generator, runs: int, steps: int, believed_scale: float
) -> np.ndarray:
    """NEES of a scalar random-walk Kalman filter whose process noise is believed
    ``believed_scale``² times the true one; (runs, steps)."""
    q_true, r = 0.01, 0.04
    q = q_true * believed_scale**2
    out = np.empty((runs, steps))
    for i in range(runs):
        x, xh, P = 0.0, 0.0, 1.0
        xh = rng.normal(0.0, 1.0)  # initial error drawn from the initial belief
        for k in range(steps):
            x += rng.normal(0.0, np.sqrt(q_true))
            P += q
            z = x + rng.normal(0.0, np.sqrt(r))
            gain = P / (P + r)
            xh += gain * (z - xh)
            P *= 1.0 - gain
            out[i, k] = nees(np.array([xh - x]), np.array([[P]]))
    return out


def test_a_consistent_filter_stays_in_the_band_and_a_mis_tuned_one_does_not() -> None:
    """A Kalman filter with the true noise: run-averaged NEES inside the 95 % band at about 95 %
    of the times and no run flagged; one that believes 10x less process noise: outside at every
    time after the start, and every run flagged as diverged."""
    rng = np.random.default_rng(1)
    runs = 40
    good = _gaussian_filter_runs(rng, runs, 200, 1.0)
    lo, hi = nees_band(1, runs)
    inside = np.mean((good.mean(axis=0) >= lo) & (good.mean(axis=0) <= hi))
    assert inside > 0.88
    assert not any(diverged(row, 1) for row in good)
    bad = _gaussian_filter_runs(rng, runs, 200, 0.1)
    assert np.all(bad.mean(axis=0)[20:] > hi)
    assert all(diverged(row[20:], 1) for row in bad)
    assert divergence_limit(1) == pytest.approx(stats.chi2.ppf(0.999, 1))
    with pytest.raises(ExperimentError, match=r"non-empty, without NaN"):
        diverged([], 3)
    with pytest.raises(ExperimentError, match=r"non-empty, without NaN"):
        diverged([1.0, float("nan")], 3)


def test_a_covariance_that_lost_positive_definiteness_is_a_diverged_step_not_a_crash() -> None:
    """A filter whose covariance block is numerically indefinite has diverged: its step NEES is
    +inf and the run is flagged, while a positive definite block gives the plain NEES."""
    P = np.diag([1.0, 4.0, 0.25])
    e = np.array([1.0, 2.0, 0.5])
    assert step_nees(e, P) == pytest.approx(3.0)
    broken = P.copy()
    broken[2, 2] = -1e-12
    assert step_nees(e, broken) == float("inf")
    assert diverged([3.0, 2.5, step_nees(e, broken)], 3)
    assert not diverged([3.0, 2.5, step_nees(e, P)], 3)


def test_a_broken_covariance_is_repaired_for_planning_and_a_good_one_is_kept() -> None:
    """A positive definite covariance is returned as it is; an indefinite one (a diverged
    filter's) becomes the eigenvalue-clipped matrix: positive definite, the same eigenvectors, the
    positive eigenvalues unchanged."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 6))
    good = A @ A.T + np.eye(6)
    kept, repaired = plannable_covariance(good)
    assert not repaired and kept is good
    w, V = np.linalg.eigh(good)
    w[0] = -1e3 * w[-1]  # the scale a blown-up filter reaches
    broken = (V * w) @ V.T
    fixed, repaired = plannable_covariance(broken)
    assert repaired
    np.linalg.cholesky(fixed)
    fw = np.linalg.eigvalsh(fixed)
    np.testing.assert_allclose(fw[1:], np.sort(w[1:]), rtol=1e-6)
    assert 0 < fw[0] <= 1e-12 * np.abs(w).max() * (1 + 1e-6)
