"""Benchmark the UR5 edge validator inside the demo's belief RRT* plan.

Builds the planner as planner_node does (``ros.planner_config.build_receding_planner`` with
config/planner.yaml under config/demo.yaml's ``rrt_star`` overrides, config/scenario.yaml and
config/arm.yaml), plans one stretch from ``home`` per node budget, and times every call of
``ArmEdgeValidator``: edges/s, mean time per edge, its share of the plan, and the verdicts. With
``--profile`` it also prints the top cProfile entries of the largest plan.

    .venv/bin/python bench/bench_arm_validator.py [--nodes 30 100] [--seed 0] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import io
import pstats
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from imu_ipp_ros.core.arm.config import load_arm_settings
from imu_ipp_ros.core.arm.validator import ArmEdgeValidator
from imu_ipp_ros.core.config import config_path, read_yaml
from imu_ipp_ros.core.planning.scenario import load_scenario
from imu_ipp_ros.core.planning.settings import load_planner_settings
from imu_ipp_ros.core.planning.validity import EdgeVerdict
from imu_ipp_ros.core.trajectories.trajectory import Trajectory
from imu_ipp_ros.ros.planner_config import PlannerNodeConfig, build_receding_planner, make_sensor


class Timer:
    """Wall time and count of the validator's calls (wraps ``ArmEdgeValidator.__call__``)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.calls = 0
        self.samples = 0
        self.validator: ArmEdgeValidator | None = None
        self._orig: Callable[..., EdgeVerdict] = ArmEdgeValidator.__call__

    def install(self) -> None:
        orig, timer = self._orig, self

        def timed(v: ArmEdgeValidator, traj: Trajectory, q: np.ndarray | None) -> EdgeVerdict:
            t0 = time.perf_counter()
            out = orig(v, traj, q)
            timer.validator = v
            timer.seconds += time.perf_counter() - t0
            timer.calls += 1
            timer.samples += len(traj)
            return out

        many = getattr(ArmEdgeValidator, "validate_many", None)  # absent before the batched hook

        def timed_many(
            v: ArmEdgeValidator, trajs: Sequence[Trajectory], qs: Sequence[np.ndarray | None]
        ) -> list[EdgeVerdict]:
            t0 = time.perf_counter()
            assert many is not None
            out = many(v, trajs, qs)
            timer.validator = v
            timer.seconds += time.perf_counter() - t0
            timer.calls += len(trajs)
            timer.samples += sum(len(tr) for tr in trajs)
            return out

        ArmEdgeValidator.__call__ = timed  # type: ignore[method-assign,assignment]
        if many is not None:
            ArmEdgeValidator.validate_many = timed_many  # type: ignore[method-assign,assignment]

    def reset(self) -> None:
        self.seconds, self.calls, self.samples = 0.0, 0, 0


def pipeline(nodes: int) -> tuple[Any, Any, Any]:
    """The receding planner of the demo with ``max_nodes = nodes``; (planner, arm, start)."""
    settings = load_planner_settings()
    demo = read_yaml(config_path("demo.yaml"))["planner_node"]["ros__parameters"]["rrt_star"]
    rrt = dataclasses.replace(settings.rrt_star, **{**demo, "max_nodes": nodes})
    settings = dataclasses.replace(settings, rrt_star=rrt)
    scenario = load_scenario()
    arm_settings = load_arm_settings(config_path("arm.yaml"))
    cfg = PlannerNodeConfig(estimator_profile="imu_ipp")
    sensor = make_sensor(cfg, scenario, scenario.landmarks, None)
    _, arm0 = build_receding_planner(settings, cfg, scenario, arm_settings, sensor)
    # orientation_reference: start (config/planner.yaml): orientations sampled around home's.
    R_ref = arm0.fk(arm0.home)[:3, :3]
    receding, arm = build_receding_planner(
        settings, cfg, scenario, arm_settings, sensor, R_ref, arm0
    )
    start = receding.start(0.0, arm.home, 0.0, scenario.prior.covariance())
    return receding, arm, start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, nargs="+", default=[30, 100])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--profile", action="store_true", help="cProfile the largest plan")
    args = parser.parse_args()
    timer = Timer()
    timer.install()
    rows = []
    prof_text = ""
    for n in args.nodes:
        receding, _, start = pipeline(n)
        timer.reset()
        prof = cProfile.Profile() if args.profile and n == max(args.nodes) else None
        t0 = time.perf_counter()
        if prof is not None:
            prof.enable()
        plan, _ = receding.plan(start, np.random.default_rng(args.seed))
        if prof is not None:
            prof.disable()
            buf = io.StringIO()
            pstats.Stats(prof, stream=buf).sort_stats("cumulative").print_stats(30)
            prof_text = buf.getvalue()
        wall = time.perf_counter() - t0
        verdicts = timer.validator.summary() if timer.validator is not None else {}
        rows.append((n, wall, timer.calls, timer.samples, timer.seconds, plan.cost, verdicts))
    print("belief RRT* plan from home with the UR5 edge validator (demo settings)")
    print(
        f"{'nodes':>6} {'plan [s]':>9} {'edges':>6} {'samples/edge':>13} {'validator [s]':>14} "
        f"{'share':>6} {'ms/edge':>8} {'edges/s':>8} {'plan cost':>10}  verdicts"
    )
    for n, wall, calls, samples, secs, cost, verdicts in rows:
        per = secs / max(calls, 1)
        tally = " ".join(f"{k}={v}" for k, v in verdicts.items() if v)
        print(
            f"{n:>6d} {wall:>9.2f} {calls:>6d} {samples / max(calls, 1):>13.1f} {secs:>14.2f} "
            f"{secs / wall:>6.0%} {per * 1e3:>8.2f} {1.0 / per if per else 0.0:>8.0f} "
            f"{cost:>10.4f}  {tally}"
        )
    if prof_text:
        print(prof_text)


if __name__ == "__main__":
    main()
