"""``imu-ipp bench plan``: plan once on the default simulation scenario and report figures.

``--planner rrt_star --nodes N`` grows an N-node belief RRT*; ``--planner greedy --nodes N`` plans N
forecast steps greedily (N / rate_hz seconds; the paper's 12000 steps are 600 s at 20 Hz). The
scenario is ``config/scenario.yaml`` (or ``--config``) and the planner parameters
``config/planner.yaml``. An RRT* of at least :data:`PROGRESS_MIN_NODES` nodes shows a progress
bar (tqdm, on standard error, so ``--json`` output stays one line) advancing per node.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Callable
from typing import Any, TextIO

import numpy as np

from ..core.errors import ConfigError
from ..core.planning.result import PlanResult
from ..core.planning.scenario import build_edge_model, load_scenario
from ..core.planning.settings import load_planner_settings, make_planner

PROGRESS_MIN_NODES = 500
"""Trees from this size on take seconds (1.6 s idle at 500, 8.5 s at 3000): worth a bar."""


def run_plan(
    planner: str,
    nodes: int,
    seed: int,
    config: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> PlanResult:
    """Plan once on the scenario and return the result (used by the CLI and bench scripts).

    ``progress`` (RRT* only) is called with the tree's node count as it grows.

    Raises:
        ConfigError: for an unknown planner or a node count < 2.
        PlanningError: when planning fails.
    """
    if nodes < 2:
        raise ConfigError(f"--nodes must be >= 2, got {nodes}")
    scenario = load_scenario(config)
    settings = load_planner_settings()
    # --nodes is the RRT*'s node budget, or the greedy plan's length in forecast steps.
    if planner == "rrt_star":
        rrt_star = dataclasses.replace(settings.rrt_star, max_nodes=int(nodes))
        settings = dataclasses.replace(settings, planner="rrt_star", rrt_star=rrt_star)
    elif planner == "greedy":
        greedy = dataclasses.replace(settings.greedy, duration=nodes / settings.connector.rate_hz)
        settings = dataclasses.replace(settings, planner="greedy", greedy=greedy)
    else:
        raise ConfigError(f"--planner must be 'rrt_star' or 'greedy', got {planner!r}")
    plan = make_planner(
        settings, build_edge_model(scenario, settings), scenario.bounds, progress=progress
    )
    return plan(scenario.start_node(), np.random.default_rng(seed))


def summary(planner: str, result: PlanResult) -> dict[str, Any]:
    """The figures ``bench plan`` prints, as a JSON-ready dict."""
    s = result.stats
    out: dict[str, Any] = {
        "planner": planner,
        "nodes": s.nodes,
        "seconds": round(s.seconds, 4),
        "samples": s.samples,
        "edges_evaluated": s.edges_evaluated,
        "rewires": s.rewires,
        "rewires_rejected": s.rewires_rejected,
        "repropagated_edges": s.repropagated_edges,
        "filter_steps": s.filter_steps,
        "best_cost": result.cost,
        "plan_duration_s": result.trajectory.duration,
        "plan_waypoints": len(result.waypoint_positions),
        "rejections": dict(s.rejections),
    }
    if result.bias_trace is not None and result.position_trace is not None:
        out["bias_trace_start"] = float(result.bias_trace[0])
        out["bias_trace_end"] = float(result.bias_trace[-1])
        out["position_trace_end"] = float(result.position_trace[-1])
    return out


def run_plan_bench(args: argparse.Namespace) -> int:
    """Entry point of ``imu-ipp bench plan``; prints one JSON object (``--json``) or a table."""
    bar = None
    if args.planner == "rrt_star" and args.nodes >= PROGRESS_MIN_NODES:
        bar = NodeProgress(args.nodes)
    try:
        result = run_plan(args.planner, args.nodes, args.seed, args.config, bar)
    finally:
        if bar is not None:
            bar.close()
    figures = summary(args.planner, result)
    figures["seed"] = args.seed
    if args.json:
        print(json.dumps(figures))
    else:
        for key, value in figures.items():
            print(f"{key:>20}: {value}")
    return 0


class NodeProgress:
    """A tqdm bar over the tree's nodes; call it with the node count.

    Args:
        nodes: The node budget (the bar's total).
        file: Where to draw it (standard error when ``None``).
    """

    def __init__(self, nodes: int, file: TextIO | None = None) -> None:
        from tqdm import tqdm

        self._bar = tqdm(
            total=int(nodes), desc="RRT*", unit="node", file=sys.stderr if file is None else file
        )

    def __call__(self, n: int) -> None:
        self._bar.update(n - self._bar.n)

    def close(self) -> None:
        """End the bar."""
        self._bar.close()
