"""The Monte Carlo harness: run every (method, run) of a study on an executor, stream the results.

Runs go to any ``concurrent.futures.Executor`` (:mod:`.executors`: local worker processes by
default, or a Dask distributed cluster). Each finished run is appended to ``DIR/runs.jsonl``
(:mod:`.study_files`) at once, so a killed study keeps what it has; the
summary is rewritten as runs arrive (marked ``"partial": true`` until every run is in), and
``resume=True`` runs only what ``runs.jsonl`` lacks. Results do not depend on the executor: each run
draws from streams keyed by (seed, run index, stream name) (:mod:`.streams`) and the summary is
computed from the records sorted by run index.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from ..core.config import from_mapping
from ..core.errors import ExperimentError
from ..core.trajectories.trajectory import Trajectory
from .arm_config import ARM_STUDY, AnyStudyConfig, ArmStudyConfig
from .arm_simulate import simulate_arm_run
from .config import ExperimentConfig
from .diagnostics import UNINFORMATIVE_BELOW, decisions_differ_fraction, method_diagnostics
from .executors import SerialExecutor
from .methods import METHOD_SPECS, prior_map
from .metrics import method_series, method_summary, segment_summary
from .planners import shared_rrt_star_path, uses_shared_path
from .simulate import simulate_run
from .studies import STUDIES
from .study_files import RUNS_FILE, SUMMARY_FILE, prepare_out_dir, study_manifest, write_json

__all__ = [
    "RunTask",
    "StudyResult",
    "build_summary",
    "execute_task",
    "grow_shared_path",
    "run_study",
]

# Rewrite the partial summary at most this often while runs stream in [s].
_SUMMARY_PERIOD_S = 10.0


@dataclass(frozen=True)
class RunTask:
    """One simulation to run: method ``method``, run ``run_index`` of a study seeded ``seed``.

    Attributes:
        experiment: the study name (``adaptive-vs-position``, ...).
        method: a method name of the study.
        run_index: the Monte Carlo run index (the pairing key).
        seed: the study seed.
        config: :meth:`ExperimentConfig.to_dict` of the study (plain data, cheap to ship).
        shared_path: the study's shared RRT* path for the runs that fly it, else ``None``.
    """

    experiment: str
    method: str
    run_index: int
    seed: int
    config: Mapping[str, Any]
    shared_path: Trajectory | None = None


def execute_task(task: RunTask) -> dict[str, Any]:
    """Run one task in a worker (a top-level function, so processes and Dask can ship it)."""
    if task.experiment == ARM_STUDY:
        arm = from_mapping(ArmStudyConfig, task.config)
        record = simulate_arm_run(arm, task.method, task.run_index, task.seed)
    else:
        config = from_mapping(ExperimentConfig, task.config)
        record = simulate_run(config, task.method, task.run_index, task.seed, task.shared_path)
    record["experiment"] = task.experiment
    return record


def grow_shared_path(config: Mapping[str, Any], seed: int) -> Trajectory:
    """Grow the study's shared RRT* path in a worker (a top-level function, as :func:`execute_task`)."""
    study = from_mapping(ExperimentConfig, config)
    return shared_rrt_star_path(study, METHOD_SPECS["rrt_star"], seed)


def _completed(
    executor: cf.Executor, task_fn: Callable[[RunTask], dict[str, Any]], tasks: Sequence[RunTask]
) -> Iterator[tuple[RunTask, cf.Future[Any]]]:
    """Yield ``(task, finished future)`` as runs finish; pending runs are cancelled on exit."""
    if isinstance(executor, SerialExecutor):
        for task in tasks:
            future: cf.Future[Any] = cf.Future()
            try:
                future.set_result(task_fn(task))
            except Exception as err:
                future.set_exception(err)
            yield task, future
        return
    slots = getattr(executor, "workers", None)
    if slots is None:
        # A cluster: everything at once, its scheduler places the runs.
        futures = {executor.submit(task_fn, task): task for task in tasks}
        try:
            for done in cf.as_completed(futures):
                yield futures[done], done
        finally:
            for pending in futures:
                pending.cancel()
        return
    yield from _fed(executor, task_fn, tasks, int(slots))


