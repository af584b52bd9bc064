"""``imu-ipp demo``: the closed loop (arm sim + estimator + planner) in one process, recorded.

Four rclpy nodes share one context and one executor and talk over DDS on this host:
``arm_sim_node`` (the simulated UR5, its flange IMU and range sensor; it owns simulated time and
publishes ``/clock``), ``estimator_node`` (the ESKF), ``planner_node`` (receding-horizon belief
RRT*, on simulated time) and a recorder writing every topic to ``<out>/demo.mcap``.

The simulation is stepped in 40 ms steps (each publishing the 125 Hz joint states, 200 Hz IMU
samples and 20 Hz ranges it spans), as fast as the nodes keep up: a steady-clock timer in the
executor (rclpy's EventsExecutor, whose cost does not grow with the number of entities) takes the
next step once everything the previous one published has been delivered. While the planner plans (in its
worker thread), simulated time waits for it (lock-step), so the run is faster than real time and
independent of the machine's speed; the real planning latency is measured and reported against the
stretch durations (``bench/bench_planner_latency.py`` measures it on its own).

At the end the MCAP file is read back (``ros.bag``) for a figure (``<out>/demo.png``: bias and
position standard deviations over time, the executed 3-D path) and a summary on stdout.
"""

from __future__ import annotations

import dataclasses
import os
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .core import so3
from .core.checks import Array
from .core.config import config_path, deep_merge, read_yaml
from .core.errors import ConfigError
from .core.estimation.state import ACCEL_BIAS, BIAS, GYRO_BIAS, POSITION, STATE_DIM
from .core.planning.scenario import load_scenario

__all__ = ["DemoResult", "run_demo"]

COVARIANCE_TOPIC = "/estimator/covariance"
TRUTH_TOPIC = "/arm_sim/ground_truth"
ODOMETRY_TOPIC = "/estimator/odometry"
TRAJECTORY_TOPIC = "/scaled_joint_trajectory_controller/joint_trajectory"


@dataclasses.dataclass(frozen=True)
class DemoResult:
    """What a demo run produced.

    Attributes:
        mcap: The recording.
        figure: The PNG.
        segments: Trajectories the arm executed.
        bias_trace: ``tr(P_b)`` at the first and last estimate [(m/s^2)^2 + (rad/s)^2].
        position_std: RMS position std at the first and last estimate [m].
        planning_s: Wall time of each plan [s].
        latency_s: Wall time from receiving the estimate a plan started from to publishing its
            trajectory [s].
        stretch_s: Duration of each planned stretch [s].
        wall_s: Wall time of the run [s].
        counts: Messages recorded per topic.
        position_error: Median and largest distance between estimated and true IMU position
            from the first stretch on [m].
    """

    mcap: Path
    figure: Path
    segments: int
    bias_trace: tuple[float, float]
    position_std: tuple[float, float]
    planning_s: tuple[float, ...]
    latency_s: tuple[float, ...]
    stretch_s: tuple[float, ...]
    wall_s: float
    counts: dict[str, int]
    position_error: tuple[float, float] = (np.nan, np.nan)


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in d.items():
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _parameters(values: Mapping[str, Any]) -> list[Any]:
    from rclpy.parameter import Parameter

    return [
        Parameter(k, value=list(v) if isinstance(v, tuple) else v)
        for k, v in _flatten(values).items()
    ]


