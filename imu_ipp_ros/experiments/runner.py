"""The Monte Carlo harness: run every (method, run) of a study on an executor, stream the results.

Runs go to any ``concurrent.futures.Executor``: local worker processes by default, or a Dask
distributed cluster through its executor interface (``distributed.Client(address).get_executor()``).
Each finished run is appended to ``DIR/runs.jsonl`` at once, so a killed study keeps what it has; the
summary is rewritten as runs arrive (marked ``"partial": true`` until every run is in), and
``resume=True`` runs only what ``runs.jsonl`` lacks. Results do not depend on the executor: each run
draws from streams keyed by (seed, run index, stream name) (:mod:`.streams`) and the summary is
computed from the records sorted by run index.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import json
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from ..core.config import from_mapping
from ..core.errors import ExperimentError
from ..core.trajectories.trajectory import Trajectory
from .config import ExperimentConfig
from .metrics import method_series, method_summary

__all__ = [
    "MANIFEST_FILE",
    "RUNS_FILE",
    "SUMMARY_FILE",
    "RunTask",
    "SerialExecutor",
    "StudyResult",
    "build_summary",
    "check_out_dir",
    "connect_scheduler",
    "execute_task",
    "grow_shared_path",
    "local_executor",
    "read_records",
    "run_study",
]

RUNS_FILE = "runs.jsonl"
SUMMARY_FILE = "summary.json"
MANIFEST_FILE = "study.json"

# Rewrite the partial summary at most this often while runs stream in [s].
_SUMMARY_PERIOD_S = 10.0
# Threads per worker process for BLAS: the 21×21 algebra is faster single-threaded, and the
# worker processes already use the cores.
_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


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
    from .simulate import simulate_run

    config = from_mapping(ExperimentConfig, task.config)
    record = simulate_run(config, task.method, task.run_index, task.seed, task.shared_path)
    record["experiment"] = task.experiment
    return record


def grow_shared_path(config: Mapping[str, Any], seed: int) -> Trajectory:
    """Grow the study's shared RRT* path in a worker (a top-level function, as :func:`execute_task`)."""
    from .planners import shared_rrt_star_path
    from .simulate import METHOD_SPECS

    study = from_mapping(ExperimentConfig, config)
    return shared_rrt_star_path(study, METHOD_SPECS["rrt_star"], seed)


class SerialExecutor(cf.Executor):
    """In-process execution for ``--workers 1`` (no process start-up).

    :func:`run_study` runs the tasks one at a time on it (through :func:`_completed`), so each result
    is streamed to disk as soon as it exists, as with a pool; :meth:`submit` (the ``Executor``
    protocol) runs a call at once.
    """

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        future: cf.Future[Any] = cf.Future()
        future.set_result(fn(*args, **kwargs))
        return future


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
    futures = {executor.submit(task_fn, task): task for task in tasks}
    try:
        for done in cf.as_completed(futures):
            yield futures[done], done
    finally:
        for pending in futures:
            pending.cancel()


def _in_order(
    executor: cf.Executor,
    task_fn: Callable[[RunTask], dict[str, Any]],
    tasks: Sequence[RunTask],
    config: ExperimentConfig,
    plain: Mapping[str, Any],
    seed: int,
    note: Callable[[str], None],
) -> Iterator[tuple[RunTask, cf.Future[Any]]]:
    """:func:`_completed` over ``tasks``; the runs that fly the shared RRT* path wait for it.

    The path is grown once, as one task on the executor (so on a cluster it runs on a worker and
    every run flies the very same path), while the other runs proceed; then its runs follow.
    """
    from .planners import uses_shared_path

    later = [t for t in tasks if uses_shared_path(config, t.method)]
    now = [t for t in tasks if not uses_shared_path(config, t.method)]
    path_future = None
    if later:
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


@contextlib.contextmanager
def local_executor(workers: int) -> Iterator[cf.Executor]:
    """Local execution: in-process for one worker, else a spawn-started process pool.

    Raises:
        ExperimentError: when ``workers < 1``.
    """
    if workers < 1:
        raise ExperimentError(f"--workers must be >= 1, got {workers}")
    if workers == 1:
        yield SerialExecutor()
        return
    for name in _THREAD_ENV:
        os.environ.setdefault(name, "1")
    import multiprocessing

    pool = cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context("spawn")
    )
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def connect_scheduler(address: str, timeout_s: float = 5.0) -> Iterator[cf.Executor]:
    """Connect to a Dask distributed scheduler and yield its ``concurrent.futures`` executor.

    Args:
        address: scheduler address with its scheme, e.g. ``tcp://10.0.0.5:8786``.
        timeout_s: how long to try to connect [s].

    Raises:
        ExperimentError: when the address has no scheme or the scheduler cannot be reached in time.
    """
    if "://" not in address:
        raise ExperimentError(
            f"--scheduler must be a Dask scheduler address like tcp://host:8786, got {address!r}"
        )
    from distributed import Client

    try:
        client = Client(address, timeout=f"{timeout_s}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        raise ExperimentError(
            f"cannot reach the Dask scheduler at --scheduler {address!r} within {timeout_s} s: {err}"
        ) from err
    try:
        yield client.get_executor(pure=False)
    finally:
        client.close()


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


