"""``imu-ipp demo --cost/--connector/--compare``: the planner overrides, the comparison figure and
the command line (the closed loop itself is tested in test/ros/test_demo.py)."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from imu_ipp_ros.cli import build_parser
from imu_ipp_ros.core.config import deep_merge
from imu_ipp_ros.core.errors import ConfigError
from imu_ipp_ros.core.planning.settings import (
    load_planner_settings,
    planner_settings_from_parameters,
)
from imu_ipp_ros.demo import COMPARED, planner_overrides, run_demo
from imu_ipp_ros.demo_figure import plot_compare


def test_the_overrides_set_the_planner_cost_and_connector_as_planner_node_reads_them() -> None:
    """Merged over planner.yaml, the overrides give PlannerSettings with that cost and connector;
    none leave planner.yaml's; a bad value is refused by name."""
    base = dataclasses.asdict(load_planner_settings())
    for cost, connector in COMPARED:
        merged = deep_merge(base, planner_overrides(cost, connector))
        settings = planner_settings_from_parameters(merged, "test")
        assert (settings.cost.mode, settings.connector_kind) == (cost, connector)
    assert planner_overrides(None, None) == {}
    with pytest.raises(ConfigError, match="--cost must be 'adaptive' or 'position', got 'trace'"):
        planner_overrides("trace", None)
    with pytest.raises(ConfigError, match="--connector must be 'gp' or 'minsnap', got 'spline'"):
        planner_overrides(None, "spline")


def test_the_comparison_figure_draws_every_run(tmp_path: Path) -> None:
    """Two synthetic runs give one PNG of two panels."""
    t = np.linspace(0.0, 10.0, 50)
    runs = {
        label: {
            "t_cov": t,
            "position_var": 1e-4 * np.exp(-t / k),
            "bias_trace": 3e-2 * np.exp(-t / k),
            "t_segments": np.array([1.0, 5.0]),
        }
        for k, label in ((2.0, "adaptive_gp"), (4.0, "position_minsnap"))
    }
    path = tmp_path / "compare.png"
    plot_compare(runs, path)
    with Image.open(path) as image:
        assert image.size[0] > 400 and image.size[1] > 300


def test_the_command_line_takes_the_configuration_and_refuses_compare_with_one() -> None:
    """--cost/--connector parse to their choices; --compare with --cost is refused."""
    args = build_parser().parse_args(["demo", "--cost", "position", "--connector", "minsnap"])
    assert (args.cost, args.connector, args.compare) == ("position", "minsnap", False)
    with pytest.raises(SystemExit):
        build_parser().parse_args(["demo", "--cost", "greedy"])
    bad = argparse.Namespace(
        out="unused", duration=1.0, seed=0, verbose=False, cost="adaptive", connector=None,
        compare=True,
    )  # fmt: skip
    with pytest.raises(ConfigError, match="--compare runs both configurations"):
        run_demo(bad)
