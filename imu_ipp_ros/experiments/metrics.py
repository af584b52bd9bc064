"""Monte Carlo statistics of a study: RMSE over runs, per-run errors, and paired tests.

A run's record holds, on a common time grid ``t`` (K,) [s], the error norms
``position_error_m`` = ‖r̂ − r‖ [m], ``accel_bias_error`` = ‖b̂_f − b_f‖ [m/s^2] and
``gyro_bias_error`` = ‖b̂_w − b_w‖ [rad/s]. Over the runs of one method the RMSE at time t is
``sqrt(mean_runs ‖estimate − truth‖²)``; "final" is its value at the last sample, "mean" its average
over the planned part of the run (``t >= plan_start_s``; the prior exploration is common to all
methods).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from ..core.checks import Array
from ..core.errors import ExperimentError

__all__ = [
    "SERIES",
    "MethodSeries",
    "method_series",
    "method_summary",
    "paired_wilcoxon",
    "segment_summary",
]


SERIES = ("position_error_m", "accel_bias_error", "gyro_bias_error")
"""The error series every run record carries."""


@dataclass(frozen=True)
class MethodSeries:
    """The stacked error series of one method's runs, ordered by run index.

    Attributes:
        runs: run indices, (n,).
        t: common time grid, (K,) [s].
        plan_start_s: time planning starts (end of the prior exploration) [s].
        errors: series name → (n, K) error norms.
    """

    runs: tuple[int, ...]
    t: Array
    plan_start_s: float
    errors: Mapping[str, Array]

    def rmse(self, name: str) -> Array:
        """RMSE over runs at each time, (K,)."""
        return np.sqrt(np.mean(self.errors[name] ** 2, axis=0))

    def mean_std(self, name: str) -> tuple[Array, Array]:
        """Mean and standard deviation over runs of the error norm at each time, (K,) each."""
        values = self.errors[name]
        return values.mean(axis=0), values.std(axis=0)

    @property
    def planned(self) -> NDArray[np.bool_]:
        """Mask of the samples in the planned part of the run, (K,)."""
        return self.t >= self.plan_start_s - 1e-9


def method_series(records: Sequence[Mapping[str, Any]]) -> MethodSeries:
    """Stack one method's run records (any order) into a :class:`MethodSeries`.

    Raises:
        ExperimentError: when there are no records or their time grids differ.
    """
    if not records:
        raise ExperimentError("no completed runs to summarise")
    ordered = sorted(records, key=lambda r: int(r["run"]))
    t = np.asarray(ordered[0]["t"], dtype=np.float64)
    for rec in ordered:
        if len(rec["t"]) != t.size or not np.allclose(rec["t"], t):
            raise ExperimentError(
                f"run {rec['run']} of method {rec['method']!r} has a different time grid "
                f"({len(rec['t'])} samples) from run {ordered[0]['run']} ({t.size} samples)"
            )
    errors = {
        name: np.array([np.asarray(rec[name], dtype=np.float64) for rec in ordered])
        for name in SERIES
    }
    return MethodSeries(
        runs=tuple(int(r["run"]) for r in ordered),
        t=t,
        plan_start_s=float(ordered[0]["plan_start_s"]),
        errors=errors,
    )


def method_summary(series: MethodSeries) -> dict[str, Any]:
    """The ``summary.json`` entry of one method (schema in the module docstring)."""
    mask = series.planned
    out: dict[str, Any] = {"completed_runs": len(series.runs), "run_indices": list(series.runs)}
    for name, key in (
        ("position_error_m", "position_rmse_m"),
        ("accel_bias_error", "accel_bias_rmse"),
        ("gyro_bias_error", "gyro_bias_rmse"),
    ):
        rmse = series.rmse(name)
        out[f"final_{key}"] = float(rmse[-1])
        out[f"mean_{key}"] = float(rmse[mask].mean())
    out["per_run_final_position_error_m"] = series.errors["position_error_m"][:, -1].tolist()
    out["per_run_final_accel_bias_error"] = series.errors["accel_bias_error"][:, -1].tolist()
    out["per_run_final_gyro_bias_error"] = series.errors["gyro_bias_error"][:, -1].tolist()
    out["per_run_rms_position_error_m"] = _per_run_rms(series, "position_error_m").tolist()
    out["per_run_rms_accel_bias_error"] = _per_run_rms(series, "accel_bias_error").tolist()
    return out


def _per_run_rms(series: MethodSeries, name: str) -> Array:
    """Each run's RMS error over its planned part, (n,)."""
    values = series.errors[name][:, series.planned]
    return np.sqrt(np.mean(values**2, axis=1))


