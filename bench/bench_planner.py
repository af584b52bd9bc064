"""Planner benchmark: belief RRT* scaling, where the time goes, best cost vs the near-set cap k.

Prints three tables on the default scenario (config/scenario.yaml, config/planner.yaml):

1. RRT* with full belief propagation and GP connect at 500/1000/2000/3000 nodes: seconds, edges,
   filter steps, rewires, and the greedy planner for a 600 s plan (12000 steps at 20 Hz);
2. the cProfile top entries (by own CPU time) of a ``--profile-nodes`` run;
3. best cost vs k at ``--k-nodes`` nodes: the lowest node cost, the extracted plan's information
   rate (eq. ipp: −cost / duration) and its cost, for several near-set caps;
4. (``--batch-only``) the plan vs ``rrt_star.batch``: per tree size and batch, the information rate
   of the extracted plan relative to the sequential RRT* (batch 1) on the same seeds, and the wall
   time: the batch is a speed setting, and this is what it costs in plan quality.

Usage: .venv/bin/python bench/bench_planner.py [--nodes 500 1000 2000 3000] [--k 4 6 10 16]
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import io
import pstats
import re
import sys
import time
from pathlib import Path

import numpy as np

from imu_ipp_ros.core.estimation.forecast_threads import resolve_threads
from imu_ipp_ros.core.planning.greedy import plan_greedy
from imu_ipp_ros.core.planning.result import PlanResult
from imu_ipp_ros.core.planning.rrt_star import plan_rrt_star
from imu_ipp_ros.core.planning.scenario import build_edge_model, load_scenario
from imu_ipp_ros.core.planning.settings import load_planner_settings

SCENARIO = load_scenario()
SETTINGS = load_planner_settings()


def rrt(nodes: int, seed: int = 0, **changes: object) -> PlanResult:
    config = dataclasses.replace(SETTINGS.rrt_star, max_nodes=nodes, **changes)
    model = build_edge_model(SCENARIO, SETTINGS)
    return plan_rrt_star(
        SCENARIO.start_node(), model, SCENARIO.bounds, config, np.random.default_rng(seed)
    )


def timed(fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, wall seconds, CPU seconds of this process."""
    w, c = time.perf_counter(), time.process_time()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - w, time.process_time() - c


REFERENCE_DIR = Path(__file__).resolve().parents[1] / "test" / "core" / "estimation"
PARTS = {
    "forecast": r"forecast\.py:\d+\(forecast\)",
    "connect": r"belief\.py:\d+\(_connect\)",
    "validation": r"belief\.py:\d+\(_validate\)",
    "near sets": r"near\.py:\d+\(candidates\)",
}


def plain_predicts_per_second(repeats: int = 5, n: int = 4000) -> float:
    """Rate of the plain numpy ``F @ P @ F.T + Q`` (dense 21×21) on this machine now: the unit."""
    rng = np.random.default_rng(0)
    F = np.eye(21) + 1e-3 * rng.standard_normal((21, 21))
    Q = np.diag(np.full(21, 1e-6))
    best = np.inf
    for _ in range(repeats):
        P = np.eye(21)
        t = time.perf_counter()
        for _ in range(n):
            P = F @ P @ F.T + Q
        best = min(best, time.perf_counter() - t)
    return n / best


