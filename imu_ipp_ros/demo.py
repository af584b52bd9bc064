"""``imu-ipp demo``: the closed loop (arm sim + estimator + planner) in one process, recorded.

Four rclpy nodes share one context and one executor and talk over DDS on this host:
``arm_sim_node`` (the simulated UR5, its flange IMU and range sensor; it owns simulated time and
publishes ``/clock``), ``estimator_node`` (the ESKF), ``planner_node`` (receding-horizon belief
RRT*, on simulated time) and a recorder writing every topic to ``<out>/demo.mcap``.

The simulation is stepped in 40 ms steps (each publishing the 125 Hz joint states, 200 Hz IMU
samples and 20 Hz ranges it spans), as fast as the nodes keep up: a steady-clock timer in the
executor (rclpy's EventsExecutor, whose cost does not grow with the number of entities) takes the
next step once everything the previous one published has been delivered. While the planner plans (in its
worker thread), simulated time passes at most as fast as wall time (``pace="realtime"``, the
``imu-ipp demo`` default: the arm keeps moving as a real one would, and a plan later than
``lead_time`` makes it wait, which the summary counts) or stops until the plan is published
(``"lockstep"``: the run is then the same on any machine; the tests and
``bench/bench_planner_latency.py`` use it). Between plans it runs as fast as the nodes keep up. The
real planning latency is measured and reported against the stretch durations and ``lead_time``.

Beside every topic the recording carries what Foxglove's 3D panel and plots need: the UR5 URDF
on ``/robot_description`` and the fixed frames on ``/tf_static`` (both latched), ``/tf`` from FK of
every recorded joint state (``ros.tf_tree``, made when the recorder closes), and ``tr(P_b)`` and the position std per estimate
(``ros.uncertainty_topics``); ``docs/foxglove_layout.json`` lays them out. While it runs, a progress
bar over simulated time shows the stretches, the last planning latency and ``tr(P_b)``
(``demo_progress``).

At the end the MCAP file is read back (``demo_figure``) for a figure (``<out>/demo.png``: bias and
position standard deviations over time, the executed 3-D path), an animation (``<out>/demo.gif``,
``demo_animation``) and a summary on stdout.

The planner runs planner.yaml's cost and connector unless ``--cost {adaptive,position}`` or
``--connector {gp,minsnap}`` say otherwise; ``--compare`` runs the paper's two configurations
(:data:`COMPARED`: adaptive trace + GP, position trace + min snap) with the same seed, each in its
own folder, and draws their traces in ``<out>/compare.png``.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .core import so3
from .core.checks import Array
from .core.config import config_path, deep_merge, read_yaml
from .core.errors import ConfigError
from .core.planning.scenario import load_scenario
from .demo_driver import Driver, run_on_executor
from .demo_figure import plot_compare, plot_demo, position_error, read_series
from .ros import topics

__all__ = ["COMPARED", "DemoResult", "planner_overrides", "run_compare", "run_demo"]

COMPARED = (("adaptive", "gp"), ("position", "minsnap"))
"""``--compare``: the paper's hardware configurations, (cost mode, connector)."""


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
        animation: The GIF (``None`` when not asked for).
        extras_s: Wall time spent on ``/tf`` from the joint states when the recording closed
            (``tf``) and on the GIF after it (``gif``) [s].
        pace: How simulated time passed while planning (:data:`~imu_ipp_ros.demo_driver.PACES`).
        lead_s: The planner's ``lead_time`` [s]: a plan with a longer latency made the arm wait
            (``realtime`` pace).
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
    animation: Path | None = None
    extras_s: dict[str, float] = dataclasses.field(default_factory=dict)
    pace: str = "lockstep"
    lead_s: float = np.nan


