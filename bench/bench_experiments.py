"""Per-run cost of the Monte Carlo studies: wall and CPU seconds per simulated second, per method.

Runs one short run of every method (``--duration`` seconds, default 60) in this process and prints a
table, plus the extrapolation to each full default study (50 runs x 2 methods, 2 workers).
Usage: ``.venv/bin/python bench/bench_experiments.py [--duration 60] [--rrt-nodes 150]``.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from imu_ipp_ros.experiments.config import load_study_config
from imu_ipp_ros.experiments.simulate import simulate_run

STUDIES = {
    "adaptive-vs-position": (600.0, ("adaptive", "position_trace")),
    "rrt-vs-greedy": (390.0, ("rrt_star", "greedy")),
    "gp-vs-minsnap": (300.0, ("gp", "minsnap")),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run")
    parser.add_argument("--rrt-nodes", type=int, default=150, help="RRT* node budget here")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        override = Path(tmp) / "bench.yaml"
        override.write_text(f"rrt_star:\n  max_nodes: {args.rrt_nodes}\n")
        print(f"one run of {args.duration:g} s per method (RRT* {args.rrt_nodes} nodes)")
        print(
            f"{'study':>22} {'method':>15} {'wall s':>8} {'cpu s':>8} {'cpu s / sim s':>14} "
            f"{'full study, 2 workers [min]':>28}"
        )
        for study, (full_s, methods) in STUDIES.items():
            cfg = load_study_config(study, override_file=override, runs=1, duration_s=args.duration)
            per_sim_s = []
            rows = []
            for method in methods:
                rec = simulate_run(cfg, method, 0, 0)
                rate = rec["cpu_s"] / args.duration
                per_sim_s.append(rate)
                rows.append((method, rec["wall_s"], rec["cpu_s"], rate))
            full_min = sum(per_sim_s) * full_s * 50 / 2 / 60
            for i, (method, wall, cpu, rate) in enumerate(rows):
                extra = f"{full_min:28.1f}" if i == 0 else ""
                print(f"{study:>22} {method:>15} {wall:8.2f} {cpu:8.2f} {rate:14.4f} {extra}")


if __name__ == "__main__":
    main()
