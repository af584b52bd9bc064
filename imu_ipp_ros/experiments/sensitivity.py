"""``imu-ipp experiment sensitivity``: where bias-first planning pays off.

The adaptive-vs-position study (greedy planner, adaptive trace against position trace) is run on a
grid of aiding availability (the range beacons' reach ``sensors.max_range_m``, which also decides
which beacons the prior exploration could put in the map) × the convergence threshold ``λ``
(``cost.threshold``). Each cell is an ordinary paired study in its own folder (so it resumes like
one); per cell the table gives the final localization RMSE ratio adaptive / position trace, its
paired Wilcoxon p-value, the share of range epochs that were aided, the share of greedy decisions at
which the two costs chose differently and the diverged runs. ``fig_sensitivity.png`` is the ratio
as a heatmap. A ratio below 1 with a small p is where the adaptive cost helps.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import ExperimentError
from .config import ExperimentConfig
from .grid import GridCell, run_grid
from .metrics import paired_wilcoxon

__all__ = [
    "DEFAULT_REACHES_M",
    "DEFAULT_THRESHOLDS",
    "SENSITIVITY_RUNS",
    "SensitivityGrid",
    "cell_config",
    "run_sensitivity",
    "sensitivity_table",
    "write_heatmap",
]

STUDY = "adaptive-vs-position"
METHODS = ("adaptive", "position_trace")
DEFAULT_REACHES_M = (2.0, 4.0, 8.0)
"""Beacon reach [m]: below, at and above the default 4 m (at 2 m the filter is aided only close to
the prior's beacons, at 8 m over most of the planning box)."""
DEFAULT_THRESHOLDS = (0.005, 0.02, 0.08)
"""``λ``: a quarter of, equal to and four times the default 0.02 (planning starts near 0.04)."""
SENSITIVITY_RUNS = 10
"""Runs per cell (the issue asks for at least 10)."""
RESULT_FILE = "sensitivity.json"
TABLE_FILE = "sensitivity.md"
FIGURE_FILE = "fig_sensitivity.png"
COLOUR_LIMIT = 2.0  # |log2 ratio| at which the heatmap's colours saturate (see write_heatmap)


@dataclass(frozen=True)
class SensitivityGrid:
    """The two axes of the map.

    Attributes:
        reaches_m: beacon reaches [m], each finite and > 0, distinct.
        thresholds: values of ``λ``, each finite and > 0, distinct.
    """

    reaches_m: tuple[float, ...] = DEFAULT_REACHES_M
    thresholds: tuple[float, ...] = DEFAULT_THRESHOLDS

    def __post_init__(self) -> None:
        for name in ("reaches_m", "thresholds"):
            values = tuple(float(x) for x in getattr(self, name))
            flag = "--reach" if name == "reaches_m" else "--lambdas"
            if not values or not all(math.isfinite(x) and x > 0 for x in values):
                raise ExperimentError(
                    f"{flag} must list numbers > 0, got {list(getattr(self, name))}"
                )
            if len(set(values)) != len(values):
                raise ExperimentError(f"{flag} lists a value twice: {list(values)}")
            object.__setattr__(self, name, values)

    def cells(self) -> list[tuple[float, float]]:
        """Every (reach, λ) pair, reach-major."""
        return [(r, lam) for r in self.reaches_m for lam in self.thresholds]


def cell_config(base: ExperimentConfig, reach_m: float, threshold: float) -> ExperimentConfig:
    """The adaptive-vs-position configuration of one cell."""
    return dataclasses.replace(
        base,
        sensors=dataclasses.replace(base.sensors, max_range_m=float(reach_m)),
        cost=dataclasses.replace(base.cost, threshold=float(threshold)),
    )


def _cell_dir(out: Path, reach_m: float, threshold: float) -> Path:
    return out / f"reach_{reach_m:g}m_lambda_{threshold:g}"


def run_sensitivity(
    base: ExperimentConfig,
    grid: SensitivityGrid,
    *,
    seed: int,
    out_dir: str | Path,
    executor: cf.Executor,
    resume: bool = False,
    progress: bool = True,
) -> dict[str, Any]:
    """Run every cell (or finish them with ``resume``) and write the map's JSON, table and figure.

    Args:
        base: the adaptive-vs-position configuration (runs and duration included).
        grid: the axes.
        seed: the study seed.
        out_dir: folder of the map; each cell runs in a subfolder.
        executor: where runs execute.
        resume: finish cells that have a study in their folder; start the others.
        progress: progress bars.

    Raises:
        ExperimentError: when a cell's folder holds another study (checked for every cell before
            any run), or when ``base`` does not compare the adaptive and position trace.
    """
    if tuple(base.study.methods) != METHODS:
        raise ExperimentError(
            f"the sensitivity map compares {list(METHODS)}, got study.methods "
            f"{list(base.study.methods)}"
        )
    out = Path(out_dir)
    grid_cells = [
        GridCell(STUDY, cell_config(base, reach, lam), _cell_dir(out, reach, lam))
        for reach, lam in grid.cells()
    ]
    results = run_grid(grid_cells, seed=seed, executor=executor, resume=resume, progress=progress)
    cells = [
        cell_result(reach, lam, result.summary, result.records)
        for (reach, lam), result in zip(grid.cells(), results, strict=True)
    ]
    summary = {
        "study": STUDY,
        "seed": seed,
        "runs": base.study.runs,
        "duration_s": base.study.duration_s,
        "reaches_m": list(grid.reaches_m),
        "thresholds": list(grid.thresholds),
        "cells": cells,
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / RESULT_FILE).write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    (out / TABLE_FILE).write_text(sensitivity_table(summary))
    write_heatmap(out / FIGURE_FILE, summary)
    return summary


def cell_result(
    reach_m: float,
    threshold: float,
    summary: Mapping[str, Any],
    records: Sequence[Mapping[str, Any]],
) -> dict[str, Any]:
    """One cell's entry: the ratio of final localization RMSE, its paired test and diagnostics."""
    methods = summary["methods"]
    a, b = (methods.get(m) for m in METHODS)
    entry: dict[str, Any] = {"reach_m": reach_m, "threshold": threshold}
    if a is None or b is None:
        return {**entry, "ratio": None, "p_value": None, "n": 0}
    test = paired_wilcoxon(a["per_run_final_position_error_m"], b["per_run_final_position_error_m"])
    denominator = b["final_position_rmse_m"]
    comparison = summary.get("comparisons", {}).get("adaptive_vs_position_trace", {})
    aided = [r["aided_fraction"] for r in records if "aided_fraction" in r]
    return {
        **entry,
        "ratio": a["final_position_rmse_m"] / denominator if denominator > 0 else None,
        "adaptive_final_position_rmse_m": a["final_position_rmse_m"],
        "position_trace_final_position_rmse_m": denominator,
        "p_value": test["p_value"],
        "median_difference_m": test["median_difference"],
        "n": test["n"],
        "aided_fraction": float(np.mean(aided)) if aided else None,
        "decisions_differ_fraction": comparison.get("decisions_differ_fraction"),
        "diverged_runs": {m: methods[m].get("diverged_runs") for m in METHODS},
    }


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def sensitivity_table(summary: Mapping[str, Any]) -> str:
    """The map as markdown: one row per cell."""
    lines = [
        "## Where bias-first planning pays off: adaptive / position trace",
        "",
        f"{summary['runs']} paired runs x {summary['duration_s']:g} s per cell, seed "
        f"{summary['seed']}; ratio = final localization RMSE adaptive / position trace "
        "(< 1: the adaptive trace localizes better); p: paired Wilcoxon on the per-run final errors.",
        "",
        "| reach [m] | λ | ratio | p | adaptive [m] | position trace [m] | aided share | "
        "decisions differ | diverged (a / p) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for cell in summary["cells"]:
        div = cell.get("diverged_runs") or {}
        lines.append(
            f"| {cell['reach_m']:g} | {cell['threshold']:g} | {_fmt(cell['ratio'])} | "
            f"{_fmt(cell['p_value'])} | {_fmt(cell.get('adaptive_final_position_rmse_m'))} | "
            f"{_fmt(cell.get('position_trace_final_position_rmse_m'))} | "
            f"{_fmt(cell.get('aided_fraction'))} | {_fmt(cell.get('decisions_differ_fraction'))} | "
            f"{_fmt(div.get(METHODS[0]))} / {_fmt(div.get(METHODS[1]))} |"
        )
    return "\n".join(lines) + "\n"


def write_heatmap(path: Path, summary: Mapping[str, Any]) -> None:
    """``fig_sensitivity.png``: log2 of the ratio per cell (blue: adaptive better), p annotated.

    The colour scale is fixed at ±:data:`COLOUR_LIMIT` (a 4× ratio either way), so one cell of
    destroyed filters (ratios of 10⁻³ or 10³) does not wash out the others; cells beyond it
    saturate, and the printed ratio is exact."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    reaches, lambdas = summary["reaches_m"], summary["thresholds"]
    grid = np.full((len(reaches), len(lambdas)), np.nan)
    notes = {}
    for cell in summary["cells"]:
        i, j = reaches.index(cell["reach_m"]), lambdas.index(cell["threshold"])
        if cell["ratio"] is not None and cell["ratio"] > 0:
            grid[i, j] = math.log2(cell["ratio"])
        notes[i, j] = f"{_fmt(cell['ratio'])}\np={_fmt(cell['p_value'], 2)}"
    fig, ax = plt.subplots(figsize=(1.6 * len(lambdas) + 2.5, 1.2 * len(reaches) + 1.5))
    image = ax.imshow(grid, cmap="coolwarm", vmin=-COLOUR_LIMIT, vmax=COLOUR_LIMIT, origin="lower")
    for (i, j), text in notes.items():
        ax.text(j, i, text, ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(lambdas)), [f"{x:g}" for x in lambdas])
    ax.set_yticks(range(len(reaches)), [f"{x:g}" for x in reaches])
    ax.set_xlabel("λ (cost.threshold)")
    ax.set_ylabel("beacon reach [m]")
    ax.set_title(
        f"final localization RMSE, adaptive / position trace\n"
        f"({summary['runs']} paired runs x {summary['duration_s']:g} s per cell)",
        fontsize=9,
    )
    fig.colorbar(
        image, ax=ax, extend="both", label="log2(ratio)  (< 0: adaptive better; clipped at ±2)"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