def where_the_time_goes(nodes: int) -> None:
    """One table: a ``nodes``-node tree with the numpy forecast this kernel replaced (kept in the
    tests as the reference) and with the compiled one, on planner.yaml's forecast_threads (what the
    online planner uses), on every core, and with 8 samples per batch (planner.yaml: 32); wall
    seconds (also in plain numpy predicts measured around each run) and the cProfile split of a
    second, profiled run."""
    sys.path.insert(0, str(REFERENCE_DIR))
    from numpy_forecast import NumpyForecaster

    online = resolve_threads(SETTINGS.forecast_threads)
    every = resolve_threads(0)
    # (forecaster class or None for the compiled one, the forecast_threads setting, the batch)
    batch = SETTINGS.rrt_star.batch
    variants = {
        "numpy forecast (before)": (NumpyForecaster, SETTINGS.forecast_threads, batch),
        f"compiled, {online} thread (yaml)": (None, SETTINGS.forecast_threads, batch),
        f"compiled, every core ({every})": (None, 0, batch),
        f"compiled, {online} thr, batch 8": (None, SETTINGS.forecast_threads, 8),
    }
    print(f"\n== where a {nodes}-node tree's time goes (default scenario, full re-propagation)")
    head = f"{'variant':<27}{'wall s':>8}{'predicts':>10}{'best cost':>11}"
    print(head + "".join(f"{k:>11}" for k in [*PARTS, "rest"]) + "   (shares of profiled CPU)")
    for name, (cls, threads, size) in variants.items():
        model = build_edge_model(SCENARIO, dataclasses.replace(SETTINGS, forecast_threads=threads))
        if cls is not None:
            model.forecaster = cls(SCENARIO.imu, SCENARIO.sensors())
        config = dataclasses.replace(SETTINGS.rrt_star, max_nodes=nodes, batch=size)
        unit = plain_predicts_per_second()

        def run(m: object = model, c: object = config) -> PlanResult:
            return plan_rrt_star(
                SCENARIO.start_node(), m, SCENARIO.bounds, c, np.random.default_rng(0)
            )

        # A first small tree: numba's compile (or cache load) is the first call's, not the tree's.
        plan_rrt_star(
            SCENARIO.start_node(),
            model,
            SCENARIO.bounds,
            dataclasses.replace(config, max_nodes=100),
            np.random.default_rng(1),
        )
        r, wall, _ = timed(run)
        unit = 0.5 * (unit + plain_predicts_per_second())
        model.filter_steps = 0
        prof = cProfile.Profile(time.process_time)
        prof.enable()
        run()
        prof.disable()
        stats = pstats.Stats(prof)
        total = sum(v[3] for k, v in stats.stats.items() if k[2] == "plan")  # type: ignore[attr-defined]
        shares = []
        for pattern in PARTS.values():
            cum = sum(
                v[3]
                for k, v in stats.stats.items()  # type: ignore[attr-defined]
                if re.search(pattern, f"{k[0]}:{k[1]}({k[2]})")
            )
            shares.append(cum / total)
        shares.append(1.0 - sum(shares))
        print(
            f"{name:<27}{wall:>8.2f}{wall * unit:>10.0f}{r.cost:>11.6g}"
            + "".join(f"{x:>11.1%}" for x in shares)
        )
    print("(predicts = wall s x plain numpy F P F^T + Q per s, measured around the run: 'today's'")
    print(" 8.5-11.6 s; target <= 3.5 s and <= 0.35x the numpy forecast's count; rest = rewiring")
    print(" bookkeeping, cost, tree and edge assembly)")


