"""The arm study: a tiny `experiment arm` writes its keys, every executed joint trajectory passes
planner_node's safety gate, the filter's camera update equals the forecast's, and features outside
the field of view or behind the camera are never measured or used."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.arm.joint_motion import JointMotion, check_motion, imu_motion
from imu_ipp_ros.core.errors import ConfigError, ExperimentError, PlanningError
from imu_ipp_ros.core.estimation.eskf import ESKF, NominalState
from imu_ipp_ros.core.estimation.forecast import Forecaster
from imu_ipp_ros.core.estimation.sensors import Measurement, PinholeCamera
from imu_ipp_ros.core.planning.arm_pipeline import arm_receding_planner, safety_limits
from imu_ipp_ros.core.planning.receding import RecedingConfig
from imu_ipp_ros.core.planning.settings import load_planner_settings
from imu_ipp_ros.core.trajectories.trajectory import Trajectory
from imu_ipp_ros.experiments.arm_config import ArmStudyConfig, load_arm_study_config
from imu_ipp_ros.experiments.arm_simulate import ArmRun
from imu_ipp_ros.experiments.cli import run_experiment_command

NODES = 15  # a tiny tree: seconds per plan
TWO_METHODS = "study:\n  methods: [adaptive_gp, position_minsnap]\n"

SUMMARY_KEYS = {
    "final_position_trace",
    "per_segment_position_trace",
    "final_position_rmse_m",
    "final_accel_bias_rmse",
    "final_gyro_bias_rmse",
    "per_run_final_position_trace",
}


@pytest.fixture(scope="module")
def config() -> ArmStudyConfig:
    return load_arm_study_config(runs=1, segments=4, nodes=NODES)


@pytest.fixture(scope="module")
def arm_run(config: ArmStudyConfig) -> ArmRun:
    """One run of adaptive_gp, executed (4 segments over at least one stretch)."""
    run = ArmRun(config, "adaptive_gp", 0, 0)
    run.record = run.run()  # type: ignore[attr-defined]
    return run


def test_a_tiny_arm_study_writes_every_key_per_method(tmp_path: Path) -> None:
    """2 runs x 3 segments through the CLI: summary keys per method, figure, table, medians."""
    override = tmp_path / "two.yaml"
    override.write_text(TWO_METHODS)
    args = argparse.Namespace(
        name="arm", runs=2, duration=None, segments=3, nodes=NODES, seed=0, workers=1,
        out=str(tmp_path / "out"), scheduler=None, resume=False, config=str(override),
    )  # fmt: skip
    assert run_experiment_command(args, progress=False) == 0
    out = tmp_path / "out"
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["partial"] and summary["segments"] == 3 and summary["max_nodes"] == NODES
    records = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(records) == 4
    for method in ("adaptive_gp", "position_minsnap"):
        entry = summary["methods"][method]
        assert set(entry) >= SUMMARY_KEYS
        mine = sorted((r for r in records if r["method"] == method), key=lambda r: r["run"])
        traces = np.array([r["position_trace"] for r in mine])
        assert traces.shape == (2, 4)  # the start and three segments
        np.testing.assert_allclose(entry["per_segment_position_trace"], np.median(traces, axis=0))
        assert entry["per_run_final_position_trace"] == traces[:, -1].tolist()
        errors = np.array([r["position_error_m"][-1] for r in mine])
        assert entry["final_position_rmse_m"] == pytest.approx(np.sqrt(np.mean(errors**2)))
        assert all(r["mean_visible_features"] > 0 for r in mine)
    assert (out / "fig_position_trace.png").stat().st_size > 0
    table = (out / "table.md").read_text()
    assert "0.704" in table and "2.54" in table and "adaptive_gp vs position_minsnap" in table


def test_the_arm_study_reads_the_online_tree_size_and_refuses_foreign_options() -> None:
    """Default tree size = planner.yaml's rrt_star.max_nodes; --duration and bad keys fail clearly."""
    online = load_planner_settings().rrt_star.max_nodes
    assert load_arm_study_config().planner.rrt_star.max_nodes == online
    assert load_arm_study_config(nodes=40).planner.rrt_star.max_nodes == 40
    args = argparse.Namespace(
        name="arm", runs=1, duration=30.0, segments=None, nodes=None, seed=0, workers=1,
        out="unused", scheduler=None, resume=False, config=None,
    )  # fmt: skip
    with pytest.raises(ExperimentError, match="--duration does not apply to the arm study"):
        run_experiment_command(args, progress=False)
    with pytest.raises(ConfigError, match=r"study\.segments"):
        load_arm_study_config(segments=0)


