"""The run simulation: the prior trajectory, the IMU model, the pairing of runs across methods."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import ConfigError, ExperimentError, PlanningError
from imu_ipp_ros.core.estimation.imu import ImuNoise, simulate_imu
from imu_ipp_ros.experiments import simulate
from imu_ipp_ros.experiments.config import ExperimentConfig
from imu_ipp_ros.experiments.consistency import diverged
from imu_ipp_ros.experiments.methods import METHOD_SPECS, prior_trajectory
from imu_ipp_ros.experiments.planners import shared_rrt_star_path, waypoint_planner
from imu_ipp_ros.experiments.simulate import RunSimulator, draw_run_noise, simulate_run
from imu_ipp_ros.experiments.streams import run_generator

SmallConfig = Callable[..., ExperimentConfig]


def test_prior_trajectory_derivatives_match_finite_differences(small_config: SmallConfig) -> None:
    """v and a of the closed-form prior are the derivatives of p; ω is the body rate of R."""
    cfg = small_config("gp-vs-minsnap")
    rate = 1000.0
    traj = prior_trajectory(cfg.prior, rate)
    dt = 1.0 / rate
    v_fd = (traj.p[2:] - traj.p[:-2]) / (2 * dt)
    a_fd = (traj.v[2:] - traj.v[:-2]) / (2 * dt)
    np.testing.assert_allclose(traj.v[1:-1], v_fd, atol=1e-5)
    np.testing.assert_allclose(traj.a[1:-1], a_fd, atol=1e-5)
    # Body rate: R(t + dt) ≈ R(t) Exp(ω dt), central difference on the group.
    w_fd = so3.log(np.swapaxes(traj.R[:-2], 1, 2) @ traj.R[2:]) / (2 * dt)
    np.testing.assert_allclose(traj.omega[1:-1], w_fd, atol=1e-5)


def test_simulated_imu_matches_the_imu_module_on_the_same_biases(small_config: SmallConfig) -> None:
    """The harness's readings equal ``imu.simulate_imu`` (eqs. 3–4) when both carry no noise."""
    cfg = small_config("gp-vs-minsnap")
    traj = prior_trajectory(cfg.prior, cfg.sensors.imu_rate_hz)
    noise = draw_run_noise(cfg, 3, 1)
    sim = RunSimulator(cfg, noise, traj.state_at(0))
    ks = np.arange(len(traj))
    accel, gyro = sim._imu(ks, traj.R, traj.a, traj.omega)
    quiet = ImuNoise(0.0, 0.0, 0.0, 0.0, rate_hz=cfg.sensors.imu_rate_hz)
    ref = simulate_imu(
        traj,
        quiet,
        np.random.default_rng(0),
        accel_bias0=noise.accel_bias[0],
        gyro_bias0=noise.gyro_bias[0],
    )
    np.testing.assert_allclose(
        accel - noise.accel_noise[ks] - (noise.accel_bias[ks] - noise.accel_bias[0]),
        ref.accel,
        atol=1e-9,
    )
    np.testing.assert_allclose(
        gyro - noise.gyro_noise[ks] - (noise.gyro_bias[ks] - noise.gyro_bias[0]),
        ref.gyro,
        atol=1e-9,
    )


def test_run_noise_depends_on_seed_and_run_but_not_on_anything_else(
    small_config: SmallConfig,
) -> None:
    """Run i's truth is the same whenever drawn; another run or seed gets other numbers."""
    cfg = small_config("gp-vs-minsnap")
    a, b = draw_run_noise(cfg, 7, 2), draw_run_noise(cfg, 7, 2)
    np.testing.assert_array_equal(a.accel_bias, b.accel_bias)
    np.testing.assert_array_equal(a.range_noise, b.range_noise)
    assert not np.allclose(draw_run_noise(cfg, 7, 3).accel_bias, a.accel_bias)
    assert not np.allclose(draw_run_noise(cfg, 8, 2).accel_noise, a.accel_noise)


def test_streams_are_independent_per_name() -> None:
    """Two stream names of the same run give different numbers; the same name repeats."""
    x = run_generator(1, 0, "truth").standard_normal(5)
    np.testing.assert_array_equal(x, run_generator(1, 0, "truth").standard_normal(5))
    assert not np.allclose(x, run_generator(1, 0, "imu_noise").standard_normal(5))
    with pytest.raises(ExperimentError, match=r"unknown random stream 'noise'; valid streams"):
        run_generator(1, 0, "noise")


def test_bias_random_walk_has_the_configured_density(small_config: SmallConfig) -> None:
    """Over many runs, the bias increment variance after T seconds is σ_rw² T (eqs. 8–9)."""
    cfg = small_config("gp-vs-minsnap")
    walks = np.array([draw_run_noise(cfg, 0, i).accel_bias for i in range(200)])
    drift = walks[:, -1] - walks[:, 0]
    expected = cfg.truth.accel_bias_rw_std**2 * cfg.study.duration_s
    assert drift.var() == pytest.approx(expected, rel=0.2)


