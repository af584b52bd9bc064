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
    if summary.get("segments") is not None:
        lines.append(
            f"{state}{summary['runs']} runs x {summary['segments']} segments, seed "
            f"{summary['seed']}, completed {summary.get('completed_runs')}; RRT* of "
            f"{summary.get('max_nodes')} nodes; {_fmt(summary.get('map_landmarks'))} features on "
            "the board."
        )
    else:
        lines.append(
            f"{state}{summary['runs']} runs x {summary['duration_s']:g} s, seed "
            f"{summary['seed']}, completed {summary.get('completed_runs')}; planning starts at "
            f"{summary.get('plan_start_s', 0):g} s; the map holds "
            f"{_fmt(summary.get('map_landmarks'))} landmarks (those the prior could observe)."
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
    lines += _segment_traces(summary)
    lines += _diagnostics(summary)
    comparisons = summary.get("comparisons", {})
    # The legend only where a comparison carries the mark (the decisions diagnostic compares two
    # costs; between two planners on one cost, as RRT* vs greedy, it does not apply).
    marked = any(c.get("informative") is False for c in comparisons.values())
    legend = (
        "; UNINFORMATIVE: the compared costs chose the same candidate at most decisions, so the "
        "methods mostly acted alike"
        if marked
        else ""
    )
    lines += [
        "",
        f"Paired Wilcoxon signed-rank tests (two-sided, run i against run i{legend}):",
        "",
        "| comparison | quantity | pairs | median difference (a - b) | W | p |",
        "|---|---|---|---|---|---|",
    ]
    for test in study.tests:
        if test.a not in methods or test.b not in methods:
            continue
        informative = comparisons.get(f"{test.a}_vs_{test.b}", {}).get("informative")
        mark = " (UNINFORMATIVE)" if informative is False else ""
        ma, mb = methods[test.a], methods[test.b]
        b_by_run = dict(zip(mb["run_indices"], mb[test.per_run_key], strict=True))
        pairs = [
            (x, b_by_run[i])
            for i, x in zip(ma["run_indices"], ma[test.per_run_key], strict=True)
            if i in b_by_run
        ]
        res = paired_wilcoxon([x for x, _ in pairs], [y for _, y in pairs])
        lines.append(
            f"| {test.a} vs {test.b}{mark} | {test.label} | {res['n']} | "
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


def _diagnostics(summary: Mapping[str, Any]) -> list[str]:
    """How each method's runs behaved: λ crossing, filter consistency, divergence, aiding; and
    how often the compared costs chose differently."""
    methods = summary["methods"]
    lines = [
        "",
        "Diagnostics: λ crossing = median seconds after planning starts until the filter's "
        "bias uncertainty δ fell below λ (never: runs that did not cross); NEES averaged over "
        "runs and the planned part (consistent: 3 and 6, in the 95 % band of the run average); "
        "diverged = runs whose planned-part NEES exceeds the 99.9 % χ² quantile; aided = share "
        "of the planned part's measurement epochs (range epochs; camera frames in the arm study) "
        "with a landmark in reach (in view).",
        "",
        "| method | λ crossing [s] (never) | position NEES [band] | bias NEES [band] | "
        "diverged runs | aided |",
        "|---|---|---|---|---|---|",
    ]
    for name, m in methods.items():
        pos_band, bias_band = m.get("position_nees_band"), m.get("bias_nees_band")
        lines.append(
            f"| {name} | {_fmt(m.get('lambda_crossing_s'), 3)} "
            f"({_fmt(m.get('runs_never_crossing_lambda'))}) | "
            f"{_fmt(m.get('mean_position_nees'), 3)} {_band(pos_band)} | "
            f"{_fmt(m.get('mean_bias_nees'), 3)} {_band(bias_band)} | "
            f"{_fmt(m.get('diverged_runs'))} of {m.get('completed_runs')} | "
            f"{_fmt(m.get('aided_fraction'), 4)} |"
        )
    for pair, c in summary.get("comparisons", {}).items():
        if c.get("decisions_differ_fraction") is None:
            continue
        verdict = "informative" if c["informative"] else "UNINFORMATIVE"
        lines += [
            "",
            f"{pair.replace('_vs_', ' vs ')}: at {_fmt(c['decisions_differ_fraction'], 3)} of "
            f"{c['decisions']} greedy decisions the two costs would choose different candidates "
            f"({verdict}).",
        ]
    diverged = {n: m["diverged_runs"] for n, m in methods.items() if m.get("diverged_runs")}
    if diverged:
        lines += [
            "",
            "Diverged filters: "
            + ", ".join(
                f"{n}: {k} runs {methods[n]['diverged_run_indices']}" for n, k in diverged.items()
            )
            + "; a difference carried by these runs is the filter's, not the planner's.",
        ]
    return lines


def _segment_traces(summary: Mapping[str, Any]) -> list[str]:
    """The arm study's traces (median and quartiles over runs at the last segment) and when the
    bias uncertainty converged and how many features each frame saw (none for other studies)."""
    methods = {n: m for n, m in summary["methods"].items() if "per_segment_position_trace" in m}
    if not methods:
        return []
    lines = [
        "",
        "At the last segment, median [quartiles] over runs; λ crossing = median segment at which "
        "δ = sqrt(tr P_b) fell below λ; features = features in view per frame:",
        "",
        "| method | tr(P_r) [m^2] | tr(P_b) | λ crossing [segment] | features |",
        "|---|---|---|---|---|",
    ]
    for name, m in methods.items():
        cells = []
        for key in ("position_trace", "bias_trace"):
            q25, q75 = m[f"per_segment_{key}_q25"][-1], m[f"per_segment_{key}_q75"][-1]
            cells.append(f"{_fmt(m[f'final_{key}'], 3)} [{q25:.3g}, {q75:.3g}]")
        lines.append(
            f"| {name} | {cells[0]} | {cells[1]} | {_fmt(m.get('lambda_crossing_segment'))} | "
            f"{_fmt(m.get('mean_visible_features'), 3)} |"
        )
    return lines


def _band(band: Sequence[float] | None) -> str:
    return "" if not band else f"[{band[0]:.3g}, {band[1]:.3g}]"
