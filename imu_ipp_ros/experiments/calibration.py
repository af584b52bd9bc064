"""``imu-ipp experiment calibrate``: choose the scenario the paper does not state, on its baselines.

The paper gives the magnitudes its *baselines* reach (the position trace ends at 28.04 m after
600 s, greedy at 0.062 m/s² accelerometer-bias error after 390 s, minimum snap at 5.39 m and
0.0468 m/s² over 300 s) but not the scenario that produced them (landmark layout and reach, how the
region is sampled, step sizes, bias random walk, prior, λ). A handful of candidate scenarios
(``config/experiments/calibration.yaml``, each with its reason) is run with the baseline methods
*only* — never the proposed methods, so the choice cannot favour them — on a seed the studies'
default seed 0 does not use. Each candidate's score is the mean ``|ln(ours / paper)|`` over the four
baseline numbers (a factor of e off on average scores 1); the lowest score is chosen. The record
(``calibration.json``, ``calibration.md``) lists every candidate, its baseline figures and the choice.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core.config import config_path, deep_merge, from_mapping, read_yaml
from ..core.errors import ConfigError, ExperimentError
from .config import ExperimentConfig, load_study_config
from .grid import GridCell, run_grid
from .studies import STUDIES, PaperNumber

__all__ = [
    "BASELINES",
    "CANDIDATES_FILE",
    "Candidate",
    "baseline_targets",
    "calibration_table",
    "candidate_config",
    "load_candidates",
    "run_calibration",
    "score",
]

BASELINES = {
    "adaptive-vs-position": "position_trace",
    "rrt-vs-greedy": "greedy",
    "gp-vs-minsnap": "minsnap",
}
"""Each study's baseline: the method the proposed one is compared against."""

CANDIDATES_FILE = "calibration.yaml"
RESULT_FILE = "calibration.json"
TABLE_FILE = "calibration.md"
CALIBRATION_SEED = 1
"""Default seed: its streams ``SeedSequence(1, (run, stream))`` never meet the studies' seed 0."""
STUDIES_SEED = 0
"""The studies' default seed (``imu-ipp experiment <study>``)."""
CALIBRATION_RUNS = 10
"""Runs per baseline and candidate (the issue: about 10)."""


@dataclass(frozen=True)
class Candidate:
    """One candidate scenario.

    Attributes:
        name: a short identifier (also its folder name).
        reason: why it is a candidate (what it changes and what that should do to the baselines).
        overrides: config sections deep-merged over every study's configuration.
        study_overrides: per study name, sections merged over that study's only.
    """

    name: str
    reason: str
    overrides: Mapping[str, Any] = field(default_factory=dict)
    study_overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)


def baseline_targets() -> list[PaperNumber]:
    """The paper's numbers of the baselines (from :data:`.studies.STUDIES`), study by study."""
    return [
        number
        for study, method in BASELINES.items()
        for number in STUDIES[study].paper
        if number.method == method
    ]


def load_candidates(path: str | Path | None = None) -> list[Candidate]:
    """The candidates of ``path`` (default ``config/experiments/calibration.yaml``).

    Raises:
        ConfigError: for a missing ``candidates`` list, an entry without ``name`` or ``reason``, an
            unknown key, a repeated name or an unknown study in ``study_overrides``.
    """
    file = Path(path) if path is not None else config_path(f"experiments/{CANDIDATES_FILE}")
    data = read_yaml(file)
    entries = data.get("candidates")
    if not isinstance(entries, list) or not entries:
        raise ConfigError(f"{file}: 'candidates' must be a non-empty list of candidates")
    out: list[Candidate] = []
    for i, entry in enumerate(entries):
        where = f"{file}: candidates[{i}]"
        if not isinstance(entry, Mapping) or not {"name", "reason"} <= set(entry):
            raise ConfigError(f"{where} must be a mapping with a 'name' and a 'reason'")
        unknown = sorted(set(entry) - {"name", "reason", "overrides", "study_overrides"})
        if unknown:
            raise ConfigError(
                f"{where}: unknown key(s) {unknown}; valid keys: "
                "['name', 'overrides', 'reason', 'study_overrides']"
            )
        per_study = dict(entry.get("study_overrides") or {})
        bad = sorted(set(per_study) - set(BASELINES))
        if bad:
            raise ConfigError(f"{where}: unknown study {bad[0]!r}; valid: {list(BASELINES)}")
        out.append(
            Candidate(
                str(entry["name"]),
                str(entry["reason"]),
                dict(entry.get("overrides") or {}),
                per_study,
            )
        )
    names = [c.name for c in out]
    if len(set(names)) != len(names):
        raise ConfigError(f"{file}: candidate names must be unique, got {names}")
    return out


def candidate_config(base: ExperimentConfig, candidate: Candidate, study: str) -> ExperimentConfig:
    """``base`` (a study's configuration) with the candidate's overrides, validated again.

    Raises:
        ConfigError: for an override key that no config field matches (named with its path).
    """
    data = deep_merge(base.to_dict(), candidate.overrides)
    data = deep_merge(data, candidate.study_overrides.get(study, {}))
    return from_mapping(ExperimentConfig, data)