def _fed(
    executor: cf.Executor,
    task_fn: Callable[[RunTask], dict[str, Any]],
    tasks: Sequence[RunTask],
    slots: int,
) -> Iterator[tuple[RunTask, cf.Future[Any]]]:
    """:func:`_completed` on ``slots`` local workers: one run per free worker, in ``tasks``' order
    (so the pairs of a study finish together) except the last ``2 · slots``, which start longest
    first by the mean time their method's runs have taken so far. A long run started last keeps
    one worker busy while the others idle: a closed-loop RRT* run takes ten greedy runs' time."""
    queue = list(tasks)
    running: dict[cf.Future[Any], tuple[RunTask, float]] = {}
    took: dict[str, list[float]] = {}

    def start_next() -> None:
        pick = 0
        if len(queue) <= 2 * slots and took:
            mean = {method: sum(ts) / len(ts) for method, ts in took.items()}
            # Unknown methods count as longest; ties keep the queue's order.
            pick = max(range(len(queue)), key=lambda j: mean.get(queue[j].method, float("inf")))
        task = queue.pop(pick)
        running[executor.submit(task_fn, task)] = (task, time.perf_counter())

    try:
        while queue and len(running) < slots:
            start_next()
        while running:
            finished, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
            for future in finished:
                task, started = running.pop(future)
                took.setdefault(task.method, []).append(time.perf_counter() - started)
                if queue:
                    start_next()  # before handing the result over: no worker waits on the writer
                yield task, future
    finally:
        for future in running:
            future.cancel()


def _in_order(
    executor: cf.Executor,
    task_fn: Callable[[RunTask], dict[str, Any]],
    tasks: Sequence[RunTask],
    config: AnyStudyConfig,
    plain: Mapping[str, Any],
    seed: int,
    note: Callable[[str], None],
) -> Iterator[tuple[RunTask, cf.Future[Any]]]:
    """:func:`_completed` over ``tasks``; the runs that fly the shared RRT* path wait for it.

    The path is grown once, as one task on the executor (so on a cluster it runs on a worker and
    every run flies the very same path), while the other runs proceed; then its runs follow.
    """
    later = (
        [t for t in tasks if uses_shared_path(config, t.method)]
        if isinstance(config, ExperimentConfig)
        else []
    )
    now = [t for t in tasks if t not in later]
    path_future = None
    if later and isinstance(config, ExperimentConfig):
        note(
            f"growing the shared RRT* path ({config.rrt_star.max_nodes}-node trees up to "
            f"{config.study.duration_s:g} s) on one worker; its {len(later)} runs follow"
        )
        path_future = executor.submit(grow_shared_path, plain, seed)
    try:
        yield from _completed(executor, task_fn, now)
        if path_future is None:
            return
        try:
            path = path_future.result()
        except Exception as err:
            raise ExperimentError(
                f"growing the shared RRT* path failed: {type(err).__name__}: {err}"
            ) from err
        yield from _completed(
            executor, task_fn, [dataclasses.replace(t, shared_path=path) for t in later]
        )
    finally:
        if path_future is not None:
            path_future.cancel()


@dataclass(frozen=True)
class StudyResult:
    """What :func:`run_study` leaves behind.

    Attributes:
        summary: the content of ``summary.json``.
        records: every run record of the study (run index < runs), sorted by method then run.
        out_dir: the study's output folder.
        wall_time_s: wall time of this invocation [s] (resumed runs excluded).
        executed: number of runs executed by this invocation.
    """

    summary: dict[str, Any]
    records: list[dict[str, Any]]
    out_dir: Path
    wall_time_s: float
    executed: int


def _study_header(config: AnyStudyConfig) -> dict[str, Any]:
    """What ``summary.json`` says about the study's extent: its length, when planning starts, and
    the map (the free-flying studies' landmarks the prior observed, or the arm study's features,
    its segments and the RRT* tree size it ran with)."""
    if isinstance(config, ArmStudyConfig):
        return {
            "duration_s": None,
            "segments": config.study.segments,
            "max_nodes": config.planner.rrt_star.max_nodes,
            "plan_start_s": 0.0,
            "map_landmarks": config.features.rows * config.features.cols,
        }
    return {
        "duration_s": config.study.duration_s,
        "plan_start_s": config.prior.duration_s,
        "map_landmarks": len(prior_map(config)),
    }


def build_summary(
    experiment: str,
    config: AnyStudyConfig,
    seed: int,
    records: Sequence[Mapping[str, Any]],
) -> dict[str, Any]:
    """The ``summary.json`` content from whatever records exist (partial when some are missing).

    An arm study's method entries add the per-segment traces (:func:`.metrics.segment_summary`).
    """
    runs = config.study.runs
    header = _study_header(config)
    plan_start = header["plan_start_s"]
    arm = isinstance(config, ArmStudyConfig)
    methods: dict[str, Any] = {}
    completed: dict[str, int] = {}
    kept = [r for r in records if int(r["run"]) < runs]
    for method in config.study.methods:
        mine = [r for r in kept if r["method"] == method]
        completed[method] = len(mine)
        if mine:
            methods[method] = {
                **method_summary(method_series(mine)),
                **method_diagnostics(mine, plan_start),
                **(segment_summary(mine) if arm else {}),
            }
    return {
        "experiment": experiment,
        "runs": runs,
        "seed": seed,
        "partial": any(n < runs for n in completed.values()),
        "completed_runs": completed,
        **header,
        "methods": methods,
        "comparisons": _comparisons(experiment, config, kept),
    }