def test_every_executed_joint_trajectory_passes_planner_nodes_safety_check(
    arm_run: ArmRun,
) -> None:
    """Each published motion passes the independent check (limits at and between waypoints,
    collisions, ends at rest) and planner_node's gate (RecedingPlanner.check, which also needs the
    start at the joint state); the arm sim executed exactly it; a faster copy is refused."""
    scene = arm_run.scene
    assert arm_run.published
    limits = safety_limits(scene.arm_settings, scene.ur5)
    gate = arm_receding_planner(
        arm_run.settings, scene.arm_settings, scene.ur5, arm_run.config.imu, arm_run.camera,
        scene.extrinsics, scene.bounds, RecedingConfig(),
    )  # fmt: skip
    q_prev = scene.q_start
    bounds = (limits.lower, limits.upper, limits.velocity, limits.acceleration)
    for motion in arm_run.published:
        assert check_motion(motion, *bounds, scene.ur5.in_collision) is None
        gate.check(motion, q_prev)  # raises PlanningError when unsafe
        times = np.linspace(motion.t_start, motion.t_end, 50)[:-1]
        np.testing.assert_allclose(arm_run.sim.joints(times)[0], motion.evaluate(times)[0])
        q_prev = motion.q[-1]
    motion = arm_run.published[0]
    hurried = JointMotion(motion.t[0] + (motion.t - motion.t[0]) / 4, motion.q, 4 * motion.qd,
                          16 * motion.qdd)  # fmt: skip
    with pytest.raises(PlanningError, match="unsafe trajectory"):
        gate.check(hurried, scene.q_start)


def test_the_filters_camera_update_equals_the_forecast_on_the_same_schedule(
    arm_run: ArmRun,
) -> None:
    """The run's own update path (ArmRun._frame on its map camera) fed the noise-free IMU of an
    executed stretch and zero-innovation frames at 20 Hz gives the forecast's covariance (1e-9)."""
    config, scene = arm_run.config, arm_run.scene
    motion = arm_run.published[0]
    rate = config.planner.connector.rate_hz
    times = motion.t_start + np.arange(int(min(motion.t_end - motion.t_start, 4.0) * rate)) / rate
    traj = imu_motion(scene.ur5, motion, times)
    c, R_IS = scene.extrinsics
    P0 = config.prior.covariance()
    f, w = traj.specific_force(), traj.omega
    arm_run.filter = ESKF(
        NominalState(traj.p[0], traj.v[0], traj.R[0], c=c, R_IS=R_IS), P0, config.imu,
        imu0=(f[0], w[0]), t0=traj.t[0],
    )  # fmt: skip
    camera = arm_run.camera
    used = 0
    for k in range(1, len(traj)):
        arm_run.filter.predict_to(traj.t[k], f[k], w[k])
        s = arm_run.filter.state
        z, _, visible = camera.model(s.r[None], s.R[None], s.c, s.R_IS)
        idx = np.flatnonzero(visible[0])
        used += idx.size
        arm_run._frame(Measurement(camera.ids[idx], z[0, idx]))
    assert used > 0
    forecast = Forecaster(config.imu, [camera]).forecast(
        P0, [traj], update_every=config.planner.update_every, extrinsics=scene.extrinsics
    )
    P_kf = arm_run.filter.P
    assert np.abs(forecast.P[0] - P_kf).max() <= 1e-9 * np.abs(P_kf).max()


def test_features_outside_the_view_or_behind_the_camera_are_never_measured_or_used(
    config: ArmStudyConfig,
) -> None:
    """measure() returns only features in front and inside the image; in the forecast, features
    behind the camera or outside its field of view change nothing (bit for bit)."""
    cam = config.camera
    inside = np.array([[0.1, 0.05, 1.0], [-0.2, 0.1, 2.0], [0.0, 0.0, 0.5]])
    outside = np.array([[0.0, 0.0, -1.0], [2.0, 0.0, 1.0], [0.0, -3.0, 1.0], [0.1, 0.0, 0.05]])
    kwargs = dict(fx=cam.fx, fy=cam.fy, cx=cam.cx, cy=cam.cy, width=cam.width,
                  height=cam.height, min_depth=cam.min_depth, max_depth=cam.max_depth)  # fmt: skip
    everything = PinholeCamera(np.vstack([inside, outside]), **kwargs)  # type: ignore[arg-type]
    rng = np.random.default_rng(1)
    pose = (np.zeros(3), np.eye(3), np.zeros(3), np.eye(3))
    for _ in range(20):
        assert everything.measure(*pose, rng).ids.tolist() == [0, 1, 2]
    only_visible = PinholeCamera(inside, **kwargs)  # type: ignore[arg-type]
    t = np.arange(0.0, 2.0, 0.05)
    phi = np.column_stack([0.05 * np.sin(t), 0.03 * np.cos(t), 0 * t])
    traj = Trajectory(
        t, np.column_stack([0.02 * np.sin(t), 0 * t, 0 * t]),
        np.column_stack([0.02 * np.cos(t), 0 * t, 0 * t]),
        np.column_stack([-0.02 * np.sin(t), 0 * t, 0 * t]), so3.exp(phi),
        np.column_stack([0.05 * np.cos(t), -0.03 * np.sin(t), 0 * t]),
    )  # fmt: skip
    P0 = config.prior.covariance()
    a = Forecaster(config.imu, [everything]).forecast(P0, [traj], update_every=1)
    b = Forecaster(config.imu, [only_visible]).forecast(P0, [traj], update_every=1)
    np.testing.assert_array_equal(a.P, b.P)
    none = Forecaster(config.imu, []).forecast(P0, [traj], update_every=1)
    assert np.trace(a.P[0, :3, :3]) < np.trace(none.P[0, :3, :3])  # the visible ones do inform
