"""The planner's Connect (core.trajectories.connectors, GPConnector, MinSnapConnector) and its configuration."""

from __future__ import annotations

import itertools
import warnings
from pathlib import Path

import numpy as np
import pytest

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import (
    ConfigError,
    InputError,
    NonFiniteError,
    RotationError,
    TrajectoryError,
)
from imu_ipp_ros.core.trajectories.connectors import BoundaryConnector, ConnectorConfig
from imu_ipp_ros.core.trajectories.gp import GPConfig, GPConnector, load_trajectory_config
from imu_ipp_ros.core.trajectories.gp_block import BlockFormGPConnector
from imu_ipp_ros.core.trajectories.minsnap import MinSnapConnector, minimum_snap
from imu_ipp_ros.core.trajectories.time_allocation import trapezoid_duration
from imu_ipp_ros.core.trajectories.trajectory import KinematicState, Trajectory

REPO = Path(__file__).resolve().parents[3]
CONNECTORS = [GPConnector, MinSnapConnector]


def _moving_start(rng: np.random.Generator, t: float = 0.0) -> KinematicState:
    return KinematicState(
        rng.uniform(-0.5, 0.5, 3),
        rng.normal(0, 0.2, 3),
        rng.normal(0, 0.5, 3),
        so3.exp(rng.normal(0, 1.0, 3)),
        rng.normal(0, 0.4, 3),
        t,
    )


def _jumps(a: KinematicState, b: KinematicState) -> dict[str, float]:
    return {
        "t": abs(a.t - b.t),
        "p": float(np.abs(a.p - b.p).max()),
        "v": float(np.abs(a.v - b.v).max()),
        "a": float(np.abs(a.a - b.a).max()),
        "R": float(np.linalg.norm(so3.log(a.R.T @ b.R))),
        "omega": float(np.abs(a.omega - b.omega).max()),
    }


@pytest.mark.parametrize("cls", CONNECTORS)
def test_segment_starts_at_the_start_state_and_ends_at_the_goal_state(
    cls: type[BoundaryConnector],
) -> None:
    """First sample = full start state (p, v, a, R, ω, t), last = goal pose with goal v, a, ω."""
    rng = np.random.default_rng(3)
    start = _moving_start(rng, t=4.2)
    goal_p, goal_R = rng.uniform(-0.5, 0.5, 3), so3.exp(rng.normal(0, 1.0, 3))
    gv, ga, gw = rng.normal(0, 0.2, 3), rng.normal(0, 0.5, 3), rng.normal(0, 0.4, 3)
    traj = cls().connect(start, goal_p, goal_R, 1.5, goal_v=gv, goal_a=ga, goal_omega=gw)
    assert max(_jumps(start, traj.state_at(0)).values()) < 1e-9
    goal = KinematicState(goal_p, gv, ga, goal_R, gw, 4.2 + 1.5)
    assert max(_jumps(goal, traj.final_state).values()) < 1e-9
    np.testing.assert_allclose(np.diff(traj.t), 0.05, atol=1e-12)


@pytest.mark.parametrize("cls", CONNECTORS)
def test_chained_segments_are_continuous_in_p_v_a_R_omega_at_every_joint(
    cls: type[BoundaryConnector],
) -> None:
    """Five segments, each from the previous one's final state: every jump < 1e-6."""
    rng = np.random.default_rng(4)
    connector = cls()
    state, parts = _moving_start(rng), []
    for _ in range(5):
        traj = connector.connect(
            state,
            rng.uniform(-0.6, 0.6, 3),
            so3.exp(rng.normal(0, 1.2, 3)),
            goal_v=rng.normal(0, 0.2, 3),
            goal_a=rng.normal(0, 0.5, 3),
            goal_omega=rng.normal(0, 0.5, 3),
        )
        parts.append(traj)
        state = traj.final_state
    for prev, nxt in itertools.pairwise(parts):
        jumps = _jumps(prev.final_state, nxt.state_at(0))
        assert max(jumps.values()) < 1e-6, jumps
    whole = Trajectory.concatenate(parts)
    assert len(whole) == sum(len(p) for p in parts) - 4


