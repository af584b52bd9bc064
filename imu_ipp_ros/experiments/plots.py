"""The studies' figures (one PNG per figure of the paper), drawn with matplotlib's Agg backend.

* ``localization_error``: ‖r̂ − r‖ over time, mean ± std over runs, per method (paper Fig.
  robot_pose_error_bounds).
* ``bias_error``: ‖b̂_f − b_f‖ and ‖b̂_ω − b_ω‖ over time, mean ± std (Figs. bias_error_bounds,
  rrt_vs_greedy_bias_error).
* ``acceleration_profiles``: the kinematic acceleration of run 0 per axis, GP against minimum snap
  (Fig. acc_3_axes_comparison).
* ``nees``: the NEES of the position and bias blocks averaged over runs, per method, with the 95 %
  χ² band of a consistent filter's run average (not in the paper; :mod:`.consistency`).
* ``position_trace``: the arm study's ``tr(P_r)`` (and ``tr(P_b)``) against the segment index,
  median and quartiles over runs, per method (Fig. localization_trace).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import ExperimentError
from .consistency import nees_band
from .metrics import MethodSeries

__all__ = ["FIGURE_FILES", "write_figures"]

FIGURE_FILES = {
    "localization_error": "fig_localization_error.png",
    "bias_error": "fig_bias_error.png",
    "acceleration_profiles": "fig_acceleration_profiles.png",
    "nees": "fig_nees.png",
    "position_trace": "fig_position_trace.png",
}
"""Figure name → PNG file name in the study's output folder."""

# The acceleration figure shows this much of the planned part [s], so segments stay readable.
_PROFILE_WINDOW_S = 60.0


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _band(ax: Any, series: MethodSeries, name: str, label: str) -> None:
    mean, std = series.mean_std(name)
    (line,) = ax.plot(series.t, mean, label=f"{label} (n={len(series.runs)})")
    # Error norms are >= 0: the band is clipped there.
    low = np.clip(mean - std, 0.0, None)
    ax.fill_between(series.t, low, mean + std, color=line.get_color(), alpha=0.2)
    ax.axvline(series.plan_start_s, color="0.5", lw=0.8, ls=":")


def _localization(path: Path, series: Mapping[str, MethodSeries], title: str) -> None:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for method, s in series.items():
        _band(ax, s, "position_error_m", method)
    ax.set_xlabel("time [s] (dotted: end of the prior exploration)")
    ax.set_ylabel("localization error ‖r̂ − r‖ [m]")
    ax.set_title(title, fontsize=10)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _bias(path: Path, series: Mapping[str, MethodSeries], title: str) -> None:
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for method, s in series.items():
        _band(axes[0], s, "accel_bias_error", method)
        _band(axes[1], s, "gyro_bias_error", method)
    axes[0].set_ylabel("accel bias error [m/s²]")
    axes[1].set_ylabel("gyro bias error [rad/s]")
    axes[1].set_xlabel("time [s] (dotted: end of the prior exploration)")
    axes[0].set_title(title, fontsize=10)
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _profiles(path: Path, records: Sequence[Mapping[str, Any]], plan_start_s: float) -> None:
    plt = _pyplot()
    profiles = [r for r in records if int(r["run"]) == 0 and "accel_profile" in r]
    if not profiles:
        raise ExperimentError("no acceleration profile of run 0 to plot (run 0 did not finish)")
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), sharey=True)
    for i, rec in enumerate(profiles):
        t = np.asarray(rec["accel_profile"]["t"])
        a = np.asarray(rec["accel_profile"]["a"])
        keep = (t >= plan_start_s) & (t <= plan_start_s + _PROFILE_WINDOW_S)
        for axis, ax in enumerate(axes):
            style = "-" if i == 0 else "--"
            ax.plot(t[keep], a[keep, axis], style, label=rec["method"], lw=1.0)
    for axis, ax in enumerate(axes):
        ax.set_title(f"acceleration on {'xyz'[axis]} (run 0)")
        ax.set_xlabel("time [s]")
    axes[0].set_ylabel("kinematic acceleration [m/s²]")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _nees(path: Path, records: Sequence[Mapping[str, Any]], methods: Sequence[str]) -> None:
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    plan_start = None
    for method in methods:
        mine = [r for r in records if r["method"] == method and "position_nees" in r]
        if not mine:
            continue
        t = np.asarray(mine[0]["t"])
        plan_start = float(mine[0]["plan_start_s"])
        for ax, (name, dof) in zip(axes, (("position", 3), ("bias", 6)), strict=True):
            mean = np.array([r[f"{name}_nees"] for r in mine], dtype=np.float64).mean(axis=0)
            (line,) = ax.plot(t, mean, label=f"{method} (n={len(mine)})", lw=1.0)
            lo, hi = nees_band(dof, len(mine))
            ax.axhspan(lo, hi, color=line.get_color(), alpha=0.12)
    for ax, (name, dof) in zip(axes, (("position", 3), ("bias", 6)), strict=True):
        ax.set_yscale("log")
        ax.set_ylabel(f"{name} NEES (consistent: {dof})")
        if plan_start is not None:
            ax.axvline(plan_start, color="0.5", lw=0.8, ls=":")
    axes[1].set_xlabel("time [s] (dotted: end of the prior; bands: 95 % χ² of the run average)")
    axes[0].set_title("Filter consistency: NEES averaged over runs", fontsize=10)
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _segment_traces(
    path: Path, records: Sequence[Mapping[str, Any]], methods: Sequence[str]
) -> None:
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for method in methods:
        mine = [r for r in records if r["method"] == method and "position_trace" in r]
        if not mine:
            continue
        segment = np.asarray(mine[0]["t"])
        for ax, key in zip(axes, ("position_trace", "bias_trace"), strict=True):
            values = np.array([r[key] for r in mine], dtype=np.float64)
            q25, median, q75 = np.quantile(values, [0.25, 0.5, 0.75], axis=0)
            style = "-" if method.endswith("_gp") else "--"
            (line,) = ax.plot(segment, median, style, label=f"{method} (n={len(mine)})")
            ax.fill_between(segment, q25, q75, color=line.get_color(), alpha=0.15)
    axes[0].set_ylabel("localization trace tr(P_r) [m²]")
    axes[1].set_ylabel("bias trace tr(P_b)")
    axes[1].set_xlabel("segment (median over runs; band: quartiles)")
    for ax in axes:
        ax.set_yscale("log")
    axes[0].set_title("Localization trace vs segment (UR5 + camera, simulated)", fontsize=10)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_figures(
    out_dir: Path,
    figures: Sequence[str],
    series: Mapping[str, MethodSeries],
    records: Sequence[Mapping[str, Any]],
    title: str,
) -> list[Path]:
    """Write the named figures of a study into ``out_dir`` and return their paths.

    Raises:
        ExperimentError: for an unknown figure name or no data.
    """
    if not series:
        raise ExperimentError("no completed runs to plot")
    paths = []
    for name in figures:
        if name not in FIGURE_FILES:
            raise ExperimentError(f"unknown figure {name!r}; valid figures: {list(FIGURE_FILES)}")
        path = out_dir / FIGURE_FILES[name]
        if name == "localization_error":
            _localization(path, series, title)
        elif name == "bias_error":
            _bias(path, series, title)
        elif name == "nees":
            _nees(path, records, list(series))
        elif name == "position_trace":
            _segment_traces(path, records, list(series))
        else:
            _profiles(path, records, next(iter(series.values())).plan_start_s)
        paths.append(path)
    return paths
