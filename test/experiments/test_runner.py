"""The Monte Carlo harness: schema, determinism, the Dask path, resume, and clear errors."""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import contextlib
import dataclasses
import json
import math
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from imu_ipp_ros.core.errors import ExperimentError
from imu_ipp_ros.experiments.cli import run_experiment_command
from imu_ipp_ros.experiments.config import ExperimentConfig
from imu_ipp_ros.experiments.executors import SerialExecutor, connect_scheduler, local_executor
from imu_ipp_ros.experiments.metrics import method_series, method_summary, paired_wilcoxon
from imu_ipp_ros.experiments.runner import (
    RunTask,
    StudyResult,
    _completed,
    build_summary,
    execute_task,
    run_study,
)
from imu_ipp_ros.experiments.studies import STUDIES
from imu_ipp_ros.experiments.study_files import RUNS_FILE, SUMMARY_FILE
from imu_ipp_ros.experiments.table import study_table

DIAGNOSTIC_KEYS = {
    "lambda_crossing_s",
    "per_run_lambda_crossing_s",
    "mean_position_nees",
    "mean_bias_nees",
    "diverged_runs",
    "aided_fraction",
}

SmallConfig = Callable[..., ExperimentConfig]
STUDY = "gp-vs-minsnap"
RUNS, DURATION = 4, 12.0

METHOD_KEYS = {
    "final_position_rmse_m",
    "mean_position_rmse_m",
    "final_accel_bias_rmse",
    "mean_accel_bias_rmse",
    "final_gyro_bias_rmse",
    "mean_gyro_bias_rmse",
    "per_run_final_position_error_m",
    "per_run_final_accel_bias_error",
}


def _run(config: ExperimentConfig, out: Path, seed: int = 0, **kw: Any) -> StudyResult:
    return run_study(
        STUDY,
        config,
        seed=seed,
        out_dir=out,
        executor=kw.pop("executor", SerialExecutor()),
        progress=False,
        **kw,
    )


@contextlib.contextmanager
def _dask_executor() -> Iterator[Any]:
    """The executor of an in-process Dask LocalCluster, reached through its scheduler address."""
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
        ) as cluster,
        connect_scheduler(cluster.scheduler_address) as executor,
    ):
        yield executor


@pytest.fixture(scope="module")
def reference(small_config: SmallConfig, tmp_path_factory: pytest.TempPathFactory) -> StudyResult:
    """One small study (4 runs x 12 s of GP and min snap), run in this process."""
    return _run(small_config(STUDY, RUNS, DURATION), tmp_path_factory.mktemp("ref"))


def test_summary_has_the_documented_schema(reference: StudyResult) -> None:
    """summary.json holds the top-level keys and, per method, every metric and per-run list."""
    summary = json.loads((reference.out_dir / SUMMARY_FILE).read_text())
    assert summary == reference.summary
    assert {"experiment", "runs", "duration_s", "seed", "methods"} <= set(summary)
    assert (summary["experiment"], summary["runs"], summary["duration_s"]) == (
        STUDY,
        RUNS,
        DURATION,
    )
    assert summary["partial"] is False
    assert set(summary["methods"]) == {"gp", "minsnap", "gp_block"}
    assert set(summary["comparisons"]) == {"gp_vs_minsnap", "gp_block_vs_minsnap"}
    # Same waypoints, no cost compared: no decision diagnostic, so no verdict on informativeness.
    assert summary["comparisons"]["gp_vs_minsnap"]["decisions_differ_fraction"] is None
    assert summary["map_landmarks"] == 4
    for entry in summary["methods"].values():
        assert set(entry) >= METHOD_KEYS
        assert len(entry["per_run_final_position_error_m"]) == RUNS
        assert len(entry["per_run_final_accel_bias_error"]) == RUNS
        assert all(
            math.isfinite(entry[k]) and entry[k] >= 0 for k in METHOD_KEYS if "per_run" not in k
        )
        assert set(entry) >= DIAGNOSTIC_KEYS
        assert len(entry["per_run_lambda_crossing_s"]) == RUNS