@pytest.mark.parametrize("cls", CONNECTORS)
def test_velocity_acceleration_and_body_rate_are_derivatives_of_the_sampled_pose(
    cls: type[BoundaryConnector],
) -> None:
    """At 2 kHz, central differences of p and v give v and a; of R give ω (gyro convention)."""
    rng = np.random.default_rng(5)
    connector = cls(ConnectorConfig(rate_hz=2000.0))
    traj = connector.connect(_moving_start(rng), [0.3, -0.2, 0.5], so3.exp([0.4, -1.0, 0.7]), 1.2)
    dt = traj.t[2:] - traj.t[:-2]
    v_fd = (traj.p[2:] - traj.p[:-2]) / dt[:, None]
    a_fd = (traj.v[2:] - traj.v[:-2]) / dt[:, None]
    w_fd = so3.log(np.swapaxes(traj.R[:-2], -1, -2) @ traj.R[2:]) / dt[:, None]
    np.testing.assert_allclose(traj.v[1:-1], v_fd, atol=1e-5)
    np.testing.assert_allclose(traj.a[1:-1], a_fd, atol=1e-4)
    # The log of the relative rotation over ±dt is the mid-point rate up to O(dt²) terms.
    np.testing.assert_allclose(traj.omega[1:-1], w_fd, atol=1e-5)


@pytest.mark.parametrize("cls", CONNECTORS)
def test_connect_many_and_connect_pairs_equal_single_connects(
    cls: type[BoundaryConnector],
) -> None:
    """Batched results (mixed durations, hence several cached weight groups) equal connect()."""
    rng = np.random.default_rng(6)
    connector = cls()
    start = _moving_start(rng)
    B = 7
    goal_p = rng.uniform(-0.5, 0.5, (B, 3))
    goal_R = so3.exp(rng.normal(0, 1.0, (B, 3)))
    durations = np.array([1.0, 2.0, 1.0, 0.73, 2.0, 1.5, 1.0])
    many = connector.connect_many(start, goal_p, goal_R, durations)
    starts = [_moving_start(rng, t=float(k)) for k in range(B)]
    pairs = connector.connect_pairs(starts, goal_p, goal_R)
    for b in range(B):
        one = connector.connect(start, goal_p[b], goal_R[b], durations[b])
        two = connector.connect(starts[b], goal_p[b], goal_R[b])
        for got, want in ((many[b], one), (pairs[b], two)):
            np.testing.assert_array_equal(got.t, want.t)
            for name in ("p", "v", "a", "R", "omega"):
                np.testing.assert_allclose(getattr(got, name), getattr(want, name), atol=1e-12)


def _normalized_ends(orders: tuple[int, ...], start: dict, goal: dict, T: float) -> np.ndarray:
    """Boundary rows (start orders, then goal orders) times T^order; zero where not given."""
    rows = [end.get(k, np.zeros(3)) * T**k for end in (start, goal) for k in orders]
    return np.array(rows)