def segment_summary(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The arm study's per-segment entries of one method (records carry ``position_trace`` and
    ``bias_trace`` per segment, segment 0 being the start).

    * ``per_segment_position_trace``: the median over runs of the filter's ``tr(P_r)`` [m^2] at
      each segment (the paper's "localization trace"), with the quartiles
      (``..._q25``, ``..._q75``); ``final_position_trace`` its last value and
      ``per_run_final_position_trace`` each run's;
    * the same for ``tr(P_b)`` (``bias_trace``);
    * ``mean_visible_features``: features in view per frame, averaged over runs;
      ``lambda_crossing_segment``: the median segment at which ``δ`` fell below ``λ``.

    Raises:
        ExperimentError: when there are no records or their segment counts differ.
    """
    if not records:
        raise ExperimentError("no completed runs to summarise")
    ordered = sorted(records, key=lambda r: int(r["run"]))
    out: dict[str, Any] = {}
    for name in ("position_trace", "bias_trace"):
        lengths = {len(r[name]) for r in ordered}
        if len(lengths) != 1:
            raise ExperimentError(f"runs record different numbers of segments: {sorted(lengths)}")
        values = np.array([r[name] for r in ordered], dtype=np.float64)
        q25, median, q75 = np.quantile(values, [0.25, 0.5, 0.75], axis=0)
        out[f"per_segment_{name}"] = median.tolist()
        out[f"per_segment_{name}_q25"] = q25.tolist()
        out[f"per_segment_{name}_q75"] = q75.tolist()
        out[f"final_{name}"] = float(median[-1])
        out[f"per_run_final_{name}"] = values[:, -1].tolist()
    visible = [r["mean_visible_features"] for r in ordered if r.get("mean_visible_features")]
    out["mean_visible_features"] = float(np.mean(visible)) if visible else None
    crossings = [r.get("lambda_crossing_segment") for r in ordered]
    finite = np.array([np.inf if c is None else float(c) for c in crossings])
    median_crossing = float(np.median(finite)) if finite.size else np.inf
    out["lambda_crossing_segment"] = median_crossing if np.isfinite(median_crossing) else None
    out["per_run_lambda_crossing_segment"] = crossings
    return out


def paired_wilcoxon(a: Sequence[float], b: Sequence[float]) -> dict[str, Any]:
    """Paired two-sided Wilcoxon signed-rank test of ``a`` against ``b`` (run i against run i).

    Returns:
        ``{"n", "statistic", "p_value", "median_difference"}``; ``statistic`` and ``p_value`` are
        ``None`` when the test is undefined (fewer than two pairs, or all differences zero).
    """
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    if x.shape != y.shape:
        raise ExperimentError(f"paired test needs equal run counts, got {x.size} and {y.size}")
    diff = x - y
    out: dict[str, Any] = {
        "n": int(x.size),
        "statistic": None,
        "p_value": None,
        "median_difference": float(np.median(diff)) if diff.size else None,
    }
    if x.size < 2 or not np.any(diff != 0):
        return out
    result = stats.wilcoxon(x, y, alternative="two-sided")
    statistic, p_value = float(result.statistic), float(result.pvalue)
    if math.isfinite(statistic) and math.isfinite(p_value):
        out["statistic"], out["p_value"] = statistic, p_value
    return out
