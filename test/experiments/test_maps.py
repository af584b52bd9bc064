"""The sensitivity map and the baseline-only calibration, on tiny budgets; the new summary keys."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from imu_ipp_ros.core.errors import ConfigError, ExperimentError
from imu_ipp_ros.experiments.calibration import (
    BASELINES,
    baseline_targets,
    load_candidates,
    run_calibration,
)
from imu_ipp_ros.experiments.cli import run_experiment_command
from imu_ipp_ros.experiments.config import ExperimentConfig
from imu_ipp_ros.experiments.executors import SerialExecutor
from imu_ipp_ros.experiments.grid import GridCell, run_grid
from imu_ipp_ros.experiments.metrics import paired_wilcoxon
from imu_ipp_ros.experiments.runner import RUNS_FILE
from imu_ipp_ros.experiments.sensitivity import STUDY

SmallConfig = Callable[..., ExperimentConfig]

DURATION = 8.0  # the shortened prior (5 s) plus 3 s of planning


def _args(out: Path, name: str, small_yaml: Path, **changes: Any) -> argparse.Namespace:
    base = dict(
        name=name,
        runs=2,
        duration=DURATION,
        seed=None,
        workers=1,
        out=str(out),
        scheduler=None,
        resume=False,
        config=str(small_yaml),
        reach=[2.0, 4.0],
        lambdas=[0.02, 0.08],
        candidates=None,
    )
    base.update(changes)
    return argparse.Namespace(**base)


def test_sensitivity_on_a_2x2_grid_writes_the_map_and_each_cells_paired_ratio(
    small_yaml: Path, tmp_path: Path
) -> None:
    """Four cells of two paired runs: the ratio and p of each cell follow from its own summary,
    the reach and λ reach the cell's configuration, and the heatmap, table and JSON are written."""
    out = tmp_path / "map"
    assert run_experiment_command(_args(out, "sensitivity", small_yaml), progress=False) == 0
    result = json.loads((out / "sensitivity.json").read_text())
    assert (out / "fig_sensitivity.png").stat().st_size > 5_000
    assert "| reach [m] | λ | ratio |" in (out / "sensitivity.md").read_text()
    assert [(c["reach_m"], c["threshold"]) for c in result["cells"]] == [
        (2.0, 0.02),
        (2.0, 0.08),
        (4.0, 0.02),
        (4.0, 0.08),
    ]
    for cell in result["cells"]:
        folder = out / f"reach_{cell['reach_m']:g}m_lambda_{cell['threshold']:g}"
        summary = json.loads((folder / "summary.json").read_text())
        manifest = json.loads((folder / "study.json").read_text())["config"]
        assert manifest["sensors"]["max_range_m"] == cell["reach_m"]
        assert manifest["cost"]["threshold"] == cell["threshold"]
        a, b = summary["methods"]["adaptive"], summary["methods"]["position_trace"]
        assert cell["ratio"] == pytest.approx(
            a["final_position_rmse_m"] / b["final_position_rmse_m"]
        )
        test = paired_wilcoxon(
            a["per_run_final_position_error_m"], b["per_run_final_position_error_m"]
        )
        assert cell["p_value"] == test["p_value"] and cell["n"] == 2
        comparison = summary["comparisons"]["adaptive_vs_position_trace"]
        assert cell["decisions_differ_fraction"] == comparison["decisions_differ_fraction"]
        assert 0.0 <= comparison["decisions_differ_fraction"] <= 1.0
        assert comparison["decisions"] > 0
        assert 0.0 <= cell["aided_fraction"] <= 1.0
        _check_diagnostics(folder)
    # A resume of the finished map runs nothing and gives the same cells.
    again = _args(out, "sensitivity", small_yaml, resume=True)
    assert run_experiment_command(again, progress=False) == 0
    assert json.loads((out / "sensitivity.json").read_text())["cells"] == result["cells"]
    with pytest.raises(ExperimentError, match=r"--reach must list numbers > 0"):
        run_experiment_command(_args(tmp_path / "bad", "sensitivity", small_yaml, reach=[0.0]))


def _check_diagnostics(folder: Path) -> None:
    """The summary keys the issue adds, consistent with the records they come from."""
    summary = json.loads((folder / "summary.json").read_text())
    records = [json.loads(line) for line in (folder / RUNS_FILE).read_text().splitlines()]
    for name, entry in summary["methods"].items():
        mine = sorted((r for r in records if r["method"] == name), key=lambda r: r["run"])
        assert entry["per_run_lambda_crossing_s"] == [r["lambda_crossing_s"] for r in mine]
        t = np.asarray(mine[0]["t"])
        planned = t >= summary["plan_start_s"] - 1e-9
        nees = np.array([r["position_nees"] for r in mine])[:, planned]
        assert entry["mean_position_nees"] == pytest.approx(nees.mean(axis=0).mean())
        assert {"mean_bias_nees", "diverged_runs", "position_nees_band", "aided_fraction"} <= set(
            entry
        )
        assert entry["diverged_runs"] == len(entry["diverged_run_indices"])
        assert all(r["decisions"]["count"] > 0 for r in mine)


