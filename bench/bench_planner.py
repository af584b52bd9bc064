"""Planner benchmark: belief RRT* scaling, where the time goes, best cost vs the near-set cap k.

Prints three tables on the default scenario (config/scenario.yaml, config/planner.yaml):

1. RRT* with full belief propagation and GP connect at 500/1000/2000/3000 nodes: seconds, edges,
   filter steps, rewires, and the greedy planner for a 600 s plan (12000 steps at 20 Hz);
2. the cProfile top entries (by own time) of the largest RRT* run;
3. best cost vs k at ``--k-nodes`` nodes: the lowest node cost, the extracted plan's information
   rate (eq. ipp: −cost / duration) and its cost, for several near-set caps.

Usage: .venv/bin/python bench/bench_planner.py [--nodes 500 1000 2000 3000] [--k 4 6 10 16]
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import io
import pstats
import time

import numpy as np

from imu_ipp_ros.core.planning.greedy import plan_greedy
from imu_ipp_ros.core.planning.rrt_star import PlanResult, plan_rrt_star
from imu_ipp_ros.core.scenario import build_edge_model, load_planner_settings, load_scenario

SCENARIO = load_scenario()
SETTINGS = load_planner_settings()


def rrt(nodes: int, seed: int = 0, **changes: object) -> PlanResult:
    config = dataclasses.replace(SETTINGS.rrt_star, max_nodes=nodes, **changes)
    model = build_edge_model(SCENARIO, SETTINGS)
    return plan_rrt_star(
        SCENARIO.start_node(), model, SCENARIO.bounds, config, np.random.default_rng(seed)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, nargs="+", default=[500, 1000, 2000, 3000])
    parser.add_argument("--k", type=int, nargs="+", default=[4, 6, 10, 16])
    parser.add_argument("--k-nodes", type=int, default=1000)
    parser.add_argument("--greedy-seconds", type=float, default=600.0)
    args = parser.parse_args()

    print("== belief RRT* (GP connect, full forecast), seed 0")
    print(
        f"{'nodes':>6} {'seconds':>8} {'edges':>7} {'steps':>9} {'steps/s':>9} "
        f"{'rewires':>8} {'rejected':>8} {'reprop':>7} {'best cost':>10}"
    )
    profile = None
    for i, n in enumerate(args.nodes):
        prof = cProfile.Profile() if i == len(args.nodes) - 1 else None
        t0 = time.perf_counter()
        if prof is not None:
            prof.enable()
        r = rrt(n)
        if prof is not None:
            prof.disable()
            profile = prof
        dt = time.perf_counter() - t0
        s = r.stats
        print(
            f"{n:>6} {dt:>8.2f} {s.edges_evaluated:>7} {s.filter_steps:>9} "
            f"{s.filter_steps / dt:>9.0f} {s.rewires:>8} {s.rewires_rejected:>8} "
            f"{s.repropagated_edges:>7} {r.cost:>10.3g}"
        )

    greedy_cfg = dataclasses.replace(SETTINGS.greedy, duration=args.greedy_seconds)
    t0 = time.perf_counter()
    g = plan_greedy(
        SCENARIO.start_node(),
        build_edge_model(SCENARIO, SETTINGS),
        SCENARIO.bounds,
        greedy_cfg,
        np.random.default_rng(0),
    )
    dt = time.perf_counter() - t0
    print(
        f"\n== greedy, K = {greedy_cfg.candidates}, {args.greedy_seconds:.0f} s plan: "
        f"{dt:.2f} s, {len(g.trajectory)} samples, {g.stats.edges_evaluated} edges, "
        f"{g.stats.filter_steps} filter steps; tr(P_b) {g.bias_trace[0]:.3g} -> "
        f"{g.bias_trace[-1]:.3g}, tr(P_r) end {g.position_trace[-1]:.3g} m^2"
    )

    if profile is not None:
        print(f"\n== cProfile of the {args.nodes[-1]}-node run (top 15 by own time)")
        out = io.StringIO()
        pstats.Stats(profile, stream=out).sort_stats("tottime").print_stats(15)
        lines = out.getvalue().splitlines()
        start = next(i for i, line in enumerate(lines) if "ncalls" in line)
        print("\n".join(lines[start : start + 16]))

    print(
        f"\n== best cost vs near-set cap k ({args.k_nodes} nodes, seed 0; "
        f"theory k = 446 log n = {446 * np.log(args.k_nodes):.0f})"
    )
    print(
        f"{'k':>4} {'seconds':>8} {'edges':>7} {'min node cost':>14} {'plan cost':>10} "
        f"{'plan s':>7} {'gain/s':>9}"
    )
    for k in args.k:
        t0 = time.perf_counter()
        r = rrt(args.k_nodes, k=k)
        dt = time.perf_counter() - t0
        T = r.trajectory.duration
        print(
            f"{k:>4} {dt:>8.2f} {r.stats.edges_evaluated:>7} {r.tree.cost.min():>14.5g} "
            f"{r.cost:>10.5g} {T:>7.2f} {-r.cost / T:>9.3g}"
        )


if __name__ == "__main__":
    main()
