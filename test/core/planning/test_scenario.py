"""Scenario and planner configuration loading, and the ``imu-ipp bench plan`` command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from imu_ipp_ros.cli import main
from imu_ipp_ros.core.config import config_path
from imu_ipp_ros.core.errors import ConfigError
from imu_ipp_ros.core.planning.scenario import load_scenario
from imu_ipp_ros.core.planning.settings import load_planner_settings

REPO = Path(__file__).resolve().parents[3]


def test_default_configs_load_from_the_source_tree() -> None:
    """config_path finds the repo's config/; both YAML files load into validated dataclasses."""
    assert config_path("scenario.yaml") == REPO / "config" / "scenario.yaml"
    scenario = load_scenario()
    settings = load_planner_settings()
    assert scenario.landmarks.shape == (8, 3)
    assert np.all(scenario.bounds.contains(scenario.start_position[None]))
    P = scenario.prior.covariance()
    assert P[9, 9] == pytest.approx(0.1**2) and P[12, 12] == pytest.approx(0.01**2)
    assert settings.rrt_star.max_nodes == 500 and settings.greedy.candidates == 5
    raw = yaml.safe_load((REPO / "config" / "planner.yaml").read_text())
    assert set(raw) == {"planner_node"} and "ros__parameters" in raw["planner_node"]


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "x.yaml"
    path.write_text(text)
    return path


def test_misspelt_or_bad_config_values_raise_config_errors(tmp_path: Path) -> None:
    """An unknown key names the valid ones; inverted bounds and a bad std are refused."""
    data = yaml.safe_load((REPO / "config" / "scenario.yaml").read_text())
    data["prior"]["gyro_bais"] = 0.1
    with pytest.raises(
        ConfigError,
        match=r"unknown key 'prior.gyro_bais' \(did you mean 'gyro_bias'\?\); valid keys",
    ):
        load_scenario(_write(tmp_path, yaml.safe_dump(data)))
    data = yaml.safe_load((REPO / "config" / "scenario.yaml").read_text())
    data["bounds"]["upper"][0] = 0.1
    with pytest.raises(ConfigError, match="empty or inverted on axis x"):
        load_scenario(_write(tmp_path, yaml.safe_dump(data)))
    data = yaml.safe_load((REPO / "config" / "scenario.yaml").read_text())
    data["prior"]["position"] = -1
    with pytest.raises(
        ConfigError, match=r"prior\.position = -1.0 is out of range: allowed \(0, inf\)"
    ):
        load_scenario(_write(tmp_path, yaml.safe_dump(data)))
    planner = yaml.safe_load((REPO / "config" / "planner.yaml").read_text())
    planner["planner_node"]["ros__parameters"]["rrt_star"]["nodes"] = 5
    with pytest.raises(
        ConfigError, match=r"unknown key 'rrt_star.nodes' \(did you mean 'max_nodes'\?\)"
    ):
        load_planner_settings(_write(tmp_path, yaml.safe_dump(planner)))
    with pytest.raises(ConfigError, match="must hold planner_node: ros__parameters"):
        load_planner_settings(_write(tmp_path, "planner: {}\n"))


@pytest.mark.parametrize(("planner", "nodes"), [("rrt_star", 6), ("greedy", 40)])
def test_bench_plan_prints_one_json_object_with_the_figures(capsys, planner, nodes) -> None:
    """`imu-ipp bench plan --json` prints the planner, counters, time and best cost."""
    assert main(["bench", "plan", "--planner", planner, "--nodes", str(nodes), "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    for key in ("planner", "nodes", "seconds", "edges_evaluated", "rewires", "filter_steps"):
        assert key in figures
    assert figures["planner"] == planner
    assert np.isfinite(figures["best_cost"]) and figures["filter_steps"] > 0
    if planner == "rrt_star":
        assert figures["nodes"] == nodes
    else:
        assert figures["plan_duration_s"] >= nodes / 20.0


def test_bench_plan_reports_a_bad_node_count_as_an_error(capsys) -> None:
    """--nodes 1 ends the command with exit code 2 and a one-line message."""
    assert main(["bench", "plan", "--nodes", "1"]) == 2
    assert "--nodes must be >= 2, got 1" in capsys.readouterr().err
