"""The block-form GP connector, the peak-acceleration timing and the kernel's length scale."""

from __future__ import annotations

import math

import numpy as np
import pytest

from imu_ipp_ros.core.errors import ConfigError
from imu_ipp_ros.core.trajectories.connectors import ConnectorConfig
from imu_ipp_ros.core.trajectories.gp import GPConfig, GPConnector, block_form_mean, se_kernel
from imu_ipp_ros.core.trajectories.gp_block import BlockFormGPConnector
from imu_ipp_ros.core.trajectories.gp_length_scale import (
    acceleration_sign_changes,
    length_ratio_for_sign_changes,
)
from imu_ipp_ros.core.trajectories.minsnap import MinSnapConnector
from imu_ipp_ros.core.trajectories.peak_timing import peak_acceleration, peak_matched_duration
from imu_ipp_ros.core.trajectories.trajectory import KinematicState

RATE = 20.0
CONFIG = ConnectorConfig(rate_hz=RATE, v_max=1.0, a_max=1.0, min_duration=1.0)
RATIO = math.sqrt(5.0) / math.pi
GP = GPConfig(length_scale_ratio=RATIO)
REST = KinematicState.at_rest(np.zeros(3))
MOVING = KinematicState(
    np.zeros(3), np.array([0.3, -0.2, 0.1]), np.array([0.2, 0.0, -0.1]), np.eye(3), np.zeros(3), 0.0
)


def _block_reference(start: KinematicState, goal: np.ndarray, T: float, s: np.ndarray):  # type: ignore[no-untyped-def]
    """The block-form means of p, v, a from block_form_mean on the physical boundary values."""
    times = np.repeat([0.0, 1.0], 3)
    orders = np.tile([0, 1, 2], 2)
    values = np.array([np.zeros(3), start.v * T, start.a * T**2, goal, np.zeros(3), np.zeros(3)])
    kw = {"length_scale": RATIO, "variance": 1.0}
    return [block_form_mean(times, orders, values, 1e-8, s, o, **kw) / T**o for o in range(3)]


def test_rest_to_rest_block_segment_is_the_block_form_mean_plus_the_node_pulses() -> None:
    """Positions and within-segment accelerations are eq. gp_mat's means; the pulse at sample 1
    is the start velocity jump over one sample, the last sample's the end jump; a segment flown
    without pulses is exactly the block form."""
    goal, T = np.array([1.5, -0.4, 0.3]), 2.5
    traj = BlockFormGPConnector(CONFIG, GP).connect(REST, goal, np.eye(3), T)
    plain = BlockFormGPConnector(CONFIG, GP, node_pulses=False).connect(REST, goal, np.eye(3), T)
    s = (traj.t - traj.t[0]) / T
    p, v, a = _block_reference(REST, goal, T, s)
    np.testing.assert_allclose(traj.p, p, atol=1e-9)  # rest to rest: no position residual
    np.testing.assert_allclose(plain.v, v, atol=1e-9)
    np.testing.assert_allclose(plain.a, a, atol=1e-9)
    np.testing.assert_allclose(traj.a[2:-1], a[2:-1], atol=1e-9)
    dt = 1.0 / RATE
    np.testing.assert_allclose(traj.a[1], a[1] + (v[0] - REST.v) / dt, atol=1e-9)
    np.testing.assert_allclose(traj.a[-1], a[-1] + (np.zeros(3) - v[-1]) / dt, atol=1e-9)
    # The block form's velocity jump is real (docs/gp_block_form.md): 0.5-1 d/T at the start.
    assert np.linalg.norm(v[0]) > 0.3 * np.linalg.norm(goal) / T
    # The rotation is the exact GP's.
    exact = GPConnector(CONFIG, GP).connect(REST, goal, np.eye(3), T)
    np.testing.assert_allclose(traj.R, exact.R, atol=1e-12)