def test_rmse_is_the_root_mean_square_over_runs(reference: StudyResult) -> None:
    """final RMSE = sqrt(mean over runs of the squared final errors), from the raw records."""
    gp = [r for r in reference.records if r["method"] == "gp"]
    final = np.array([r["position_error_m"][-1] for r in gp])
    entry = reference.summary["methods"]["gp"]
    assert entry["final_position_rmse_m"] == pytest.approx(np.sqrt(np.mean(final**2)), rel=1e-12)
    t = np.asarray(gp[0]["t"])
    planned = t >= gp[0]["plan_start_s"] - 1e-9
    err = np.array([r["accel_bias_error"] for r in gp])
    rmse_t = np.sqrt(np.mean(err**2, axis=0))
    assert entry["mean_accel_bias_rmse"] == pytest.approx(rmse_t[planned].mean(), rel=1e-12)


def test_same_seed_gives_the_same_summary(
    small_config: SmallConfig, reference: StudyResult, tmp_path: Path
) -> None:
    """Rerunning with the same seed reproduces the summary exactly; another seed changes it."""
    cfg = small_config(STUDY, 2, DURATION)
    again = _run(cfg, tmp_path / "again")
    assert again.summary == build_summary(
        STUDY, cfg, 0, [r for r in reference.records if r["run"] < 2]
    )
    other = _run(small_config(STUDY, 1, DURATION), tmp_path / "other", seed=1)
    assert (
        other.summary["methods"]["gp"]["per_run_final_position_error_m"][0]
        != reference.summary["methods"]["gp"]["per_run_final_position_error_m"][0]
    )


def test_dask_local_cluster_gives_the_same_summary(
    small_config: SmallConfig, reference: StudyResult, tmp_path: Path
) -> None:
    """Runs shipped to a Dask LocalCluster through its executor give the local summary."""
    with _dask_executor() as executor:
        result = _run(small_config(STUDY, RUNS, DURATION), tmp_path / "dask", executor=executor)
    assert result.summary == reference.summary


def test_process_pool_gives_the_same_summary(
    small_config: SmallConfig, reference: StudyResult, tmp_path: Path
) -> None:
    """Two local worker processes give the same summary as in-process execution."""
    cfg = small_config(STUDY, 1, DURATION)
    with local_executor(2) as executor:
        result = _run(cfg, tmp_path / "pool", executor=executor)
    serial = build_summary(STUDY, cfg, 0, [r for r in reference.records if r["run"] < 1])
    assert result.summary == serial


