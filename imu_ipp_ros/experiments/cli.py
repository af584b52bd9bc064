"""``imu-ipp experiment {adaptive-vs-position,rrt-vs-greedy,gp-vs-minsnap,all,arm,sensitivity,calibrate}``.

Everything that can be wrong is checked before the first run: the configs (unknown keys, runs < 1, a
duration not longer than the prior exploration, unknown methods), the output folders (no silent
overwrite; a resume must match), the seed and worker count, and the Dask scheduler's reachability.
Then each study runs (:func:`.runner.run_study`) and leaves in its folder ``runs.jsonl``,
``summary.json``, ``study.json``, ``timing.json``, its figures and ``table.md``; ``all`` puts each
study in a subfolder and writes a combined ``table.md`` (``all`` is the three free-flying
studies; the arm study, ``arm``, runs on its own with ``--segments`` and ``--nodes``).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Executor
from pathlib import Path

from ..core.errors import ExperimentError
from .arm_config import ARM_STUDY, AnyStudyConfig, load_arm_study_config
from .calibration import (
    CALIBRATION_RUNS,
    CALIBRATION_SEED,
    STUDIES_SEED,
    calibration_table,
    load_candidates,
    run_calibration,
)
from .config import STUDY_FILES, load_study_config
from .executors import connect_scheduler, local_executor
from .metrics import method_series
from .plots import write_figures
from .runner import StudyResult, run_study
from .sensitivity import (
    DEFAULT_REACHES_M,
    DEFAULT_THRESHOLDS,
    SENSITIVITY_RUNS,
    SensitivityGrid,
    run_sensitivity,
    sensitivity_table,
)
from .studies import STUDIES
from .study_files import check_out_dir
from .table import study_table

__all__ = ["run_experiment_command", "write_study_outputs"]


def write_study_outputs(result: StudyResult) -> list[Path]:
    """Write the figures and ``table.md`` of a finished (or partial) study; return the paths."""
    study = STUDIES[result.summary["experiment"]]
    series = {}
    for method in result.summary["methods"]:
        series[method] = method_series([r for r in result.records if r["method"] == method])
    paths = write_figures(result.out_dir, study.figures, series, result.records, study.title)
    table = result.out_dir / "table.md"
    table.write_text(study_table(study, result.summary, result.records))
    return [*paths, table]


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """Treat SIGTERM like Ctrl-C (partial summary written, ``--resume`` finishes) while running."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def _executor(args: argparse.Namespace) -> Iterator[Executor]:
    if args.scheduler:
        with connect_scheduler(args.scheduler) as executor:
            yield executor
    else:
        with local_executor(args.workers) as executor:
            yield executor


def run_experiment_command(args: argparse.Namespace, *, progress: bool = True) -> int:
    """Run the study (or all three) described by the parsed ``imu-ipp experiment`` arguments.

    Args:
        args: ``name``, ``runs``, ``duration``, ``seed``, ``workers``, ``out``, ``scheduler``,
            ``resume``, ``config`` (see ``imu_ipp_ros.cli.build_parser``).
        progress: show progress bars.

    Returns:
        0 on success, 130 when interrupted (the partial results are kept; ``--resume`` finishes).

    Raises:
        ConfigError, ExperimentError: bad input, before any run starts.
    """
    if args.name in MAP_COMMANDS:
        return _run_map_command(args, progress)
    names = list(STUDY_FILES) if args.name == "all" else [args.name]
    if args.name not in (*STUDY_FILES, "all", ARM_STUDY):
        raise ExperimentError(
            f"unknown experiment {args.name!r}; valid experiments: "
            f"{[*STUDY_FILES, 'all', ARM_STUDY, *MAP_COMMANDS]}"
        )
    args.seed = STUDIES_SEED if getattr(args, "seed", None) is None else args.seed
    _check_common(args)
    configs = {name: _load_config(name, args) for name in names}
    root = Path(args.out)
    dirs = {name: root / name if len(names) > 1 else root for name in names}
    for name in names:
        check_out_dir(name, configs[name], args.seed, dirs[name], args.resume)
    results: list[StudyResult] = []
    with _terminate_as_interrupt(), _executor(args) as executor:
        for name in names:
            try:
                result = run_study(
                    name,
                    configs[name],
                    seed=args.seed,
                    out_dir=dirs[name],
                    executor=executor,
                    resume=args.resume,
                    progress=progress,
                )
            except KeyboardInterrupt:
                print(
                    f"imu-ipp: interrupted; the finished runs and a partial summary are in "
                    f"{dirs[name]}; rerun with --resume to finish",
                    file=sys.stderr,
                )
                return 130
            write_study_outputs(result)
            _append_timing(dirs[name] / "timing.json", result, args)
            results.append(result)
            _print_summary(result)
    if len(names) > 1:
        sections = [(r.out_dir / "table.md").read_text() for r in results]
        (root / "table.md").write_text("# Simulation studies\n\n" + "\n".join(sections))
    return 0


