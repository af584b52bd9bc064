"""The ``imu-ipp`` command: ``demo``, ``bench plan`` and ``experiment``.

Each subcommand's work lives in its own module (imported lazily, so ``imu-ipp --help`` is instant and
``imu-ipp experiment`` never loads rclpy). Errors of the package's own tree end the command with a
one-line message and exit code 2; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .core.errors import ImuIppError
from .demo_driver import PACES

EXPERIMENTS = (
    "adaptive-vs-position",
    "rrt-vs-greedy",
    "gp-vs-minsnap",
    "all",
    "arm",
    "sensitivity",
    "calibrate",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="imu-ipp", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="closed-loop demo: arm sim + estimator + planner")
    demo.add_argument("--out", default="demo_out", help="output folder (default: demo_out)")
    demo.add_argument("--duration", type=float, default=60.0, help="simulated seconds (default 60)")
    demo.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    demo.add_argument(
        "--verbose", action="store_true", help="one line per published stretch above the bar"
    )
    demo.add_argument(
        "--pace",
        choices=PACES,
        default=PACES[0],
        help="while the planner plans, simulated time runs at most at wall-clock speed, as a real "
        "arm moves (realtime, default), or waits for the plan (lockstep: the same on any machine)",
    )
    demo.add_argument(
        "--cost",
        choices=("adaptive", "position"),
        default=None,
        help="planner cost: adaptive trace or position trace (default: planner.yaml's)",
    )
    demo.add_argument(
        "--connector",
        choices=("gp", "minsnap"),
        default=None,
        help="planner connector: GP or minimum snap (default: planner.yaml's)",
    )
    demo.add_argument(
        "--compare",
        action="store_true",
        help="run adaptive+gp and position+minsnap with the same seed; both traces in one figure",
    )
    demo.add_argument(
        "--estimator-only",
        action="store_true",
        help="no ROS: only the ESKF on a simulated excited trajectory (fast)",
    )

    bench = sub.add_parser("bench", help="benchmarks that print figures")
    bench_sub = bench.add_subparsers(dest="bench", required=True)
    plan = bench_sub.add_parser("plan", help="plan once on the default simulation scenario")
    plan.add_argument("--planner", choices=("rrt_star", "greedy"), default="rrt_star")
    plan.add_argument("--nodes", type=int, default=3000, help="RRT* node budget / greedy steps")
    plan.add_argument("--seed", type=int, default=0)
    plan.add_argument(
        "--config", default=None, help="scenario YAML (default: config/scenario.yaml)"
    )
    plan.add_argument("--json", action="store_true", help="print one JSON object")

    exp = sub.add_parser("experiment", help="the paper's simulation studies")
    exp.add_argument("name", choices=EXPERIMENTS)
    exp.add_argument("--runs", type=int, default=None, help="Monte Carlo runs (paper: 50)")
    exp.add_argument("--duration", type=float, default=None, help="seconds (paper: 600/390/300)")
    exp.add_argument(
        "--segments", type=int, default=None, help="arm: executed segments per run (paper: 58)"
    )
    exp.add_argument(
        "--nodes",
        type=int,
        default=None,
        help="arm: RRT* node budget (default: rrt_star.max_nodes of config/planner.yaml)",
    )
    exp.add_argument(
        "--seed",
        type=int,
        default=None,
        help="study seed (default 0; calibrate: 1, unused by the studies)",
    )
    exp.add_argument("--workers", type=int, default=2, help="local worker processes")
    exp.add_argument("--out", default="experiments_out")
    exp.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://host:port")
    exp.add_argument("--resume", action="store_true", help="finish an interrupted study in --out")
    exp.add_argument("--config", default=None, help="experiment YAML overriding the defaults")
    exp.add_argument(
        "--reach", type=float, nargs="+", default=None, help="sensitivity: beacon reaches [m]"
    )
    exp.add_argument(
        "--lambdas", type=float, nargs="+", default=None, help="sensitivity: values of λ"
    )
    exp.add_argument(
        "--candidates",
        default=None,
        help="calibrate: candidates YAML (config/experiments/calibration.yaml)",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "demo" and args.estimator_only:
            from .experiments.estimator_demo import run_estimator_demo

            return run_estimator_demo(args)
        if args.command == "demo":
            from .demo import run_demo

            return run_demo(args)
        if args.command == "bench":
            from .experiments.bench import run_plan_bench

            return run_plan_bench(args)
        from .experiments.cli import run_experiment_command

        return run_experiment_command(args)
    except ImuIppError as err:
        print(f"imu-ipp: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