def test_resume_finishes_an_interrupted_study(
    small_config: SmallConfig, reference: StudyResult, tmp_path: Path
) -> None:
    """A study killed mid-write (partial runs.jsonl) resumes to the uninterrupted summary."""
    cfg = small_config(STUDY, RUNS, DURATION)
    out = tmp_path / "killed"
    out.mkdir()
    for name in ("study.json",):
        (out / name).write_text((reference.out_dir / name).read_text())
    lines = (reference.out_dir / RUNS_FILE).read_text().splitlines()
    # Three whole records and half of the fourth, as a kill during a write leaves them.
    (out / RUNS_FILE).write_text("\n".join(lines[:3]) + "\n" + lines[3][: len(lines[3]) // 2])
    partial = build_summary(STUDY, cfg, 0, [json.loads(x) for x in lines[:3]])
    assert partial["partial"] is True
    result = _run(cfg, out, resume=True)
    assert result.executed == len(lines) - 3
    assert result.summary == reference.summary
    assert len((out / RUNS_FILE).read_text().splitlines()) == len(lines)


def test_interrupted_study_writes_a_partial_summary(
    small_config: SmallConfig, tmp_path: Path
) -> None:
    """When a run fails mid-study, the finished runs are kept and the summary says partial."""
    cfg = small_config(STUDY, 2, DURATION)
    calls = []

    def flaky(task: Any) -> dict[str, Any]:
        from imu_ipp_ros.experiments.runner import execute_task

        calls.append(task)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return execute_task(task)

    with pytest.raises(KeyboardInterrupt):
        _run(cfg, tmp_path / "cut", task_fn=flaky)
    summary = json.loads((tmp_path / "cut" / SUMMARY_FILE).read_text())
    assert summary["partial"] is True
    assert sum(summary["completed_runs"].values()) == 2
    assert len((tmp_path / "cut" / RUNS_FILE).read_text().splitlines()) == 2


def test_existing_runs_are_not_overwritten_without_resume(
    reference: StudyResult, small_config: SmallConfig
) -> None:
    """Starting a fresh study in a folder that holds runs is an error pointing to --resume."""
    with pytest.raises(ExperimentError, match=r"already holds runs; pass --resume"):
        _run(small_config(STUDY, RUNS, DURATION), reference.out_dir)


def test_resume_with_other_arguments_is_rejected(
    reference: StudyResult, small_config: SmallConfig
) -> None:
    """Resuming with another seed is an error naming what differs."""
    with pytest.raises(ExperimentError, match=r"--resume: the study in .* has a different seed"):
        _run(small_config(STUDY, RUNS, DURATION), reference.out_dir, seed=3, resume=True)


def _args(out: Path, **changes: Any) -> argparse.Namespace:
    base = dict(
        name=STUDY,
        runs=2,
        duration=DURATION,
        seed=0,
        workers=1,
        out=str(out),
        scheduler=None,
        resume=False,
        config=None,
    )
    base.update(changes)
    return argparse.Namespace(**base)


def test_cli_writes_summary_figures_and_table(small_yaml: Path, tmp_path: Path) -> None:
    """The command leaves summary.json, one PNG per figure and a table with the paper's numbers."""
    out = tmp_path / "cli"
    assert run_experiment_command(_args(out, config=str(small_yaml)), progress=False) == 0
    for name in (
        "summary.json",
        "runs.jsonl",
        "table.md",
        "timing.json",
        "fig_acceleration_profiles.png",
        "fig_bias_error.png",
        "fig_localization_error.png",
    ):
        assert (out / name).is_file(), name
    table = (out / "table.md").read_text()
    assert "5.391" in table and "0.0468" in table and "Wilcoxon" in table


def test_the_uninformative_legend_appears_only_with_a_marked_comparison(
    reference: StudyResult,
) -> None:
    """GP vs min snap compares no cost (no verdict): neither mark nor legend; a comparison whose
    costs chose alike gets both (the legend once, the mark on each of its tests)."""
    study = STUDIES[STUDY]
    assert "UNINFORMATIVE" not in study_table(study, reference.summary)
    marked = json.loads(json.dumps(reference.summary))
    marked["comparisons"]["gp_vs_minsnap"] |= {
        "decisions": 10,
        "decisions_differ_fraction": 0.1,
        "informative": False,
    }
    table = study_table(study, marked)
    assert table.count("UNINFORMATIVE: the compared costs") == 1
    assert "| gp vs minsnap (UNINFORMATIVE) |" in table


def test_unreachable_scheduler_fails_before_any_run(small_yaml: Path, tmp_path: Path) -> None:
    """A scheduler address nobody listens on is a clear error, and no run is written."""
    out = tmp_path / "nodask"
    args = _args(out, config=str(small_yaml), scheduler="tcp://127.0.0.1:1")
    with pytest.raises(
        ExperimentError, match=r"cannot reach the Dask scheduler at --scheduler 'tcp://127.0.0.1:1'"
    ):
        run_experiment_command(args, progress=False)
    assert not (out / RUNS_FILE).exists()


def test_scheduler_address_without_scheme_is_rejected(small_yaml: Path, tmp_path: Path) -> None:
    """An address without ``tcp://`` is rejected with the expected form."""
    with pytest.raises(
        ExperimentError, match=r"--scheduler must be a Dask scheduler address like tcp://"
    ):
        run_experiment_command(
            _args(tmp_path, config=str(small_yaml), scheduler="localhost:8786"), progress=False
        )


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"runs": 0}, r"study.runs = 0 is out of range: allowed \[1, inf\) \(.*--runs"),
        ({"duration": 3.0}, r"must exceed the prior exploration trajectory"),
        ({"name": "gp-vs-spline"}, r"unknown experiment 'gp-vs-spline'"),
        ({"seed": -1}, r"--seed must be >= 0, got -1"),
        ({"workers": 0}, r"--workers must be >= 1, got 0"),
    ],
)
def test_bad_arguments_fail_before_any_run(
    small_yaml: Path, tmp_path: Path, changes: dict[str, Any], message: str
) -> None:
    """Each bad argument is named in the error and no output folder is created."""
    out = tmp_path / "bad"
    with pytest.raises((ExperimentError, ValueError), match=message):
        run_experiment_command(_args(out, config=str(small_yaml), **changes), progress=False)
    assert not out.exists()