@pytest.mark.parametrize("cls", [*CONNECTORS, BlockFormGPConnector])
def test_compiled_samples_equal_the_weight_matrices_applied_in_numpy(
    cls: type[BoundaryConnector],
) -> None:
    """Every sample of a mixed-length batch equals its length's cached weight rows times the
    normalized boundary values (order o scaled by T^-o), with R = R0 Exp(φ) and ω = J_r(φ) φ'."""
    rng = np.random.default_rng(21)
    connector = cls()
    B = 9
    starts = [_moving_start(rng, t=float(k)) for k in range(B)]
    goal_p = rng.uniform(-0.5, 0.5, (B, 3))
    goal_R = so3.exp(rng.normal(0, 1.0, (B, 3)))
    goal_v, goal_w = rng.normal(0, 0.2, (2, B, 3))
    made = connector.connect_pairs(starts, goal_p, goal_R, goal_v=goal_v, goal_omega=goal_w)
    assert len({len(tr) for tr in made}) > 2  # several cached weight groups in one batch
    for b, (start, tr) in enumerate(zip(starts, made, strict=True)):
        T = tr.t[-1] - tr.t[0]
        W = connector._weights(T)
        phi_T = so3.log(start.R.T @ goal_R[b])
        x = _normalized_ends(
            connector.position_orders,
            {1: start.v, 2: start.a},
            {0: goal_p[b] - start.p, 1: goal_v[b]},
            T,
        )
        y = _normalized_ends(
            connector.rotation_orders,
            {1: start.omega},
            {0: phi_T, 1: so3.right_jacobian_inv(phi_T) @ goal_w[b]},
            T,
        )
        P, F = W.position @ x, W.rotation @ y
        np.testing.assert_allclose(tr.t, start.t + T * W.s, rtol=0, atol=1e-12)
        np.testing.assert_allclose(tr.p, start.p + P[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(tr.v, P[1] / T, rtol=0, atol=1e-12)
        np.testing.assert_allclose(tr.a, P[2] / T**2, rtol=0, atol=1e-12)
        np.testing.assert_allclose(tr.R, start.R @ so3.exp(F[0]), rtol=0, atol=1e-12)
        omega = np.einsum("nij,nj->ni", so3.right_jacobian(F[0]), F[1] / T)
        np.testing.assert_allclose(tr.omega, omega, rtol=0, atol=1e-12)
        if W.position_std is None:
            assert tr.p_std is None
            continue
        for o, got in enumerate((tr.p_std, tr.v_std, tr.a_std)):
            want = np.repeat(W.position_std[o][:, None] / T**o, 3, axis=1)
            np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)


def test_connect_is_time_invariant() -> None:
    """Changing only start.t shifts the trajectory in time and changes nothing else."""
    rng = np.random.default_rng(7)
    s0 = _moving_start(rng)
    s1 = KinematicState(s0.p, s0.v, s0.a, s0.R, s0.omega, 123.4)
    connector = GPConnector()
    a = connector.connect(s0, [0.2, 0.1, 0.0], np.eye(3))
    b = connector.connect(s1, [0.2, 0.1, 0.0], np.eye(3))
    np.testing.assert_allclose(b.t - 123.4, a.t, atol=1e-12)
    np.testing.assert_array_equal(a.p, b.p)
    np.testing.assert_array_equal(a.R, b.R)


def test_gp_posterior_std_is_zero_at_the_ends_and_largest_inside() -> None:
    """p_std, v_std, a_std ≈ 0 at both constrained ends, positive in between."""
    traj = GPConnector().connect(KinematicState.at_rest([0, 0, 0]), [0.3, 0, 0], np.eye(3), 2.0)
    for std in (traj.p_std, traj.v_std, traj.a_std):
        assert std is not None
        assert std[0].max() < 1e-5 and std[-1].max() < 1e-5
        assert std[len(traj) // 2].min() > 1e-3
    assert (
        MinSnapConnector().connect(KinematicState.at_rest([0, 0, 0]), [0.3, 0, 0], np.eye(3)).p_std
        is None
    )


def test_duration_follows_the_trapezoid_allocation_on_the_sample_grid() -> None:
    """duration_for = max(trapezoid on distance, on angle, min_duration) rounded up to 1/rate."""
    cfg = ConnectorConfig()
    connector = GPConnector(cfg)
    start = KinematicState.at_rest([0.1, 0.0, 0.3])
    cases = [
        ([1.1, 0.0, 0.3], np.eye(3)),
        ([0.15, 0.0, 0.3], so3.exp([0, 0, 2.5])),
        ([0.1, 0, 0.3], np.eye(3)),
    ]
    for goal_p, goal_R in cases:
        d = np.linalg.norm(np.subtract(goal_p, start.p))
        angle = np.linalg.norm(so3.log(goal_R))
        expected = max(
            float(trapezoid_duration(d, cfg.v_max, cfg.a_max)),
            float(trapezoid_duration(angle, cfg.omega_max, cfg.alpha_max)),
            cfg.min_duration,
        )
        T = connector.duration_for(start, goal_p, goal_R)
        assert expected <= T < expected + 1 / cfg.rate_hz + 1e-12
        assert T * cfg.rate_hz == pytest.approx(round(T * cfg.rate_hz), abs=1e-9)
    # 1 m at v_max 0.5, a_max 1: ramp 0.5 s each way plus 1.5 s cruise = 2.5 s.
    assert connector.duration_for(start, [1.1, 0.0, 0.3], np.eye(3)) == pytest.approx(2.5)


def test_minsnap_connector_segment_is_the_two_waypoint_minimum_snap() -> None:
    """MinSnapConnector's position equals minimum_snap() over the same two waypoints and ends."""
    rng = np.random.default_rng(8)
    start = _moving_start(rng)
    goal_p, gv = np.array([0.4, -0.1, 0.2]), np.array([0.1, 0.0, -0.1])
    traj = MinSnapConnector().connect(start, goal_p, np.eye(3), 1.6, goal_v=gv)
    poly = minimum_snap(
        np.stack([start.p, goal_p]), [0.0, 1.6], start_v=start.v, start_a=start.a, end_v=gv
    )
    for order, name in enumerate(("p", "v", "a")):
        np.testing.assert_allclose(getattr(traj, name), poly.evaluate(traj.t, order), atol=1e-10)


def test_gp_trajectory_is_translation_invariant() -> None:
    """Moving start and goal by the same offset moves the trajectory and changes nothing else."""
    rng = np.random.default_rng(9)
    s0 = _moving_start(rng)
    offset = np.array([10.0, -3.0, 2.0])
    s1 = KinematicState(s0.p + offset, s0.v, s0.a, s0.R, s0.omega)
    a = GPConnector().connect(s0, [0.2, 0.2, 0.2], np.eye(3), 1.0)
    b = GPConnector().connect(s1, offset + 0.2, np.eye(3), 1.0)
    np.testing.assert_allclose(b.p - offset, a.p, atol=1e-12)
    np.testing.assert_allclose(b.a, a.a, atol=1e-12)


@pytest.mark.parametrize("cls", CONNECTORS)
def test_extreme_but_valid_goals_give_finite_trajectories(cls: type[BoundaryConnector]) -> None:
    """A half-turn, the start pose itself, and a tiny duration never produce NaN."""
    connector = cls()
    start = KinematicState.at_rest([0, 0, 0])
    half_turn = so3.exp([0.0, 0.0, np.pi - 1e-9])
    for goal_p, goal_R, T in (
        ([0, 0, 0], half_turn, None),
        ([0, 0, 0], np.eye(3), None),
        ([1e-3, 0, 0], np.eye(3), 1e-3),
    ):
        traj = connector.connect(start, goal_p, goal_R, T)
        assert np.linalg.norm(so3.log(traj.R[-1].T @ goal_R)) < 1e-9
        for name in ("p", "v", "a", "R", "omega"):
            assert np.all(np.isfinite(getattr(traj, name)))


@pytest.mark.parametrize("cls", CONNECTORS)
def test_bad_connect_inputs_are_errors_naming_the_input(cls: type[BoundaryConnector]) -> None:
    """Zero, negative or NaN durations, NaN or misshapen goals, non-rotations, count mismatch."""
    connector = cls()
    start = KinematicState.at_rest([0, 0, 0])
    for T in (0.0, -1.0, np.nan):
        with pytest.raises(
            TrajectoryError, match=rf"duration must be finite and > 0, got durations\[0\] = {T}"
        ):
            connector.connect(start, [1, 0, 0], np.eye(3), T)
    with pytest.raises(NonFiniteError, match="goal_p contains NaN"):
        connector.connect(start, [np.nan, 0, 0], np.eye(3))
    with pytest.raises(InputError, match=r"goal_p must have shape \(3,\), got \(2,\)"):
        connector.connect(start, [1, 0], np.eye(3))
    with pytest.raises(RotationError, match=r"goal_R.* is not a rotation"):
        connector.connect(start, [1, 0, 0], 2 * np.eye(3))
    with pytest.raises(NonFiniteError, match="goal_omega contains NaN"):
        connector.connect(start, [1, 0, 0], np.eye(3), goal_omega=[0, np.nan, 0])
    with pytest.raises(InputError, match=r"goal_p must have shape \(B, 3\), got \(3,\)"):
        connector.connect_many(start, [1, 0, 0], np.eye(3)[None])
    with pytest.raises(InputError, match=r"durations must have shape \(2,\), got \(1,\)"):
        connector.connect_many(start, np.zeros((2, 3)), np.stack([np.eye(3)] * 2), [1.0])
    with pytest.raises(InputError, match="starts must hold 2 states like goal_p, got 1"):
        connector.connect_pairs([start], np.zeros((2, 3)), np.stack([np.eye(3)] * 2))


def test_trajectory_yaml_equals_the_dataclass_defaults() -> None:
    """config/trajectory.yaml holds exactly the defaults of ConnectorConfig and GPConfig."""
    connector, gp = load_trajectory_config(REPO / "config" / "trajectory.yaml")
    assert connector == ConnectorConfig()
    assert gp == GPConfig()
    assert connector.rate_hz == 20.0  # paper


def test_bad_trajectory_config_is_a_config_error_naming_the_key(tmp_path: Path) -> None:
    """Unknown sections or keys, and out-of-range values, are ConfigErrors naming them."""
    path = tmp_path / "t.yaml"
    path.write_text("connector:\n  rate_hz: 20.0\n  vmax: 1.0\n")
    with pytest.raises(
        ConfigError, match=r"unknown key 'connector.vmax' \(did you mean 'v_max'\?\)"
    ):
        load_trajectory_config(path)
    path.write_text("gps: {}\n")
    with pytest.raises(
        ConfigError,
        match=r"unknown key 'gps' \(did you mean 'gp'\?\); valid keys: \['connector', 'gp'\]",
    ):
        load_trajectory_config(path)
    path.write_text("gp:\n  length_scale_ratio: 0.0\n")
    with pytest.raises(
        ConfigError, match=r"gp.length_scale_ratio = 0.0 is out of range: allowed \[0.05, 2\]"
    ):
        load_trajectory_config(path)
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_trajectory_config(tmp_path / "missing.yaml")
    with pytest.raises(
        ConfigError, match=r"connector.a_max = -1.0 is out of range: allowed \[1e-06, 100\]"
    ):
        ConnectorConfig(a_max=-1)
    with pytest.raises(
        ConfigError, match=r"gp.constraint_noise = 0.0 is out of range: allowed \(0, 0.001\]"
    ):
        GPConfig(constraint_noise=0)


def test_gp_with_a_fixed_length_scale_uses_it_for_every_duration() -> None:
    """length_scale set: segments of different durations keep the same ℓ and stay continuous."""
    connector = GPConnector(gp=GPConfig(length_scale=0.6))
    start = KinematicState.at_rest([0, 0, 0])
    trajs = connector.connect_many(
        start, np.array([[0.3, 0, 0], [0.3, 0, 0]]), np.stack([np.eye(3)] * 2), [1.0, 2.0]
    )
    for traj in trajs:
        np.testing.assert_allclose(traj.p[-1], [0.3, 0, 0], atol=1e-9)
    assert not np.allclose(trajs[0].a[:5] * 4, trajs[1].a[:5])  # not a mere time rescaling


def test_gp_settings_that_cannot_meet_the_constraints_are_refused_by_name() -> None:
    """A long length scale with loose constraint noise would break continuity: TrajectoryError."""
    connector = GPConnector(gp=GPConfig(length_scale_ratio=2.0, constraint_noise=1e-3))
    with pytest.raises(
        TrajectoryError, match=r"does not reproduce its boundary constraints .* length_scale/T = 2"
    ):
        connector.connect(KinematicState.at_rest([0, 0, 0]), [1, 0, 0], np.eye(3), 1.0)


@pytest.mark.parametrize("ratio", [0.05, 0.5, 1.0, 2.0])
def test_every_allowed_length_scale_ratio_gives_continuous_joints(ratio: float) -> None:
    """Across the allowed ℓ/T range, start and goal states are met to < 1e-8 without jitter."""
    rng = np.random.default_rng(12)
    start = _moving_start(rng)
    connector = GPConnector(gp=GPConfig(length_scale_ratio=ratio))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        traj = connector.connect(
            start, [0.3, 0.2, 0.1], so3.exp([0.2, 0.5, -0.3]), 1.5, goal_v=[0.1, 0, 0]
        )
    assert max(_jumps(start, traj.state_at(0)).values()) < 1e-8
    assert np.abs(traj.v[-1] - [0.1, 0, 0]).max() < 1e-8


def test_weights_are_shared_between_connectors_only_with_equal_parameters() -> None:
    """The process-wide weight cache: a second connector with the same parameters reuses the
    first one's matrices; other GP hyperparameters, another kind or the block form's pulses never
    do (each gets the matrices its own parameters give)."""
    T = 1.35
    first = GPConnector()._weights(T)
    assert GPConnector()._weights(T) is first
    other_gp = GPConnector(gp=GPConfig(position_std=0.7))._weights(T)
    assert other_gp is not first
    assert not np.allclose(other_gp.position_std, first.position_std)
    assert MinSnapConnector()._weights(T).position_std is None  # not the GP's
    pulses = BlockFormGPConnector()._weights(T)
    smooth = BlockFormGPConnector(node_pulses=False)._weights(T)
    assert len({id(first), id(pulses), id(smooth)}) == 3