@pytest.mark.parametrize(("first", "second"), [("gp", "minsnap"), ("adaptive", "position_trace")])
def test_run_i_of_every_method_shares_truth_and_noise(
    small_config: SmallConfig, first: str, second: str
) -> None:
    """During the common prior the error series of run i are identical across methods."""
    study = "gp-vs-minsnap" if first == "gp" else "adaptive-vs-position"
    cfg = small_config(study, duration_s=10.0)
    a = simulate_run(cfg, first, 1, 5)
    b = simulate_run(cfg, second, 1, 5)
    other = simulate_run(cfg, first, 2, 5)
    t = np.asarray(a["t"])
    prior = t <= a["plan_start_s"]
    for name in ("position_error_m", "accel_bias_error", "gyro_bias_error"):
        np.testing.assert_array_equal(np.asarray(a[name])[prior], np.asarray(b[name])[prior])
        assert not np.array_equal(np.asarray(a[name])[prior], np.asarray(other[name])[prior])
    assert a["t"][-1] == pytest.approx(10.0)
    assert a["planner_calls"] >= 1


def test_filter_tracks_the_truth_with_landmarks_in_range(small_config: SmallConfig) -> None:
    """With every landmark in reach the position error stays at the centimetre level once the
    filter has converged from its initial belief (during the prior the unknown 0.1 m/s^2
    accelerometer bias lets it reach 0.1-0.35 m, run to run, on main as here), in every run."""
    cfg = small_config("gp-vs-minsnap", duration_s=10.0)
    for run in range(4):
        rec = simulate_run(cfg, "gp", run, 0)
        planned = np.asarray(rec["t"]) >= rec["plan_start_s"]
        assert max(np.asarray(rec["position_error_m"])[planned]) < 0.2
        assert rec["range_updates"] > 0
        assert rec["aided_fraction"] == 1.0


def test_unknown_method_is_rejected(small_config: SmallConfig) -> None:
    """simulate_run names an unknown method and lists the valid ones."""
    cfg = small_config("gp-vs-minsnap")
    with pytest.raises(ExperimentError, match=r"unknown method 'lissajous'; valid methods"):
        simulate_run(cfg, "lissajous", 0, 0)


def _small_rrt(small_config: SmallConfig, path: str) -> ExperimentConfig:
    cfg = small_config("rrt-vs-greedy", runs=2, duration_s=14.0)
    return dataclasses.replace(
        cfg,
        study=dataclasses.replace(cfg.study, rrt_star_path=path),
        rrt_star=dataclasses.replace(
            cfg.rrt_star, max_nodes=25, budget=4.0, min_duration=2.0, max_step=1.0
        ),
    )


def test_shared_rrt_star_path_is_one_chain_of_trees_flown_by_every_run(
    small_config: SmallConfig,
) -> None:
    """``shared``: the path starts where the prior ends, covers the run, and every run flies it
    (one planner call, the same accelerations) with its own noise (different errors)."""
    cfg = _small_rrt(small_config, "shared")
    path = shared_rrt_star_path(cfg, METHOD_SPECS["rrt_star"], 3)
    assert path.t_start == pytest.approx(cfg.prior.duration_s)
    assert path.t_end >= cfg.study.duration_s
    assert path.t_end - path.t_start > 2 * cfg.rrt_star.budget  # several trees, chained
    a, b = simulate_run(cfg, "rrt_star", 0, 3), simulate_run(cfg, "rrt_star", 1, 3)
    assert a["planner_calls"] == b["planner_calls"] == 1
    assert a["accel_rms"] == b["accel_rms"]
    assert a["position_error_m"] != b["position_error_m"]


def test_per_run_rrt_star_replans_from_each_runs_filter(small_config: SmallConfig) -> None:
    """``per_run``: each run grows its own trees (its planner stream), several per run."""
    cfg = _small_rrt(small_config, "per_run")
    a, b = simulate_run(cfg, "rrt_star", 0, 3), simulate_run(cfg, "rrt_star", 1, 3)
    assert a["planner_calls"] >= 2
    assert a["accel_rms"] != b["accel_rms"]


def test_unknown_rrt_star_path_mode_is_rejected(small_config: SmallConfig) -> None:
    cfg = small_config("rrt-vs-greedy")
    with pytest.raises(
        ConfigError,
        match=r"study.rrt_star_path = 'once' is out of range: allowed one of 'shared', 'per_run'",
    ):
        dataclasses.replace(cfg.study, rrt_star_path="once")