def test_main_reports_bad_input_in_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """``imu-ipp experiment`` prints the error and exits with code 2 on bad input."""
    from imu_ipp_ros.cli import main

    code = main(["experiment", STUDY, "--runs", "0", "--out", str(tmp_path / "x")])
    assert code == 2
    assert (
        "study.runs = 0 is out of range: allowed [1, inf) (Monte Carlo runs per method (--runs"
        in (capsys.readouterr().err)
    )


def test_wilcoxon_detects_a_consistent_paired_shift() -> None:
    """A shift present in every pair gives a small p; identical samples give no statistic."""
    rng = np.random.default_rng(0)
    x = rng.normal(size=20)
    shifted = paired_wilcoxon(x, x + 1.0 + 0.01 * rng.normal(size=20))
    assert shifted["p_value"] < 1e-4 and shifted["median_difference"] == pytest.approx(
        -1.0, abs=0.05
    )
    same = paired_wilcoxon(x, x)
    assert same["statistic"] is None and same["p_value"] is None


def test_summary_of_mismatched_time_grids_is_rejected(reference: StudyResult) -> None:
    """Records on different time grids cannot be stacked: the error names the run."""
    recs = [dict(r) for r in reference.records if r["method"] == "gp"]
    recs[1]["t"] = recs[1]["t"][:-1]
    with pytest.raises(ExperimentError, match=r"run 1 of method 'gp' has a different time grid"):
        method_summary(method_series(recs))


def test_the_shared_rrt_star_path_is_grown_once_and_flown_by_every_rrt_run(
    small_config: SmallConfig, tmp_path: Path
) -> None:
    """run_study grows the shared path as one task and hands the same path to every RRT* run
    (greedy runs get none); two worker processes and a Dask cluster give the in-process summary."""
    cfg = small_config("rrt-vs-greedy", runs=2, duration_s=14.0)
    cfg = dataclasses.replace(
        cfg,
        study=dataclasses.replace(cfg.study, rrt_star_path="shared"),
        rrt_star=dataclasses.replace(
            cfg.rrt_star, max_nodes=25, budget=4.0, min_duration=2.0, max_step=1.0
        ),
    )
    seen: dict[str, list[Any]] = {"rrt_star": [], "greedy": []}

    def recording(task: RunTask) -> dict[str, Any]:
        seen[task.method].append(task.shared_path)
        return execute_task(task)

    def study(name: str, executor: Any, **kw: Any) -> StudyResult:
        return run_study(
            "rrt-vs-greedy",
            cfg,
            seed=1,
            out_dir=tmp_path / name,
            executor=executor,
            progress=False,
            **kw,
        )

    serial = study("serial", SerialExecutor(), task_fn=recording)
    first = seen["rrt_star"][0]
    assert first is not None and all(p is first for p in seen["rrt_star"])
    assert seen["greedy"] == [None, None]
    assert first.t_start == pytest.approx(cfg.prior.duration_s)
    with local_executor(2) as executor:
        assert study("pool", executor).summary == serial.summary
    with _dask_executor() as dask_executor:
        assert study("dask", dask_executor).summary == serial.summary


def test_a_local_pool_gets_runs_in_order_and_the_last_ones_longest_first() -> None:
    """One run per free worker in the study's order, except the last 2 x workers: those start
    longest first by their method's mean time so far (a long run started last idles the others)."""

    class Pool(cf.ThreadPoolExecutor):
        def __init__(self) -> None:
            super().__init__(max_workers=2)
            self.workers = 2
            self.started: list[tuple[str, int]] = []

        def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
            self.started.append((args[0].method, args[0].run_index))
            return super().submit(fn, *args, **kwargs)

    def work(task: RunTask) -> dict[str, Any]:
        time.sleep(0.3 if task.method == "slow" else 0.0)
        return {"method": task.method, "run": task.run_index}

    tasks = [RunTask("x", m, run, 0, {}) for run in range(5) for m in ("fast", "slow")]
    with Pool() as pool:
        done = [(t.method, t.run_index) for t, f in _completed(pool, work, tasks) if f.result()]
    assert sorted(done) == sorted((t.method, t.run_index) for t in tasks)
    in_order = [(t.method, t.run_index) for t in tasks]
    assert pool.started[:6] == in_order[:6]
    assert pool.started[6:] == [("slow", 3), ("slow", 4), ("fast", 3), ("fast", 4)]