def _load_config(name: str, args: argparse.Namespace) -> AnyStudyConfig:
    """The configuration of study ``name`` with the command's overrides.

    Raises:
        ExperimentError: an option that does not apply to the study (``--duration`` to the arm
            study, whose length is ``--segments``; ``--segments`` or ``--nodes`` to the others).
    """
    segments, nodes = getattr(args, "segments", None), getattr(args, "nodes", None)
    if name == ARM_STUDY:
        if args.duration is not None:
            raise ExperimentError(
                f"--duration does not apply to the arm study (got {args.duration}); its length "
                "is --segments"
            )
        return load_arm_study_config(
            override_file=args.config, runs=args.runs, segments=segments, nodes=nodes
        )
    for option, value in (("--segments", segments), ("--nodes", nodes)):
        if value is not None:
            raise ExperimentError(
                f"{option} applies to the arm study only (got {value} for {name}); the other "
                "studies take --duration and their config's rrt_star.max_nodes"
            )
    return load_study_config(
        name, override_file=args.config, runs=args.runs, duration_s=args.duration
    )


def _append_timing(path: Path, result: StudyResult, args: argparse.Namespace) -> None:
    """Add this invocation's wall time to ``timing.json`` (a resume adds to the first run's)."""
    entries = []
    if path.is_file():
        old = json.loads(path.read_text())
        entries = old.get("invocations", [old])
    entries.append(
        {
            "wall_time_s": result.wall_time_s,
            "executed_runs": result.executed,
            "workers": None if args.scheduler else args.workers,
            "scheduler": args.scheduler,
            "resume": bool(args.resume),
        }
    )
    total = sum(e["wall_time_s"] for e in entries)
    path.write_text(
        json.dumps({"total_wall_time_s": total, "invocations": entries}, indent=1) + "\n"
    )


def _print_summary(result: StudyResult) -> None:
    s = result.summary
    print(
        f"{s['experiment']}: {sum(s['completed_runs'].values())} runs in {result.out_dir} "
        f"({result.executed} executed in {result.wall_time_s:.1f} s)"
    )
    for name, m in s["methods"].items():
        trace = (
            f"; final tr(P_r) {m['final_position_trace']:.4g} m^2 (median)"
            if "final_position_trace" in m
            else ""
        )
        print(
            f"  {name:>16}: final pos RMSE {m['final_position_rmse_m']:.4g} m, "
            f"mean {m['mean_position_rmse_m']:.4g} m; final accel bias RMSE "
            f"{m['final_accel_bias_rmse']:.4g} m/s^2, mean {m['mean_accel_bias_rmse']:.4g}{trace}"
        )


MAP_COMMANDS = ("sensitivity", "calibrate")
"""The commands that run many small studies: the sensitivity map and the calibration search."""


def _check_common(args: argparse.Namespace) -> None:
    if args.seed < 0:
        raise ExperimentError(f"--seed must be >= 0, got {args.seed}")
    if args.scheduler is None and args.workers < 1:
        raise ExperimentError(f"--workers must be >= 1, got {args.workers}")


def _run_map_command(args: argparse.Namespace, progress: bool) -> int:
    """``sensitivity`` (:mod:`.sensitivity`) or ``calibrate`` (:mod:`.calibration`): every input
    is checked (inside the two runners, before their first run), then the cells run one after
    another on one executor; ``timing.json`` gets the wall time."""
    started = time.perf_counter()
    root = Path(args.out)
    if args.name == "sensitivity":
        args.seed = STUDIES_SEED if args.seed is None else args.seed
        _check_common(args)
        grid = SensitivityGrid(
            tuple(args.reach or DEFAULT_REACHES_M), tuple(args.lambdas or DEFAULT_THRESHOLDS)
        )
        base = load_study_config(
            "adaptive-vs-position",
            override_file=args.config,
            runs=args.runs or SENSITIVITY_RUNS,
            duration_s=args.duration,
        )
        with _terminate_as_interrupt(), _executor(args) as executor:
            summary = run_sensitivity(
                base,
                grid,
                seed=args.seed,
                out_dir=root,
                executor=executor,
                resume=args.resume,
                progress=progress,
            )
        print(sensitivity_table(summary))
    else:
        args.seed = CALIBRATION_SEED if args.seed is None else args.seed
        _check_common(args)
        candidates = load_candidates(args.candidates)
        with _terminate_as_interrupt(), _executor(args) as executor:
            record = run_calibration(
                candidates,
                seed=args.seed,
                runs=args.runs or CALIBRATION_RUNS,
                out_dir=root,
                executor=executor,
                override_file=args.config,
                duration_s=args.duration,
                resume=args.resume,
                progress=progress,
            )
        print(calibration_table(record))
    wall = time.perf_counter() - started
    (root / "timing.json").write_text(
        json.dumps({"total_wall_time_s": wall, "workers": None if args.scheduler else args.workers})
        + "\n"
    )
    return 0