def _node_params(
    demo: Mapping[str, Any], node: str, base: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    section = (demo.get(node) or {}).get("ros__parameters") or {}
    return deep_merge(base or {}, section)


_PROGRESS_PERIOD_S = 0.25  # [s wall] how often the progress bar reads the nodes
_TICK_PERIOD_S = 1e-3  # [s wall] how often the driver may step (a step waits for its messages)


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


def planner_overrides(cost: str | None, connector: str | None) -> dict[str, Any]:
    """planner_node parameters that set the cost mode and the connector (``None``: planner.yaml's).

    Raises:
        ConfigError: for a cost other than adaptive/position or a connector other than gp/minsnap.
    """
    out: dict[str, Any] = {}
    if cost is not None:
        if cost not in ("adaptive", "position"):
            raise ConfigError(f"--cost must be 'adaptive' or 'position', got {cost!r}")
        out["cost"] = {"mode": cost}
    if connector is not None:
        if connector not in ("gp", "minsnap"):
            raise ConfigError(f"--connector must be 'gp' or 'minsnap', got {connector!r}")
        out["connector_kind"] = connector
    return out


def run_closed_loop(
    out: Path,
    duration: float,
    seed: int,
    demo_file: str | Path | None = None,
    *,
    verbose: bool = False,
    progress_file: TextIO | None = None,
    animate: bool = True,
    pace: str = "lockstep",
    domain_id: int | None = None,
    cost: str | None = None,
    connector: str | None = None,
) -> DemoResult:
    """Run the closed loop for ``duration`` simulated seconds and record it (module docstring).

    Args:
        verbose: One progress line per published stretch.
        progress_file: Where the progress bar goes (standard error when ``None``).
        animate: Also write ``<out>/demo.gif``.
        pace: ``realtime`` or ``lockstep`` (:data:`~imu_ipp_ros.demo_driver.PACES`).
        domain_id: The DDS domain the four nodes talk in; ``None`` = one of this process
            (:func:`own_domain_id`), never ``ROS_DOMAIN_ID``: the demo's simulated arm must not
            command, nor listen to, a real arm on the same network.
        cost: The planner's cost mode, ``adaptive`` or ``position`` (planner.yaml's when ``None``).
        connector: Its connector, ``gp`` or ``minsnap`` (planner.yaml's when ``None``).

    Raises:
        ConfigError: bad demo configuration; ImuIppError from the nodes' start-up.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise ConfigError(f"duration must be > 0 [s], got {duration!r}")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from .demo_progress import DemoProgress, loop_snapshot
    from .ros.arm_sim_node import ArmSimNode
    from .ros.estimator_node import EstimatorNode
    from .ros.mcap_recorder import McapRecorder
    from .ros.params import parameter_overrides
    from .ros.planner_node import PlannerNode
    from .ros.tf_tree import record_robot
    from .ros.uncertainty_topics import record_uncertainty

    demo = read_yaml(demo_file or config_path("demo.yaml"))
    settings = demo.get("demo") or {}
    unknown = sorted(set(settings) - {"step_hz"})
    if unknown:
        raise ConfigError(f"unknown key(s) {unknown} in demo.yaml 'demo'; valid: step_hz")
    rate = float(settings.get("step_hz", 25.0))
    if not (np.isfinite(rate) and rate > 0):
        raise ConfigError(f"demo.step_hz must be > 0 [Hz], got {rate!r}")
    planner_base = read_yaml(config_path("planner.yaml"))["planner_node"]["ros__parameters"]
    planner_base = deep_merge(planner_base, planner_overrides(cost, connector))
    scenario = load_scenario()
    out.mkdir(parents=True, exist_ok=True)
    mcap = out / "demo.mcap"
    sim_time = {"use_sim_time": True}
    context = Context()
    rclpy.init(
        context=context, args=[], domain_id=own_domain_id() if domain_id is None else domain_id
    )
    nodes: list[Any] = []
    executor: Any = None
    tic = time.perf_counter()
    # Fewer entities per wait set: the executor rebuilds it for every callback. Every endpoint is
    # the process's own, in a domain of its own, so no QoS or type mismatch can appear to warn of
    # (package_node).
    common: dict[str, Any] = {
        "context": context,
        "start_parameter_services": False,
        "default_event_callbacks": False,
    }
    try:
        arm_params = deep_merge(
            _node_params(demo, "arm_sim_node"),
            {"seed": seed, "stepping": "external", "publish_clock": True},
        )
        arm = ArmSimNode(parameter_overrides=parameter_overrides(arm_params), **common)
        est_params = deep_merge(
            _node_params(
                demo,
                "estimator_node",
                _estimator_overrides(scenario, arm.arm.fk(arm.sim.joints([arm.t])[0][0])),
            ),
            sim_time,
        )
        estimator = EstimatorNode(parameter_overrides=parameter_overrides(est_params), **common)
        plan_params = deep_merge(
            _node_params(demo, "planner_node", planner_base), {**sim_time, "seed": seed}
        )
        planner = PlannerNode(parameter_overrides=parameter_overrides(plan_params), **common)
        recorder = McapRecorder(mcap, clock=lambda: round(arm.t * 1e9), **common)
        record_robot(recorder, arm.arm)
        record_uncertainty(recorder)
        nodes = [arm, estimator, planner, recorder]
        executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        time.sleep(0.3)  # DDS discovery of this process's own topics
        run_on_executor(executor, recorder.discover)
        if planner.warming_up:  # before simulated time starts: the arm must not wait for numba
            print("warming up the planner (compiles its kernels on a machine's first run)",
                  file=progress_file or sys.stderr, flush=True)  # fmt: skip
            while planner.warming_up:
                time.sleep(0.05)
        driver = Driver(arm, estimator, planner, recorder, round(duration * rate), 1.0 / rate, pace)
        progress = DemoProgress(duration, verbose=verbose, file=progress_file)
        # The driver ticks on the executor's thread, between the nodes' callbacks: a thread that
        # polled it would take the GIL from the nodes thousands of times a second.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        ticker = run_on_executor(
            executor, lambda: arm.create_timer(_TICK_PERIOD_S, driver.tick, clock=steady)
        )
        try:
            while not driver.done.done():
                progress.update(run_on_executor(executor, loop_snapshot, arm, estimator, planner))
                time.sleep(_PROGRESS_PERIOD_S)
            progress.update(run_on_executor(executor, loop_snapshot, arm, estimator, planner))
        finally:
            progress.close()
            run_on_executor(executor, arm.destroy_timer, ticker)
        run_on_executor(executor, recorder.close)
        ur5, derive_s = arm.arm, dict(recorder.derive_s)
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
    animation, gif_s = None, np.nan
    if animate:
        from .demo_animation import write_demo_gif

        gif_s = time.perf_counter()
        animation = write_demo_gif(mcap, series, ur5, out / "demo.gif")
        gif_s = time.perf_counter() - gif_s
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
        position_error(series),
        animation,
        {"tf": derive_s.get(topics.JOINT_STATES, 0.0), "gif": gif_s},
        pace,
        float(plan_params["lead_time"]),
    )


def own_domain_id() -> int:
    """A DDS domain for this process's demo: 1-101 (the range every platform supports) from the
    process id, so concurrent demos and a robot on the default domain 0 stay apart."""
    return 1 + os.getpid() % 101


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
            f"max {lat.max():.2f} s; stretches {stretch.min():.1f}-{stretch.max():.1f} s"
        )
        if result.pace == "lockstep":
            lines.append("  (lockstep: simulated time waited for every plan)")
        else:
            late = int(np.sum(lat > result.lead_s))
            lines.append(
                f"  (realtime: the arm moved while planning; {late} of {lat.size} plans took "
                f"longer than lead_time {result.lead_s:.1f} s, and the arm waited for those)"
            )
    lines += [
        f"  recording: {result.mcap} ({sum(result.counts.values())} messages, {len(result.counts)} topics)",
        f"  figure: {result.figure}",
    ]
    if result.animation is not None:
        size = result.animation.stat().st_size / 1e6
        lines.append(f"  animation: {result.animation} ({size:.1f} MB)")
    if result.extras_s:
        extra = result.extras_s
        lines.append(
            f"  extra wall time after the loop: /tf from FK {extra.get('tf', np.nan):.2f} s, "
            f"GIF {extra.get('gif', np.nan):.1f} s"
        )
    return "\n".join(lines)


def run_compare(
    out: Path, duration: float, seed: int, *, verbose: bool = False, pace: str = "lockstep"
) -> tuple[dict[str, DemoResult], Path]:
    """``--compare``: each configuration of :data:`COMPARED` in ``<out>/<cost>_<connector>`` with
    the same seed (the same truth, noise and planner draws), then both traces in
    ``<out>/compare.png``. Returns the results by label and the figure."""
    results: dict[str, DemoResult] = {}
    for cost, connector in COMPARED:
        label = f"{cost}_{connector}"
        results[label] = run_closed_loop(
            out / label, duration, seed, verbose=verbose, animate=False, cost=cost,
            connector=connector, pace=pace,
        )  # fmt: skip
    figure = out / "compare.png"
    plot_compare({label: read_series(r.mcap) for label, r in results.items()}, figure)
    return results, figure


def run_demo(args: Any) -> int:
    """Entry point of ``imu-ipp demo`` (``args.out``, ``args.duration``, ``args.seed``,
    ``args.verbose``, ``args.pace``, ``args.cost``, ``args.connector``, ``args.compare``)."""
    out, duration, seed = Path(args.out), float(args.duration), int(args.seed)
    verbose, pace = bool(args.verbose), str(getattr(args, "pace", "realtime"))
    if getattr(args, "compare", False):
        if args.cost is not None or args.connector is not None:
            raise ConfigError("--compare runs both configurations; drop --cost and --connector")
        results, figure = run_compare(out, duration, seed, verbose=verbose, pace=pace)
        for label, result in results.items():
            print(f"[{label}] " + summary(result))
        print(f"comparison figure: {figure}")
        return 0
    cost, connector = getattr(args, "cost", None), getattr(args, "connector", None)
    result = run_closed_loop(
        out, duration, seed, verbose=verbose, pace=pace, cost=cost, connector=connector
    )
    print(summary(result))
    return 0