def test_moving_block_segment_passes_through_both_end_positions_with_unchanged_accelerations() -> (
    None
):
    """From a moving start the correction linear in time removes the position residuals at both
    ends and leaves the block form's within-segment accelerations as they are."""
    goal, T = np.array([1.0, 0.5, 0.0]), 2.0
    traj = BlockFormGPConnector(CONFIG, GP, node_pulses=False).connect(MOVING, goal, np.eye(3), T)
    s = (traj.t - traj.t[0]) / T
    p, _, a = _block_reference(MOVING, goal, T, s)
    assert np.abs(p[0]).max() > 1e-3 or np.abs(p[-1] - goal).max() > 1e-3  # residuals exist
    np.testing.assert_allclose(traj.p[0], MOVING.p, atol=1e-9)
    np.testing.assert_allclose(traj.p[-1], goal, atol=1e-9)
    np.testing.assert_allclose(traj.a, a, atol=1e-9)
    # v is still the derivative of p (central differences, interior).
    dt = 1.0 / RATE
    np.testing.assert_allclose(traj.v[1:-1], (traj.p[2:] - traj.p[:-2]) / (2 * dt), atol=2e-3)


@pytest.mark.parametrize(
    "connector",
    [GPConnector(CONFIG, GP), MinSnapConnector(CONFIG), BlockFormGPConnector(CONFIG, GP)],
    ids=["gp", "minsnap", "gp_block"],
)
@pytest.mark.parametrize("start", [REST, MOVING], ids=["rest", "moving"])
def test_peak_matched_duration_is_the_shortest_grid_duration_within_the_limit(
    connector: GPConnector, start: KinematicState
) -> None:
    """Brute force over the grid: the returned duration is the first whose peak is ≤ a_max."""
    goal = np.array([1.2, 0.3, -0.2])
    a_max = 1.0
    T = peak_matched_duration(connector, start, goal, np.eye(3), a_max)
    timed = getattr(connector, "timing_connector", lambda: connector)()
    dt = 1.0 / RATE
    grid = np.arange(round(CONFIG.min_duration * RATE), round(T * RATE) + 1) * dt
    ok = [peak_acceleration(timed, start, goal, np.eye(3), float(d)) <= a_max for d in grid]
    assert ok[-1] and not any(ok[:-1])
    assert peak_acceleration(timed, start, goal, np.eye(3), T) > 0.9 * a_max


def test_rest_to_rest_peak_matched_duration_follows_the_inverse_square_law() -> None:
    """At rest the peak scales as d/T²: the duration is sqrt(c d / a_max) to within a grid step,
    with c the connector's shape constant (GP at √5/π about 6.1, min snap 7.5)."""
    fine = ConnectorConfig(rate_hz=2000.0, min_duration=0.01)
    for connector, dense in (
        (GPConnector(CONFIG, GP), GPConnector(fine, GP)),
        (MinSnapConnector(CONFIG), MinSnapConnector(fine)),
    ):
        c = peak_acceleration(dense, REST, [1.0, 0.0, 0.0], np.eye(3), 1.0)  # continuous peak
        for d in (0.6, 1.4, 2.0):
            T = peak_matched_duration(connector, REST, [d, 0.0, 0.0], np.eye(3), 0.8)
            # On the 20 Hz samples the peak is at most the continuous one: T is at most the
            # closed form rounded up to the grid, and at least one step below it.
            closed = math.sqrt(c * d / 0.8)
            assert closed - 1.0 / RATE <= T <= math.ceil(closed * RATE) / RATE + 1e-9
    with pytest.raises(ConfigError, match=r"a_max must be a finite number > 0"):
        peak_matched_duration(MinSnapConnector(CONFIG), REST, [1.0, 0, 0], np.eye(3), 0.0)


def test_length_scale_ratio_gives_one_expected_acceleration_sign_change_per_segment() -> None:
    """Rice's formula against samples of the SE prior's acceleration process: over segments of
    length T = ℓ / ratio the mean number of sign changes is sqrt(5)/(π ratio)."""
    assert length_ratio_for_sign_changes(1.0) == pytest.approx(RATIO)
    assert acceleration_sign_changes(RATIO) == pytest.approx(1.0)
    rng = np.random.default_rng(0)
    ell = 1.0
    t = np.linspace(0.0, ell / RATIO, 61)  # one segment, finely enough for its ~1 crossing
    K = se_kernel(t, 2, t, 2, length_scale=ell, variance=1.0)
    L = np.linalg.cholesky(K + 1e-9 * np.eye(t.size))
    accel = L @ rng.standard_normal((t.size, 4000))  # 4000 independent segments
    changes = np.sum(np.diff(np.sign(accel), axis=0) != 0, axis=0)
    assert changes.mean() == pytest.approx(1.0, rel=0.05)
    with pytest.raises(ConfigError, match=r"length_ratio"):
        acceleration_sign_changes(0.0)