def _node_params(
    demo: Mapping[str, Any], node: str, base: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    section = (demo.get(node) or {}).get("ros__parameters") or {}
    return deep_merge(base or {}, section)


def _call(executor: Any, fn: Any, *args: Any) -> Any:
    """Run ``fn(*args)`` on the executor's thread (between two callbacks) and return its result."""
    task = executor.create_task(fn, *args)
    while not task.done():
        time.sleep(1e-4)
    if task.exception() is not None:
        raise task.exception()
    return task.result()


class _Driver:
    """Steps the simulation, lock-step with the planner; :meth:`tick` runs on the executor's thread.

    Each call of :meth:`tick` does at most one step, and only when the previous step's messages have
    all been recorded (a barrier: the recorder subscribes to everything, so they were delivered)
    and the planner is not planning; otherwise it returns at once. ``done`` completes after
    ``steps`` steps and a short drain.
    """

    def __init__(
        self, arm: Any, estimator: Any, planner: Any, recorder: Any, steps: int, dt: float
    ) -> None:
        from rclpy.task import Future

        self.arm, self.estimator, self.planner, self.recorder = arm, estimator, planner, recorder
        self.steps, self.dt, self.k = steps, dt, 0
        self.done: Future = Future()
        self._before: dict[str, int] = {}
        self._since = time.perf_counter()

    def _delivered(self) -> bool:
        counts = self.recorder.counts
        return all(
            counts.get(t, 0) - self._before.get(t, 0) >= n for t, n in self.arm.last_counts.items()
        )

    def tick(self) -> bool:
        """One step if the barrier allows; returns whether it stepped."""
        if self.done.done() or self.planner.busy:
            return False
        waited = time.perf_counter() - self._since
        if not self._delivered() and waited < _BARRIER_TIMEOUT_S:
            return False
        if self.k >= self.steps:
            if waited > _DRAIN_S:
                self.done.set_result(True)
            return False
        self._before = dict(self.recorder.counts)
        self.arm.advance(self.dt)
        self.k += 1
        self._since = time.perf_counter()
        return True


_BARRIER_TIMEOUT_S = 0.2  # a step whose messages have not all arrived by then goes ahead anyway
_DRAIN_S = 0.2  # after the last step, let the last messages through before finishing


def _estimator_overrides(scenario: Any, T_start: Array) -> dict[str, Any]:
    """The estimator's map, noise and extrinsics from the scenario, so all three nodes agree, and
    its start pose: the IMU pose ``T_start`` (4, 4) in ``base_link`` at the arm's start joints
    (position and yaw; roll and pitch come from the estimator's static initialisation)."""
    imu = dataclasses.asdict(scenario.imu)
    return {
        "initial_position": [float(x) for x in T_start[:3, 3]],
        "initial_yaw": float(np.arctan2(T_start[1, 0], T_start[0, 0])),
        "landmarks": [float(x) for x in np.ravel(scenario.landmarks)],
        "range_noise_std": float(scenario.range_noise_std),
        "max_range": float(scenario.max_range) + 1.0,
        "extrinsic_c": [float(x) for x in scenario.extrinsics[0]],
        "extrinsic_rotvec": [float(x) for x in so3.log(scenario.extrinsics[1])],
        "noise": {k: float(v) for k, v in imu.items()},
    }


def run_closed_loop(
    out: Path, duration: float, seed: int, demo_file: str | Path | None = None
) -> DemoResult:
    """Run the closed loop for ``duration`` simulated seconds and record it (module docstring).

    Raises:
        ConfigError: bad demo configuration; ImuIppError from the nodes' start-up.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise ConfigError(f"duration must be > 0 [s], got {duration!r}")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from .ros.arm_sim_node import ArmSimNode
    from .ros.estimator_node import EstimatorNode
    from .ros.mcap_recorder import McapRecorder
    from .ros.planner_node import PlannerNode

    demo = read_yaml(demo_file or config_path("demo.yaml"))
    settings = demo.get("demo") or {}
    unknown = sorted(set(settings) - {"step_hz"})
    if unknown:
        raise ConfigError(f"unknown key(s) {unknown} in demo.yaml 'demo'; valid: step_hz")
    rate = float(settings.get("step_hz", 25.0))
    if not (np.isfinite(rate) and rate > 0):
        raise ConfigError(f"demo.step_hz must be > 0 [Hz], got {rate!r}")
    planner_base = read_yaml(config_path("planner.yaml"))["planner_node"]["ros__parameters"]
    scenario = load_scenario()
    out.mkdir(parents=True, exist_ok=True)
    mcap = out / "demo.mcap"
    sim_time = {"use_sim_time": True}
    context = Context()
    rclpy.init(context=context, args=[])
    nodes: list[Any] = []
    executor: Any = None
    tic = time.perf_counter()
    # Fewer entities per wait set: the executor rebuilds it for every callback.
    common: dict[str, Any] = {"context": context, "start_parameter_services": False}
    try:
        arm_params = deep_merge(
            _node_params(demo, "arm_sim_node"),
            {"seed": seed, "stepping": "external", "publish_clock": True},
        )
        arm = ArmSimNode(parameter_overrides=_parameters(arm_params), **common)
        est_params = deep_merge(
            _node_params(
                demo,
                "estimator_node",
                _estimator_overrides(scenario, arm.arm.fk(arm.sim.joints([arm.t])[0][0])),
            ),
            sim_time,
        )
        estimator = EstimatorNode(parameter_overrides=_parameters(est_params), **common)
        plan_params = deep_merge(
            _node_params(demo, "planner_node", planner_base), {**sim_time, "seed": seed}
        )
        planner = PlannerNode(parameter_overrides=_parameters(plan_params), **common)
        recorder = McapRecorder(mcap, clock=lambda: round(arm.t * 1e9), **common)
        nodes = [arm, estimator, planner, recorder]
        executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        time.sleep(0.3)  # DDS discovery of this process's own topics
        _call(executor, recorder.discover)
        driver = _Driver(arm, estimator, planner, recorder, round(duration * rate), 1.0 / rate)
        while not driver.done.done():
            if not _call(executor, driver.tick):
                time.sleep(2e-4)
        _call(executor, recorder.close)
        segments = arm.trajectories
        planning = tuple(s.planning_s for s in planner.stretches)
        latency = tuple(planner.latencies)
        stretch = tuple(s.plan.trajectory.duration for s in planner.stretches)
        counts = dict(recorder.counts)
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=2.0)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    wall = time.perf_counter() - tic
    series = read_series(mcap)
    figure = out / "demo.png"
    plot_demo(series, figure)
    P_b, P_r = series["bias_trace"], series["position_var"]
    return DemoResult(
        mcap,
        figure,
        segments,
        (float(P_b[0]), float(P_b[-1])) if P_b.size else (np.nan, np.nan),
        (float(np.sqrt(P_r[0] / 3)), float(np.sqrt(P_r[-1] / 3))) if P_r.size else (np.nan, np.nan),
        planning,
        latency,
        stretch,
        wall,
        counts,
        _position_error(series),
    )


def _position_error(series: Mapping[str, Array]) -> tuple[float, float]:
    """Median and max |p_est - p_true| [m] from the first stretch on (truth at the nearest step)."""
    first = series["t_segments"][0] if series["t_segments"].size else -np.inf
    keep = series["t_est"] >= first
    t_est, p_est, t_true = series["t_est"][keep], series["p_est"][keep], series["t_truth"]
    if not t_est.size or not t_true.size:
        return (np.nan, np.nan)
    k = np.clip(np.searchsorted(t_true, t_est), 0, t_true.size - 1)
    err = np.linalg.norm(p_est - series["p_truth"][k], axis=1)
    return float(np.median(err)), float(err.max())


def read_series(mcap: Path) -> dict[str, Array]:
    """Time series for the figure, read back from the recording.

    Returns:
        ``t_cov``, ``accel_bias_std`` (N, 3), ``gyro_bias_std`` (N, 3), ``position_std`` (N, 3),
        ``bias_trace``, ``position_var`` (N,), ``t_truth``, ``p_truth`` (M, 3), ``t_est``,
        ``p_est`` (K, 3), ``t_segments`` (S,).
    """
    from .ros.bag import BagReader, decode

    cov: list[tuple[float, Array]] = []
    truth: list[tuple[float, Array]] = []
    est: list[tuple[float, Array]] = []
    seg: list[float] = []
    with BagReader(mcap) as bag:
        for m in bag.messages([COVARIANCE_TOPIC, TRUTH_TOPIC, ODOMETRY_TOPIC, TRAJECTORY_TOPIC]):
            t = m.log_time_ns * 1e-9
            msg = decode(m)
            if m.topic == COVARIANCE_TOPIC:
                cov.append((t, np.diag(np.asarray(msg.data).reshape(STATE_DIM, STATE_DIM))))
            elif m.topic == TRAJECTORY_TOPIC:
                seg.append(t)
            else:
                pos = msg.pose.pose.position
                (truth if m.topic == TRUTH_TOPIC else est).append(
                    (t, np.array([pos.x, pos.y, pos.z]))
                )
    d = np.array([c for _, c in cov]).reshape(-1, STATE_DIM)
    return {
        "t_cov": np.array([t for t, _ in cov]),
        "accel_bias_std": np.sqrt(d[:, ACCEL_BIAS]),
        "gyro_bias_std": np.sqrt(d[:, GYRO_BIAS]),
        "position_std": np.sqrt(d[:, POSITION]),
        "bias_trace": d[:, BIAS].sum(axis=1),
        "position_var": d[:, POSITION].sum(axis=1),
        "t_truth": np.array([t for t, _ in truth]),
        "p_truth": np.array([p for _, p in truth]).reshape(-1, 3),
        "t_est": np.array([t for t, _ in est]),
        "p_est": np.array([p for _, p in est]).reshape(-1, 3),
        "t_segments": np.array(seg),
    }


def plot_demo(series: Mapping[str, Array], path: Path) -> None:
    """The demo figure: bias stds, position stds (segment starts marked) and the 3-D path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 4.5))
    t = series["t_cov"]
    axes = [
        fig.add_subplot(1, 3, 1),
        fig.add_subplot(1, 3, 2),
        fig.add_subplot(1, 3, 3, projection="3d"),
    ]
    for k, axis in enumerate("xyz"):
        axes[0].semilogy(t, series["accel_bias_std"][:, k], label=f"accel b_{axis} [m/s²]")
        axes[0].semilogy(t, series["gyro_bias_std"][:, k], "--", label=f"gyro b_{axis} [rad/s]")
        axes[1].plot(t, series["position_std"][:, k] * 1e3, label=f"σ_{axis}")
    for ax in axes[:2]:
        for ts in series["t_segments"]:
            ax.axvline(ts, color="0.8", lw=0.8, zorder=0)
        ax.set_xlabel("simulated time [s]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    axes[0].set_title("IMU bias standard deviations")
    axes[1].set_title("position standard deviation [mm]")
    # Estimates from the first stretch on (before it the filter is still being initialised).
    first = series["t_segments"][0] if series["t_segments"].size else -np.inf
    p, q = series["p_truth"], series["p_est"][series["t_est"] >= first]
    axes[2].plot(p[:, 0], p[:, 1], p[:, 2], lw=1.2, label="executed (truth)")
    if len(q):
        axes[2].plot(q[:, 0], q[:, 1], q[:, 2], lw=0.8, alpha=0.7, label="estimated")
    axes[2].set_title("executed IMU path in base_link [m]")
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def summary(result: DemoResult) -> str:
    """The short text summary printed by ``imu-ipp demo``."""
    lat = np.array(result.latency_s)
    stretch = np.array(result.stretch_s)
    lines = [
        f"closed-loop demo: {result.segments} segments executed in {result.wall_s:.1f} s wall",
        f"  bias trace tr(P_b): {result.bias_trace[0]:.3g} -> {result.bias_trace[1]:.3g} "
        "[(m/s^2)^2 + (rad/s)^2]",
        f"  position std (RMS per axis): {result.position_std[0] * 1e3:.2f} -> "
        f"{result.position_std[1] * 1e3:.2f} mm; error vs truth: median "
        f"{result.position_error[0] * 1e3:.1f} mm, max {result.position_error[1] * 1e3:.1f} mm",
    ]
    if lat.size:
        lines.append(
            f"  planning latency (estimate -> published trajectory): mean {lat.mean():.2f} s, "
            f"max {lat.max():.2f} s; stretches {stretch.min():.1f}-{stretch.max():.1f} s "
            "(simulated time waits for the planner)"
        )
    lines += [
        f"  recording: {result.mcap} ({sum(result.counts.values())} messages, {len(result.counts)} topics)",
        f"  figure: {result.figure}",
    ]
    return "\n".join(lines)


def run_demo(args: Any) -> int:
    """Entry point of ``imu-ipp demo`` (``args.out``, ``args.duration``, ``args.seed``)."""
    result = run_closed_loop(Path(args.out), float(args.duration), int(args.seed))
    print(summary(result))
    return 0
