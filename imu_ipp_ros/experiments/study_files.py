"""A study's output folder: the run records, the manifest, and the checks before a (re)start.

``DIR/runs.jsonl`` holds one JSON record per finished run (appended as runs finish, so a killed
study keeps what it has), ``DIR/study.json`` the manifest (study, seed, configuration) that a
``--resume`` must match, ``DIR/summary.json`` the summary.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from ..core.errors import ExperimentError
from .arm_config import AnyStudyConfig

__all__ = [
    "MANIFEST_FILE",
    "RUNS_FILE",
    "SUMMARY_FILE",
    "check_out_dir",
    "prepare_out_dir",
    "read_records",
    "study_manifest",
    "write_json",
]

RUNS_FILE = "runs.jsonl"
SUMMARY_FILE = "summary.json"
MANIFEST_FILE = "study.json"


def study_manifest(experiment: str, config: AnyStudyConfig, seed: int) -> dict[str, Any]:
    """What ``study.json`` holds: the study, the seed and the configuration without ``runs``."""
    plain = config.to_dict()
    plain["study"].pop("runs")
    return {"experiment": experiment, "seed": seed, "config": plain}


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` to ``path`` atomically (a temporary file, then a rename)."""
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


def check_out_dir(
    experiment: str, config: AnyStudyConfig, seed: int, out_dir: str | Path, resume: bool
) -> None:
    """Check, without writing anything, that a study can start (or resume) in ``out_dir``.

    Raises:
        ExperimentError: a fresh study would overwrite runs, or a resumed one finds no study or
            one with other arguments.
    """
    _check_out_dir(Path(out_dir), study_manifest(experiment, config, seed), resume)


def _check_out_dir(out_dir: Path, manifest: dict[str, Any], resume: bool) -> None:
    runs_path = out_dir / RUNS_FILE
    manifest_path = out_dir / MANIFEST_FILE
    if out_dir.exists() and not out_dir.is_dir():
        raise ExperimentError(f"--out {out_dir} is a file, not a directory; choose another --out")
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
    try:
        old = json.loads(manifest_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ExperimentError(
            f"--resume: {manifest_path} is not a study manifest ({err}); use another --out"
        ) from None
    if not isinstance(old, dict):
        raise ExperimentError(
            f"--resume: {manifest_path} is not a study manifest (a JSON object); use another --out"
        )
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


def prepare_out_dir(out_dir: Path, manifest: dict[str, Any], resume: bool) -> list[dict[str, Any]]:
    """Create ``out_dir`` or, for a resume, check it belongs to this study and load its records."""
    _check_out_dir(out_dir, manifest, resume)
    runs_path = out_dir / RUNS_FILE
    if not resume:
        out_dir.mkdir(parents=True, exist_ok=True)
        write_json(out_dir / MANIFEST_FILE, manifest)
        runs_path.write_text("")
        return []
    records = read_records(runs_path)
    # Rewrite without a truncated tail so appended lines stay valid JSON lines.
    runs_path.write_text("".join(json.dumps(r) + "\n" for r in records))
    return records


def _short(value: Any) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) < 80 else text[:77] + "..."
