"""Planner latency: from the estimate a stretch is planned from to its published trajectory.

Runs the closed loop of ``imu-ipp demo`` (arm sim + estimator + planner_node in one process) for
``--duration`` simulated seconds per planner setting and reports, per published stretch, the wall
time from the moment planner_node received the estimate it planned from to the moment the stitched,
checked trajectory was published (``PlannerNode.latencies``), next to the duration of the stretch
it planned (the time the arm takes to execute it). Target: latency below one stretch's duration,
and below ``lead_time`` for the arm never to wait. The demo runs lock-step (simulated time waits for
the planner), so the loop itself is identical whatever the latency.

    .venv/bin/python bench/bench_planner_latency.py [--duration 30] [--nodes 12 30] [--shipped]
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np
import yaml

from imu_ipp_ros.core.config import config_path, read_yaml
from imu_ipp_ros.demo import run_closed_loop


def run(nodes: int, duration: float, out: Path, shipped: bool = False) -> dict[str, float]:
    demo = read_yaml(config_path("demo.yaml"))
    params = demo["planner_node"]["ros__parameters"]
    if shipped:  # the online settings of config/planner.yaml: its RRT* section and lead time
        planner = read_yaml(config_path("planner.yaml"))["planner_node"]["ros__parameters"]
        params["rrt_star"] = dict(planner["rrt_star"])
        params["lead_time"] = planner["lead_time"]
    params["rrt_star"]["max_nodes"] = nodes
    path = out / f"demo_{nodes}.yaml"
    path.write_text(yaml.safe_dump(demo))
    result = run_closed_loop(out / f"run_{nodes}", duration, 0, demo_file=path)
    lat, stretch = np.array(result.latency_s), np.array(result.stretch_s)
    lead = float(demo["planner_node"]["ros__parameters"]["lead_time"])
    return {
        "nodes": nodes,
        "plans": lat.size,
        "p50": float(np.median(lat)),
        "p90": float(np.quantile(lat, 0.9)),
        "max": float(lat.max()),
        "stretch_min": float(stretch.min()),
        "stretch_mean": float(stretch.mean()),
        "lead": lead,
        "ratio": float(np.max(lat / stretch)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0, help="simulated seconds per run")
    parser.add_argument("--nodes", type=int, nargs="+", default=[12, 30], help="RRT* node budgets")
    parser.add_argument(
        "--shipped",
        action="store_true",
        help="config/planner.yaml's RRT* section and lead_time instead of the demo's",
    )
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.nodes:
            rows.append(run(n, args.duration, Path(tmp), args.shipped))
    settings = "config/planner.yaml" if args.shipped else "config/demo.yaml"
    print(
        f"planner latency, estimate -> published trajectory ({args.duration:g} s closed loop "
        f"each, RRT* and lead time of {settings})"
    )
    print(
        f"{'nodes':>6} {'plans':>6} {'p50 [s]':>8} {'p90 [s]':>8} {'max [s]':>8} "
        f"{'stretch min/mean [s]':>21} {'lead [s]':>8} {'max lat/stretch':>16}"
    )
    for r in rows:
        print(
            f"{r['nodes']:>6d} {r['plans']:>6d} {r['p50']:>8.2f} {r['p90']:>8.2f} {r['max']:>8.2f} "
            f"{r['stretch_min']:>10.1f}/{r['stretch_mean']:<10.1f} {r['lead']:>8.1f} "
            f"{r['ratio']:>16.2f}"
        )


if __name__ == "__main__":
    main()
