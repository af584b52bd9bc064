"""One Monte Carlo run of the arm study: the UR5 with a camera and an IMU, planned as online.

A run of method ``m`` with index ``i``:

1. draws its truth from the per-run streams (:mod:`.streams`, shared by every method): the initial
   biases (from scenario.yaml's prior), the filter's initial pose and velocity error, the camera
   extrinsics' error (``truth``), and the error of every feature's map position (``map``);
2. starts the arm at rest at the study's start (:mod:`.arm_scene`) and the ESKF there;
3. plans each stretch exactly as planner_node does
   (:func:`~imu_ipp_ros.core.planning.arm_pipeline.arm_receding_planner`: belief RRT* at the tree
   size of planner.yaml with the method's cost and connector, UR5 edge validator, HAP roadmap
   sampling, IK conversion, and the final safety gate ``RecedingPlanner.release`` before the motion
   is "published") from the filter's covariance at the stretch's start, with the arm at rest
   (simulated time waits for the planner, as in ``imu-ipp demo``);
4. executes the published joint motion as the UR driver does (the arm sim's core,
   :class:`~imu_ipp_ros.core.arm.flange_sim.FlangeSimulator`: quintic joint interpolation, the IMU
   read through the arm's kinematics at 200 Hz with the mount of arm.yaml, the camera's pixels of the
   features in view at 20 Hz), with the ESKF predicting on every IMU sample and updating on every
   frame with the map camera (the same :class:`~imu_ipp_ros.core.estimation.sensors.PinholeCamera`
   the forecast uses);
5. records, at the start and at the end of each executed segment (a planned edge; at the first IMU
   sample at or after its end), ``tr(P_r)``, ``tr(P_b)``, ‖r̂ − r‖, ‖b̂_f − b_f‖, ‖b̂_ω − b_ω‖ (the
   true biases of the last sample of that 50 ms simulation step: within 2e-5 m/s² of the
   instant's at scenario.yaml's bias random walk) and the NEES of the position and bias blocks, until
   ``study.segments`` segments have been executed.

The record's ``t`` is the segment index (0 = the start), so the study's statistics are per segment.
The IMU white noise and bias walk come from one stream consumed on the same 50 ms grid by every
method (paired sample by sample); the pixel noise is drawn only for the features in view, so it is
paired in distribution only.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from ..core import so3
from ..core.arm.flange_sim import FlangeSimulator
from ..core.arm.joint_motion import JointMotion
from ..core.checks import Array
from ..core.errors import ExperimentError, ImuIppError
from ..core.estimation.eskf import ESKF, NominalState
from ..core.estimation.sensors import Measurement
from ..core.estimation.state import ATTITUDE, BIAS, POSITION, VELOCITY
from ..core.planning.arm_pipeline import arm_receding_planner
from ..core.planning.cost import bias_uncertainty
from ..core.planning.receding import RecedingConfig, RecedingPlanner
from ..core.planning.settings import PlannerSettings
from .arm_config import ARM_METHODS, ArmStudyConfig
from .arm_scene import ArmScene, arm_scene, cameras, roadmap_sampler
from .consistency import nees
from .diagnostics import lambda_crossing_s
from .streams import run_generator

__all__ = ["MAX_PLAN_ATTEMPTS", "ArmRun", "method_settings", "simulate_arm_run"]

MAX_PLAN_ATTEMPTS = 10
"""Failed plans in a row before a run gives up (planner_node would keep trying every tick)."""


def method_settings(config: ArmStudyConfig, method: str) -> PlannerSettings:
    """planner.yaml's settings (with the study's overrides) and the method's cost and connector.

    Raises:
        ExperimentError: for an unknown method.
    """
    if method not in ARM_METHODS:
        raise ExperimentError(f"unknown arm method {method!r}; valid: {list(ARM_METHODS)}")
    spec = ARM_METHODS[method]
    planner = config.planner
    return dataclasses.replace(
        planner,
        connector_kind=spec.connector,
        cost=dataclasses.replace(planner.cost, mode=spec.cost_mode),
    )


class ArmRun:
    """One run (module docstring); :meth:`run` executes it, ``published`` keeps every joint motion
    sent to the arm, ``scene`` and ``receding`` what planned them.

    Args:
        config: The study.
        method: A key of :data:`.arm_config.ARM_METHODS`.
        run_index: The run (the pairing key).
        seed: The study seed.
    """

    def __init__(self, config: ArmStudyConfig, method: str, run_index: int, seed: int) -> None:
        self.config = config
        self.method = method
        self.settings = method_settings(config, method)
        study = config.study
        self.scene: ArmScene = arm_scene(study.arm_file, study.start, config.features)
        scene, prior = self.scene, config.prior
        truth = run_generator(seed, run_index, "truth")
        accel_bias0 = truth.normal(0.0, prior.accel_bias, 3)
        gyro_bias0 = truth.normal(0.0, prior.gyro_bias, 3)
        init_std = np.repeat([prior.position, prior.velocity, prior.attitude], 3)
        init_error = truth.standard_normal(9) * init_std
        c, R_IS = scene.extrinsics
        c_true = c + truth.standard_normal(3) * prior.extrinsic_position
        R_IS_true = R_IS @ so3.exp(truth.standard_normal(3) * prior.extrinsic_rotation)
        map_error = run_generator(seed, run_index, "map").normal(
            0.0, config.features.map_std_m, scene.features.shape
        )
        true_camera, self.camera = cameras(config, scene, map_error)
        self.sim = FlangeSimulator(
            scene.ur5,
            config.imu,
            true_camera,
            (c_true, R_IS_true),
            run_generator(seed, run_index, "imu_noise"),
            scene.q_start,
            accel_bias0=accel_bias0,
            gyro_bias0=gyro_bias0,
            range_rate_hz=config.camera.rate_hz,
            measurement_rng=run_generator(seed, run_index, "camera_noise"),
        )
        T0 = scene.ur5.fk(scene.q_start)
        start = NominalState(
            r=T0[:3, 3] + init_error[POSITION],
            v=init_error[VELOCITY],
            R=T0[:3, :3] @ so3.exp(init_error[ATTITUDE]),
            c=c,
            R_IS=R_IS,
        )
        self.filter = ESKF(start, prior.covariance(), config.imu)
        self.accel_bias, self.gyro_bias = accel_bias0.copy(), gyro_bias0.copy()
        self.receding: RecedingPlanner = arm_receding_planner(
            self.settings,
            scene.arm_settings,
            scene.ur5,
            config.imu,
            self.camera,
            scene.extrinsics,
            scene.bounds,
            RecedingConfig(),
            roadmap_sampler(scene.roadmap, scene.bounds),
        )
        self.rng = run_generator(seed, run_index, "planner")
        self.published: list[JointMotion] = []
        self.segment_ends: list[float] = []  # planned segment end times not yet reached [s]
        self.series: dict[str, list[float]] = {k: [] for k in _SEGMENT_SERIES}
        self.frames = self.frames_seen = self.features_seen = 0
        self.delta_t: list[float] = []
        self.delta: list[float] = []
        self.plan_stats: list[dict[str, Any]] = []
        self.plan_failures: dict[str, int] = {}

    def _record_segment(self, t: float) -> None:
        s, P = self.filter.state, self.filter.P
        q = self.sim.joints([t])[0][0]
        T = self.scene.ur5.fk(q)
        e_r = s.r - T[:3, 3]
        e_b = np.concatenate([s.b_f - self.accel_bias, s.b_w - self.gyro_bias])
        values = {
            "segment_end_s": t,
            "position_trace": float(np.trace(P[POSITION, POSITION])),
            "bias_trace": float(np.trace(P[BIAS, BIAS])),
            "position_error_m": float(np.linalg.norm(e_r)),
            "accel_bias_error": float(np.linalg.norm(e_b[:3])),
            "gyro_bias_error": float(np.linalg.norm(e_b[3:])),
            "position_nees": float(nees(e_r, P[POSITION, POSITION])),
            "bias_nees": float(nees(e_b, P[BIAS, BIAS])),
            "bias_uncertainty": float(bias_uncertainty(P, self.settings.cost.delta)[0]),
        }
        for key, value in values.items():
            self.series[key].append(value)

    @property
    def segments_done(self) -> int:
        """Segments executed so far (the start's entry excluded)."""
        return len(self.series["position_trace"]) - 1

    def _plan(self) -> None:
        """Plan the next stretch at rest from the filter's belief, gate it and send it.

        A plan that fails (no feasible tree, a branch the joint conversion or the final gate
        rejects) is planned again with the next draws, as planner_node does at its next tick; the
        failures are counted by message.

        Raises:
            ExperimentError: after :data:`MAX_PLAN_ATTEMPTS` failures in a row.
        """
        now = self.sim.t
        q_now = self.sim.joints([now])[0][0]
        for _ in range(MAX_PLAN_ATTEMPTS):
            try:
                stretch = self.receding.next_stretch(
                    lambda: now, lambda: q_now, self.filter.t, self.filter.P, self.rng
                )
                motion = self.receding.release(stretch, now, q_now, now)
                break
            except ImuIppError as err:
                reason = f"{type(err).__name__}: {str(err).split(':')[0]}"
                self.plan_failures[reason] = self.plan_failures.get(reason, 0) + 1
        else:
            raise ExperimentError(
                f"{MAX_PLAN_ATTEMPTS} plans in a row failed at t = {now:.2f} s: "
                f"{self.plan_failures}"
            )
        self.receding.commit(motion)
        self.sim.execute(motion)
        self.published.append(motion)
        plan = stretch.plan
        if plan.tree is None or plan.nodes is None:
            raise ExperimentError("the arm study's planner must return its tree (RRT*)")
        self.segment_ends = [float(t) for t in plan.tree.t[list(plan.nodes)][1:]]
        stats = plan.stats
        self.plan_stats.append(
            {
                "t": now,
                "nodes": stats.nodes,
                "segments": len(self.segment_ends),
                "duration_s": plan.trajectory.duration,
                "seconds": stretch.planning_s,
                "rejections": dict(stats.rejections),
            }
        )

    def _filter(self, imu_t: Array, accel: Array, gyro: Array, frames: list[Any]) -> None:
        """Predict on every IMU sample, update on every frame at its sample, record segment ends."""
        pending = list(frames)
        for k, t in enumerate(imu_t):
            self.filter.predict_to(float(t), accel[k], gyro[k])
            while pending and pending[0][0] <= t + 1e-9:
                _, measurement = pending.pop(0)
                self._frame(measurement)
            while self.segment_ends and self.segment_ends[0] <= t + 1e-9:
                self.segment_ends.pop(0)
                self._record_segment(float(t))
                if self.segments_done >= self.config.study.segments:
                    return

    def _frame(self, measurement: Measurement) -> None:
        self.frames += 1
        seen = len(measurement.ids)
        self.features_seen += seen
        if seen:
            self.frames_seen += 1
            self.filter.update(self.camera, measurement)
        self.delta_t.append(self.filter.t)
        self.delta.append(float(bias_uncertainty(self.filter.P, self.settings.cost.delta)[0]))

    def run(self) -> dict[str, Any]:
        """Execute the run and return its record (module docstring)."""
        started, cpu_started = time.perf_counter(), time.process_time()
        self._record_segment(0.0)
        step = self.config.study.step_s
        k = 0
        while self.segments_done < self.config.study.segments:
            if not self.receding.executing(self.sim.t) and not self.segment_ends:
                self._plan()
            k += 1
            out = self.sim.step(k * step)
            if out.imu is None:
                continue
            self.accel_bias, self.gyro_bias = out.imu.accel_bias[-1], out.imu.gyro_bias[-1]
            self._filter(out.imu.t, out.imu.accel, out.imu.gyro, out.ranges)
        record: dict[str, Any] = {
            "method": self.method,
            "run": None,
            "plan_start_s": 0.0,
            "t": list(range(self.config.study.segments + 1)),
            **{key: list(values) for key, values in self.series.items()},
            "lambda_crossing_s": lambda_crossing_s(
                self.delta_t, self.delta, self.settings.cost.threshold, 0.0
            ),
            "aided_fraction": self.frames_seen / self.frames if self.frames else None,
            "mean_visible_features": self.features_seen / self.frames if self.frames else None,
            "frames": self.frames,
            "executed_s": self.series["segment_end_s"][-1],
            "planner_calls": len(self.plan_stats),
            "plans": self.plan_stats,
            "plan_failures": self.plan_failures,
            "max_nodes": self.settings.rrt_star.max_nodes,
        }
        below = [
            i
            for i, d in enumerate(self.series["bias_uncertainty"])
            if d < self.settings.cost.threshold
        ]
        record["lambda_crossing_segment"] = below[0] if below else None
        record["wall_s"] = time.perf_counter() - started
        record["cpu_s"] = time.process_time() - cpu_started
        return record


_SEGMENT_SERIES = (
    "segment_end_s",
    "position_trace",
    "bias_trace",
    "position_error_m",
    "accel_bias_error",
    "gyro_bias_error",
    "position_nees",
    "bias_nees",
    "bias_uncertainty",
)
"""What a run records at the start and at each segment end."""


def simulate_arm_run(
    config: ArmStudyConfig, method: str, run_index: int, seed: int
) -> dict[str, Any]:
    """Simulate run ``run_index`` of ``method`` and return its record (module docstring).

    Raises:
        ExperimentError: for an unknown method; planning and estimation errors propagate.
    """
    record = ArmRun(config, method, run_index, seed).run()
    record["run"] = run_index
    record["seed"] = seed
    return record