def _manifest(experiment: str, config: ExperimentConfig, seed: int) -> dict[str, Any]:
    plain = config.to_dict()
    plain["study"].pop("runs")
    return {"experiment": experiment, "seed": seed, "config": plain}


def _write_json(path: Path, data: Any) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)


def read_records(path: Path) -> list[dict[str, Any]]:
    """The run records in a ``runs.jsonl``; a truncated last line (a killed writer) is dropped.

    Raises:
        ExperimentError: when a line other than the last is not valid JSON.
    """
    if not path.is_file():
        return []
    lines = path.read_text().splitlines()
    records = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as err:
            if i == len(lines) - 1:
                break
            raise ExperimentError(f"{path}: line {i + 1} is not a valid run record: {err}") from err
    return records


def build_summary(
    experiment: str,
    config: ExperimentConfig,
    seed: int,
    records: Sequence[Mapping[str, Any]],
) -> dict[str, Any]:
    """The ``summary.json`` content from whatever records exist (partial when some are missing)."""
    runs = config.study.runs
    methods: dict[str, Any] = {}
    completed: dict[str, int] = {}
    for method in config.study.methods:
        mine = [r for r in records if r["method"] == method and int(r["run"]) < runs]
        completed[method] = len(mine)
        if mine:
            methods[method] = method_summary(method_series(mine))
    return {
        "experiment": experiment,
        "runs": runs,
        "duration_s": config.study.duration_s,
        "seed": seed,
        "partial": any(n < runs for n in completed.values()),
        "completed_runs": completed,
        "plan_start_s": config.prior.duration_s,
        "methods": methods,
    }


def check_out_dir(
    experiment: str, config: ExperimentConfig, seed: int, out_dir: str | Path, resume: bool
) -> None:
    """Check, without writing anything, that a study can start (or resume) in ``out_dir``.

    Raises:
        ExperimentError: a fresh study would overwrite runs, or a resumed one finds no study or
            one with other arguments.
    """
    _check_out_dir(Path(out_dir), _manifest(experiment, config, seed), resume)


def _check_out_dir(out_dir: Path, manifest: dict[str, Any], resume: bool) -> None:
    runs_path = out_dir / RUNS_FILE
    manifest_path = out_dir / MANIFEST_FILE
    if not resume:
        if runs_path.is_file() and runs_path.stat().st_size > 0:
            raise ExperimentError(
                f"{runs_path} already holds runs; pass --resume to finish that study or choose "
                f"another --out"
            )
        return
    if not manifest_path.is_file():
        raise ExperimentError(
            f"--resume: {manifest_path} not found; nothing to resume in {out_dir}"
        )
    old = json.loads(manifest_path.read_text())
    for key in ("experiment", "seed", "config"):
        where = _first_difference(old.get(key), manifest[key], key)
        if where is not None:
            path, was, now = where
            raise ExperimentError(
                f"--resume: the study in {out_dir} has a different {key}: {path} is "
                f"{_short(was)} there and {_short(now)} now; use the same arguments and "
                f"--config, or another --out"
            )


def _first_difference(a: Any, b: Any, path: str) -> tuple[str, Any, Any] | None:
    """The dotted path and both values of the first difference between two JSON values."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if key not in a or key not in b:
                return f"{path}.{key}", a.get(key, "<missing>"), b.get(key, "<missing>")
            found = _first_difference(a[key], b[key], f"{path}.{key}")
            if found is not None:
                return found
        return None
    return None if a == b else (path, a, b)


def _prepare_out_dir(out_dir: Path, manifest: dict[str, Any], resume: bool) -> list[dict[str, Any]]:
    """Create ``out_dir`` or, for a resume, check it belongs to this study and load its records."""
    _check_out_dir(out_dir, manifest, resume)
    runs_path = out_dir / RUNS_FILE
    if not resume:
        out_dir.mkdir(parents=True, exist_ok=True)
        _write_json(out_dir / MANIFEST_FILE, manifest)
        runs_path.write_text("")
        return []
    records = read_records(runs_path)
    # Rewrite without a truncated tail so appended lines stay valid JSON lines.
    runs_path.write_text("".join(json.dumps(r) + "\n" for r in records))
    return records


def _short(value: Any) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) < 80 else text[:77] + "..."


def run_study(
    experiment: str,
    config: ExperimentConfig,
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
    manifest = _manifest(experiment, config, seed)
    records = _prepare_out_dir(out, manifest, resume)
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
                    _write_json(summary_path, build_summary(experiment, config, seed, records))
                    last_write = time.perf_counter()
    finally:
        bar.close()
        summary = build_summary(experiment, config, seed, records)
        _write_json(summary_path, summary)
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