def _tiny_candidates(path: Path) -> Path:
    path.write_text(
        "candidates:\n"
        "  - name: near\n"
        "    reason: reach 4 m\n"
        "    overrides: {sensors: {max_range_m: 4.0}}\n"
        "  - name: far\n"
        "    reason: reach 8 m, faster walk\n"
        "    overrides: {sensors: {max_range_m: 8.0}, truth: {accel_bias_rw_std: 1.0e-3}}\n"
    )
    return path


def test_calibration_runs_only_the_baselines_and_chooses_the_lowest_score(
    small_yaml: Path, tmp_path: Path
) -> None:
    """Each (candidate, study) folder holds runs of the study's baseline method only; the score
    is the mean |ln(ours/paper)| of the baseline numbers; the chosen candidate has the lowest."""
    out = tmp_path / "calibration"
    candidates = _tiny_candidates(tmp_path / "cands.yaml")
    args = _args(out, "calibrate", small_yaml, runs=1, candidates=str(candidates))
    assert run_experiment_command(args, progress=False) == 0
    record = json.loads((out / "calibration.json").read_text())
    assert record["seed"] == 1
    targets = baseline_targets()
    assert {n.method for n in targets} == set(BASELINES.values())
    for candidate in record["candidates"]:
        for study, method in BASELINES.items():
            runs = (out / candidate["name"] / study / RUNS_FILE).read_text().splitlines()
            assert {json.loads(line)["method"] for line in runs} == {method}
            summary = json.loads((out / candidate["name"] / study / "summary.json").read_text())
            for number in targets:
                if number.method == method:
                    key = f"{number.method}.{number.metric}"
                    assert candidate["figures"][key] == summary["methods"][method][number.metric]
        expected = np.mean(
            [
                abs(math.log(candidate["figures"][f"{n.method}.{n.metric}"] / n.value))
                for n in targets
            ]
        )
        assert candidate["score"] == pytest.approx(expected)
    scores = {c["name"]: c["score"] for c in record["candidates"]}
    assert record["chosen"] == min(scores, key=scores.__getitem__)
    assert "(chosen)" in (out / "calibration.md").read_text()


def test_calibration_refuses_the_studies_seed_and_bad_candidates(tmp_path: Path) -> None:
    candidates = load_candidates(_tiny_candidates(tmp_path / "c.yaml"))
    with pytest.raises(ExperimentError, match=r"--seed 0 is the studies' default seed"):
        run_calibration(candidates, seed=0, runs=1, out_dir=tmp_path, executor=SerialExecutor())
    bad = tmp_path / "bad.yaml"
    bad.write_text("candidates:\n  - name: x\n    reason: y\n    overides: {}\n")
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['overides'\]"):
        load_candidates(bad)
    typo = tmp_path / "typo.yaml"
    typo.write_text("candidates:\n  - name: x\n    reason: y\n    overrides: {sensor: {a: 1}}\n")
    with pytest.raises(ConfigError, match=r"unknown key 'sensor'"):
        run_calibration(
            load_candidates(typo),
            seed=1,
            runs=1,
            out_dir=tmp_path / "t",
            executor=SerialExecutor(),
        )
    # The shipped candidates load.
    assert len(load_candidates()) >= 5


def test_a_grid_checks_every_cells_folder_before_its_first_run(
    small_config: SmallConfig, tmp_path: Path
) -> None:
    """A later cell whose folder holds runs stops the grid before the first cell runs; with
    ``resume`` a finished cell is kept and a cell without a study starts fresh."""
    config = small_config("adaptive-vs-position", runs=1, duration_s=DURATION)
    first, second = tmp_path / "a", tmp_path / "b"
    second.mkdir()
    (second / RUNS_FILE).write_text('{"run": 0}\n')
    cells = [GridCell(STUDY, config, first), GridCell(STUDY, config, second)]
    with pytest.raises(ExperimentError, match=r"already holds runs; pass --resume"):
        run_grid(cells, seed=0, executor=SerialExecutor(), progress=False)
    assert not first.exists()
    (second / RUNS_FILE).unlink()
    [done] = run_grid(cells[:1], seed=0, executor=SerialExecutor(), progress=False)
    assert done.executed == 2
    kept, fresh = run_grid(cells, seed=0, executor=SerialExecutor(), resume=True, progress=False)
    assert kept.executed == 0 and kept.summary == done.summary
    assert fresh.executed == 2 and fresh.summary["methods"] == done.summary["methods"]
