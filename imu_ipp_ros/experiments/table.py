"""``table.md``: our numbers beside the paper's, and a paired Wilcoxon signed-rank test per comparison."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .metrics import paired_wilcoxon
from .studies import StudyDefinition

__all__ = ["study_table"]


def _fmt(value: Any, digits: int = 4) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def study_table(
    study: StudyDefinition,
    summary: Mapping[str, Any],
    records: Sequence[Mapping[str, Any]] = (),
) -> str:
    """The markdown section of one study.

    Args:
        study: the study definition (the paper's numbers and the tests).
        summary: its ``summary.json`` content.
        records: its run records (for the per-axis acceleration table of GP vs min snap).
    """
    methods = summary["methods"]
    lines = [f"## {study.title}", ""]
    state = "PARTIAL: " if summary.get("partial") else ""
    lines.append(
        f"{state}{summary['runs']} runs x {summary['duration_s']:g} s, seed {summary['seed']}, "
        f"completed {summary.get('completed_runs')}; planning starts at "
        f"{summary.get('plan_start_s', 0):g} s."
    )
    lines += ["", "| method | quantity | ours | paper |", "|---|---|---|---|"]
    for number in study.paper:
        ours = methods.get(number.method, {}).get(number.metric)
        lines.append(
            f"| {number.method} | {number.label} (`{number.metric}`) | {_fmt(ours)} | "
            f"{number.value:g} |"
        )
    lines += [
        "",
        "| method | final pos RMSE [m] | mean pos RMSE [m] | final accel bias RMSE [m/s^2] | "
        "mean accel bias RMSE [m/s^2] | final gyro bias RMSE [rad/s] | mean gyro bias RMSE [rad/s] |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, m in methods.items():
        lines.append(
            f"| {name} | {_fmt(m['final_position_rmse_m'])} | {_fmt(m['mean_position_rmse_m'])} | "
            f"{_fmt(m['final_accel_bias_rmse'])} | {_fmt(m['mean_accel_bias_rmse'])} | "
            f"{_fmt(m['final_gyro_bias_rmse'])} | {_fmt(m['mean_gyro_bias_rmse'])} |"
        )
    lines += [
        "",
        "Paired Wilcoxon signed-rank tests (two-sided, run i against run i):",
        "",
        "| comparison | quantity | pairs | median difference (a - b) | W | p |",
        "|---|---|---|---|---|---|",
    ]
    for test in study.tests:
        if test.a not in methods or test.b not in methods:
            continue
        ma, mb = methods[test.a], methods[test.b]
        b_by_run = dict(zip(mb["run_indices"], mb[test.per_run_key], strict=True))
        pairs = [
            (x, b_by_run[i])
            for i, x in zip(ma["run_indices"], ma[test.per_run_key], strict=True)
            if i in b_by_run
        ]
        res = paired_wilcoxon([x for x, _ in pairs], [y for _, y in pairs])
        lines.append(
            f"| {test.a} vs {test.b} | {test.label} | {res['n']} | "
            f"{_fmt(res['median_difference'])} | {_fmt(res['statistic'])} | "
            f"{_fmt(res['p_value'], 3)} |"
        )
    profiles = [r for r in records if "accel_rms" in r]
    if "acceleration_profiles" in study.figures and profiles:
        lines += [
            "",
            "Kinematic acceleration over the run, mean over runs (per axis x, y, z) [m/s^2]:",
            "",
            "| method | RMS x | RMS y | RMS z | peak x | peak y | peak z |",
            "|---|---|---|---|---|---|---|",
        ]
        for name in methods:
            mine = [r for r in profiles if r["method"] == name]
            rms = np.mean([r["accel_rms"] for r in mine], axis=0)
            peak = np.mean([r["accel_peak"] for r in mine], axis=0)
            cells = " | ".join(f"{x:.3g}" for x in (*rms, *peak))
            lines.append(f"| {name} | {cells} |")
    return "\n".join(lines) + "\n"