def _comparisons(
    experiment: str, config: AnyStudyConfig, records: Sequence[Mapping[str, Any]]
) -> dict[str, Any]:
    """Per compared pair of the study (its paired tests), how differently the two act:
    ``decisions_differ_fraction`` over both methods' recorded greedy decisions (``None`` when the
    pair does not differ in its cost, so no decision is compared), and ``informative``: ``False``
    when the costs choose differently at fewer than :data:`.diagnostics.UNINFORMATIVE_BELOW` of
    the decisions."""
    study = STUDIES.get(experiment)
    pairs = [] if study is None else list(dict.fromkeys((t.a, t.b) for t in study.tests))
    out: dict[str, Any] = {}
    for a, b in pairs:
        if a not in config.study.methods or b not in config.study.methods:
            continue
        both = [r for r in records if r["method"] in (a, b)]
        fraction = decisions_differ_fraction(both)
        out[f"{a}_vs_{b}"] = {
            "decisions_differ_fraction": fraction,
            "decisions": sum(int(r["decisions"]["count"]) for r in both if r.get("decisions")),
            "informative": None if fraction is None else fraction >= UNINFORMATIVE_BELOW,
        }
    return out


def run_study(
    experiment: str,
    config: AnyStudyConfig,
    *,
    seed: int,
    out_dir: str | Path,
    executor: cf.Executor,
    resume: bool = False,
    progress: bool = True,
    task_fn: Callable[[RunTask], dict[str, Any]] = execute_task,
) -> StudyResult:
    """Run (or finish) a study and write ``runs.jsonl``, ``summary.json`` and ``study.json``.

    Args:
        experiment: the study name.
        config: its validated configuration.
        seed: the study seed (>= 0).
        out_dir: output folder.
        executor: where runs execute (:func:`local_executor`, :func:`connect_scheduler`).
        resume: keep the records already in ``out_dir`` and run only the missing ones.
        progress: show a tqdm progress bar on stderr.
        task_fn: the per-run function (a picklable top-level callable).

    Raises:
        ExperimentError: on a bad seed, an ``out_dir`` that holds another study, or a failed run
            (the partial summary is written first).
        KeyboardInterrupt: after writing the partial summary, when interrupted.
    """
    if seed < 0:
        raise ExperimentError(f"--seed must be >= 0, got {seed}")
    out = Path(out_dir)
    manifest = study_manifest(experiment, config, seed)
    records = prepare_out_dir(out, manifest, resume)
    done = {(r["method"], int(r["run"])) for r in records}
    plain = config.to_dict()
    tasks = [
        RunTask(experiment, method, run, seed, plain)
        for run in range(config.study.runs)
        for method in config.study.methods
        if (method, run) not in done
    ]
    total = config.study.runs * len(config.study.methods)
    started = time.perf_counter()
    runs_path = out / RUNS_FILE
    summary_path = out / SUMMARY_FILE
    last_write = time.perf_counter()
    bar = tqdm(total=total, initial=total - len(tasks), desc=experiment, disable=not progress)
    note: Callable[[str], None] = bar.write if progress else (lambda _: None)
    try:
        with runs_path.open("a") as sink:
            for task, future in _in_order(executor, task_fn, tasks, config, plain, seed, note):
                try:
                    record = future.result()
                except Exception as err:
                    raise ExperimentError(
                        f"run {task.run_index} of method {task.method!r} in {experiment} "
                        f"failed: {type(err).__name__}: {err}"
                    ) from err
                line = json.dumps(record)
                sink.write(line + "\n")
                sink.flush()
                records.append(json.loads(line))
                bar.update(1)
                if time.perf_counter() - last_write > _SUMMARY_PERIOD_S:
                    write_json(summary_path, build_summary(experiment, config, seed, records))
                    last_write = time.perf_counter()
    finally:
        bar.close()
        summary = build_summary(experiment, config, seed, records)
        write_json(summary_path, summary)
    ordered = sorted(
        (r for r in records if int(r["run"]) < config.study.runs),
        key=lambda r: (config.study.methods.index(r["method"]), int(r["run"])),
    )
    return StudyResult(
        summary=summary,
        records=ordered,
        out_dir=out,
        wall_time_s=time.perf_counter() - started,
        executed=len(tasks),
    )