def plan_vs_batch(nodes: list[int], batches: list[int], seeds: int) -> None:
    """Table 4: information rate (−cost / duration of the extracted plan) of each batch size
    relative to batch 1 (sequential RRT*) on seeds 0..seeds-1, and the mean wall time."""
    print(f"\n== the plan vs rrt_star.batch (seeds 0-{seeds - 1}; rate = plan gain per second)")
    print(
        f"{'nodes':>6} {'batch':>6} {'wall s':>7} {'mean rate':>10} {'rate / batch 1: mean':>21} "
        f"{'min':>7} {'max':>7}   per seed"
    )
    for n in nodes:
        rates: dict[int, list[float]] = {}
        for b in [1, *(x for x in batches if x != 1)]:
            walls, rates[b] = [], []
            for seed in range(seeds):
                r, wall, _ = timed(rrt, n, seed, batch=b)
                walls.append(wall)
                rates[b].append(-r.cost / r.trajectory.duration)
            ratio = np.array(rates[b]) / np.array(rates[1])
            print(
                f"{n:>6} {b:>6} {np.mean(walls):>7.2f} {np.mean(rates[b]):>10.4g} "
                f"{ratio.mean():>21.4f} {ratio.min():>7.4f} {ratio.max():>7.4f}   "
                + " ".join(f"{x:.4f}" for x in ratio),
                flush=True,
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, nargs="+", default=[500, 1000, 2000, 3000])
    parser.add_argument("--k", type=int, nargs="+", default=[3, 6, 10, 16])
    parser.add_argument("--k-nodes", type=int, default=1000)
    parser.add_argument("--profile-nodes", type=int, default=1000)
    parser.add_argument("--greedy-seconds", type=float, default=600.0)
    parser.add_argument("--split-nodes", type=int, default=3000)
    parser.add_argument("--only-split", action="store_true", help="print only the time split")
    parser.add_argument("--batch-only", action="store_true", help="print only the batch table")
    parser.add_argument("--batch-nodes", type=int, nargs="+", default=[500, 3000])
    parser.add_argument("--batches", type=int, nargs="+", default=[8, 16, 32, 64])
    parser.add_argument("--batch-seeds", type=int, default=6)
    args = parser.parse_args()
    if args.batch_only:
        plan_vs_batch(args.batch_nodes, args.batches, args.batch_seeds)
        return
    where_the_time_goes(args.split_nodes)
    if args.only_split:
        return

    print("== belief RRT* (GP connect, full forecast), seed 0; wall and CPU seconds")
    print(
        f"{'nodes':>6} {'wall s':>7} {'cpu s':>7} {'edges':>7} {'steps':>9} {'steps/cpu s':>11} "
        f"{'rewires':>8} {'refused':>8} {'reprop':>7} {'best cost':>10}"
    )
    for n in args.nodes:
        r, wall, cpu = timed(rrt, n)
        s = r.stats
        print(
            f"{n:>6} {wall:>7.2f} {cpu:>7.2f} {s.edges_evaluated:>7} {s.filter_steps:>9} "
            f"{s.filter_steps / cpu:>11.0f} {s.rewires:>8} {s.rewires_rejected:>8} "
            f"{s.repropagated_edges:>7} {r.cost:>10.4g}"
        )

    greedy_cfg = dataclasses.replace(SETTINGS.greedy, duration=args.greedy_seconds)
    g, wall, cpu = timed(
        plan_greedy,
        SCENARIO.start_node(),
        build_edge_model(SCENARIO, SETTINGS),
        SCENARIO.bounds,
        greedy_cfg,
        np.random.default_rng(0),
    )
    print(
        f"\n== greedy, K = {greedy_cfg.candidates}, {args.greedy_seconds:.0f} s plan: "
        f"{wall:.2f} s wall, {cpu:.2f} s CPU, {len(g.trajectory)} samples, "
        f"{g.stats.edges_evaluated} edges, {g.stats.filter_steps} filter steps; "
        f"tr(P_b) {g.bias_trace[0]:.3g} -> {g.bias_trace[-1]:.3g}, "
        f"tr(P_r) end {g.position_trace[-1]:.3g} m^2"
    )

    print(f"\n== cProfile of a {args.profile_nodes}-node run (top 15 by own time)")
    prof = cProfile.Profile(time.process_time)
    prof.enable()
    rrt(args.profile_nodes)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(15)
    lines = out.getvalue().splitlines()
    first = next(i for i, line in enumerate(lines) if "ncalls" in line)
    print("\n".join(lines[first : first + 16]))
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("cumtime").print_stats(
        r"forecast.py.*\(forecast\)|connect_pairs|_apply_rewires|belief.py.*\(edges\)"
    )
    print("\n".join(line for line in out.getvalue().splitlines() if "/" in line))

    print(
        f"\n== best cost vs near-set cap k ({args.k_nodes} nodes, seed 0; "
        f"theory k = 446 log n = {446 * np.log(args.k_nodes):.0f})"
    )
    print(
        f"{'k':>4} {'cpu s':>7} {'edges':>7} {'min node cost':>14} {'plan cost':>10} "
        f"{'plan s':>7} {'gain/s':>9} {'tr(P_r) end':>12}"
    )
    for k in args.k:
        r, _, cpu = timed(rrt, args.k_nodes, k=k)
        T = r.trajectory.duration
        print(
            f"{k:>4} {cpu:>7.2f} {r.stats.edges_evaluated:>7} {r.tree.cost.min():>14.6g} "
            f"{r.cost:>10.6g} {T:>7.2f} {-r.cost / T:>9.4g} {r.position_trace[-1]:>12.4g}"
        )


if __name__ == "__main__":
    main()