def score(figures: Mapping[str, float | None], targets: Sequence[PaperNumber]) -> float | None:
    """Mean ``|ln(ours / paper)|`` over the targets; ``None`` if a figure is missing or ≤ 0."""
    terms = []
    for number in targets:
        ours = figures.get(_key(number))
        if ours is None or not ours > 0:
            return None
        terms.append(abs(math.log(ours / number.value)))
    return sum(terms) / len(terms)


def _key(number: PaperNumber) -> str:
    return f"{number.method}.{number.metric}"


def run_calibration(
    candidates: Sequence[Candidate],
    *,
    seed: int,
    runs: int,
    out_dir: str | Path,
    executor: cf.Executor,
    override_file: str | Path | None = None,
    duration_s: float | None = None,
    resume: bool = False,
    progress: bool = True,
) -> dict[str, Any]:
    """Run every candidate's baselines and write the record; returns its content.

    Args:
        candidates: the candidate scenarios.
        seed: the calibration seed; the studies' default seed 0 is refused.
        runs: runs per baseline and candidate.
        out_dir: the record's folder; each (candidate, study) runs in ``name/study``.
        executor: where runs execute.
        override_file: a ``--config`` file merged under every candidate.
        duration_s: overrides every study's duration (tests); ``None`` keeps the paper's.
        resume: finish (candidate, study) folders that hold a study; start the others.
        progress: progress bars.

    Raises:
        ExperimentError: for seed 0, or a folder that holds another study.
        ConfigError: for a candidate override that is not a config key.
    """
    if seed == STUDIES_SEED:
        raise ExperimentError(
            f"--seed {seed} is the studies' default seed; the calibration must run on seeds the "
            f"studies do not use (default {CALIBRATION_SEED})"
        )
    out = Path(out_dir)
    targets = baseline_targets()
    jobs = [(candidate, study) for candidate in candidates for study in BASELINES]
    cells = []
    for candidate, study in jobs:
        base = load_study_config(
            study, override_file=override_file, runs=runs, duration_s=duration_s
        )
        config = candidate_config(base, candidate, study).with_study(methods=(BASELINES[study],))
        cells.append(GridCell(study, config, out / candidate.name / study))
    results = run_grid(cells, seed=seed, executor=executor, resume=resume, progress=progress)
    figures: dict[str, dict[str, float | None]] = {c.name: {} for c in candidates}
    for (candidate, study), result in zip(jobs, results, strict=True):
        entry = result.summary["methods"].get(BASELINES[study], {})
        for number in targets:
            if number.method == BASELINES[study]:
                figures[candidate.name][_key(number)] = entry.get(number.metric)
    scores = {c.name: score(figures[c.name], targets) for c in candidates}
    scored = {name: s for name, s in scores.items() if s is not None}
    chosen = min(scored, key=scored.__getitem__) if scored else None
    record = {
        "seed": seed,
        "runs": runs,
        "duration_s": duration_s,
        "targets": [
            {"key": _key(n), "study": s, "label": n.label, "paper": n.value}
            for s, method in BASELINES.items()
            for n in targets
            if n.method == method
        ],
        "candidates": [
            {
                "name": c.name,
                "reason": c.reason,
                "overrides": c.overrides,
                "study_overrides": c.study_overrides,
                "figures": figures[c.name],
                "score": scores[c.name],
            }
            for c in candidates
        ],
        "chosen": chosen,
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / RESULT_FILE).write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    (out / TABLE_FILE).write_text(calibration_table(record))
    return record


def calibration_table(record: Mapping[str, Any]) -> str:
    """The record as markdown: one row per candidate, the paper's numbers first."""
    targets = record["targets"]
    head = " | ".join(t["key"] for t in targets)
    lines = [
        "## Calibration on the baselines only",
        "",
        f"{record['runs']} runs per baseline and candidate, seed {record['seed']} (the studies "
        f"use seed 0); score = mean |ln(ours / paper)| over the baseline numbers (lower is "
        f"closer); chosen: **{record['chosen']}**.",
        "",
        f"| candidate | {head} | score |",
        "|---|" + "---|" * (len(targets) + 1),
        "| paper | " + " | ".join(f"{t['paper']:g}" for t in targets) + " | – |",
    ]
    for c in record["candidates"]:
        cells = " | ".join(_fmt(c["figures"].get(t["key"])) for t in targets)
        mark = " (chosen)" if c["name"] == record["chosen"] else ""
        lines.append(f"| {c['name']}{mark} | {cells} | {_fmt(c['score'])} |")
    lines += ["", "Candidates:", ""]
    for c in record["candidates"]:
        lines.append(
            f"- **{c['name']}**: {c['reason']} Overrides: `{json.dumps(c['overrides'])}`"
            + (f", per study `{json.dumps(c['study_overrides'])}`" if c["study_overrides"] else "")
        )
    return "\n".join(lines) + "\n"


def _fmt(value: Any) -> str:
    return "n/a" if value is None else f"{value:.4g}"