def test_run_nees_flags_a_mis_tuned_filter_and_not_a_consistent_one(
    small_config: SmallConfig,
) -> None:
    """The simulator's NEES along the studies' 20 s prior: a filter with the true noise model
    stays near the χ² means (3 and 6 states) and no run is flagged as diverged; one whose ranges
    are 10x noisier than it assumes is flagged in every run."""
    cfg = small_config("gp-vs-minsnap", duration_s=21.0)
    cfg = dataclasses.replace(cfg, prior=dataclasses.replace(cfg.prior, duration_s=20.0))
    noisy = dataclasses.replace(
        cfg,
        sensors=dataclasses.replace(cfg.sensors, range_noise_std=10 * cfg.sensors.range_noise_std),
    )
    prior = prior_trajectory(cfg.prior, cfg.connector.rate_hz)
    means = []
    for run in range(4):
        for truth in (cfg, noisy):
            sim = RunSimulator(cfg, draw_run_noise(truth, 0, run), prior.state_at(0))
            sim.execute(prior)
            series = sim.series()
            t = np.asarray(series["t"])
            judged = (t >= 2.0) & (t <= sim.t)  # the flown part, after the first two seconds
            position = np.asarray(series["position_nees"])[judged]
            bias = np.asarray(series["bias_nees"])[judged]
            flagged = diverged(position, 3) or diverged(bias, 6)
            assert flagged == (truth is noisy), (run, position.mean(), bias.mean())
            if truth is cfg:
                means.append((position.mean(), bias.mean()))
    position_mean, bias_mean = np.mean(means, axis=0)
    assert 2.0 < position_mean < 5.0 and 4.0 < bias_mean < 9.0


def test_a_filter_whose_covariance_broke_is_flagged_and_the_run_goes_on(
    small_config: SmallConfig,
) -> None:
    """After a long divergence the filter's covariance can lose positive definiteness
    numerically (the calibration's short-reach min-snap runs did); the filter then refuses range
    updates. The run must go on to its end with those updates counted and its NEES +inf, not stop
    the study."""
    cfg = small_config("gp-vs-minsnap", duration_s=6.0)
    prior = prior_trajectory(cfg.prior, cfg.connector.rate_hz)
    sim = RunSimulator(cfg, draw_run_noise(cfg, 0, 0), prior.state_at(0))
    # What the numerics leave after a divergence, made directly: an indefinite position block.
    sim.filter._P[0:3, 0:3] = -np.eye(3)
    sim.execute(prior)
    assert sim.done or sim.t == pytest.approx(prior.t_end, abs=0.05)
    assert sim.failed_updates > 0
    series = sim.series()
    flown = (np.asarray(series["t"]) > 0) & (np.asarray(series["t"]) <= sim.t)
    position_nees = np.asarray(series["position_nees"])[flown]
    assert np.isinf(position_nees).any() and diverged(position_nees, 3)


def test_a_block_form_stretch_continues_from_the_waypoint_at_rest(
    small_config: SmallConfig,
) -> None:
    """The block-form GP's flown end carries its end pulse (Δv/dt in the last sample); the next
    stretch is conditioned on the waypoint at rest, as every segment is, so it starts where the
    last one was meant to end and its peak-acceleration timing finds durations of seconds (an
    initial acceleration above a_max, the flown pulse, is one no duration can meet: the search
    never ended)."""
    cfg = small_config("gp-vs-minsnap", runs=1, duration_s=40.0)
    prior = prior_trajectory(cfg.prior, cfg.connector.rate_hz)
    plan = waypoint_planner(cfg, METHOD_SPECS["gp_block"], 0, 0)
    first = plan(prior.final_state, np.eye(21))
    assert np.linalg.norm(first.final_state.a) > cfg.connector.a_max  # the flown end pulse
    second = plan(first.final_state, np.eye(21))
    assert second.t_start == pytest.approx(first.t_end)
    np.testing.assert_allclose(second.p[0], first.p[-1], atol=1e-9)
    assert second.t_end - second.t_start < 5 * cfg.planning.waypoint_segments * 10.0


def test_a_planner_that_cannot_plan_from_a_repaired_covariance_holds_the_pose(
    small_config: SmallConfig, monkeypatch: pytest.MonkeyPatch
) -> None:
    """When the filter is so far gone that even its repaired covariance cannot be forecast, the
    run holds its pose to the end and is flagged (repaired_plans); a planner error from a healthy
    covariance still propagates."""
    cfg = small_config("adaptive-vs-position", runs=1, duration_s=9.0)

    def refusing_planner(*args: object, **kwargs: object) -> Callable[..., object]:
        def plan(*a: object) -> object:
            raise PlanningError("start covariance is not positive definite")

        return plan

    monkeypatch.setattr(simulate, "method_planner", refusing_planner)
    with pytest.raises(PlanningError):
        simulate_run(cfg, "adaptive", 0, 0)
    monkeypatch.setattr(simulate, "plannable_covariance", lambda P: (P, True))
    record = simulate_run(cfg, "adaptive", 0, 0)
    assert record["repaired_plans"] == 1 and record["t"][-1] == pytest.approx(9.0)
    assert record["accel_rms"] == [0.0, 0.0, 0.0]
