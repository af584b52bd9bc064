"""How differently two compared methods behave: per-decision cost comparison and the λ crossing.

Two planners that pick the same motion cannot be told apart by any number of runs. For a study
whose methods differ only in their cost (adaptive vs position trace), every greedy decision is
scored with *both* costs on the *same* candidates (:class:`DecisionRecorder`), so each run says at
how many of its decisions the two costs would have chosen differently; over a study that is the
comparison's ``decisions_differ_fraction`` (:func:`decisions_differ_fraction`). After the bias
uncertainty ``δ`` falls below ``λ`` the adaptive trace *is* the position trace, so the other number
that says how long the methods differ is when ``δ`` crosses ``λ`` (:func:`lambda_crossing_s`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.checks import Array
from ..core.errors import ExperimentError
from ..core.planning.belief import Edge, EdgeModel, NodeData
from ..core.planning.cost import CostConfig, edge_cost
from ..core.planning.validity import EdgeVerdict
from ..core.trajectories.trajectory import Trajectory
from .consistency import diverged, nees_band

__all__ = [
    "UNINFORMATIVE_BELOW",
    "DecisionLog",
    "DecisionRecorder",
    "choices",
    "decisions_differ_fraction",
    "lambda_crossing_s",
    "median_crossing_s",
    "method_diagnostics",
]

UNINFORMATIVE_BELOW = 0.5
"""A comparison whose costs choose differently at fewer than this share of the decisions acts the
same for most of the run: its outcome says nothing about the costs (``table.md`` marks it)."""


def choices(P_start: ArrayLike, P_ends: ArrayLike, costs: Sequence[CostConfig]) -> list[int]:
    """The candidate each cost would choose: the index of the cheapest end covariance per cost.

    Args:
        P_start: the covariance every candidate starts from, (21, 21).
        P_ends: the candidates' end covariances, (K, 21, 21), K ≥ 1.
        costs: the cost configurations to compare.

    Returns:
        one candidate index per cost (the first of equal costs, as the greedy planner takes it).

    Raises:
        ExperimentError: when there is no candidate.
    """
    ends = np.asarray(P_ends, dtype=np.float64)
    if ends.ndim != 3 or ends.shape[0] < 1:
        raise ExperimentError(
            f"P_ends must hold at least one (21, 21) covariance, got shape {ends.shape}"
        )
    return [int(np.argmin(edge_cost(P_start, ends, cost))) for cost in costs]


@dataclass
class DecisionLog:
    """Which candidate each compared cost chose, decision by decision.

    Attributes:
        costs: the compared costs by name (e.g. ``{"adaptive": ..., "position": ...}``).
        times: start time of each recorded decision [s].
        picks: per decision, the candidate each cost chose (in the order of ``costs``).
    """

    costs: Mapping[str, CostConfig]
    times: list[float] = field(default_factory=list)
    picks: list[list[int]] = field(default_factory=list)

    def add(self, t: float, P_start: Array, P_ends: Array) -> None:
        """Record the decision at ``t`` among candidates ending in ``P_ends`` (K, 21, 21)."""
        self.picks.append(choices(P_start, P_ends, list(self.costs.values())))
        self.times.append(float(t))

    def record(self) -> dict[str, Any]:
        """The decisions as plain data for a run record: count, how many differ, and when."""
        differ = [len(set(p)) > 1 for p in self.picks]
        return {
            "costs": list(self.costs),
            "count": len(self.picks),
            "differ": int(sum(differ)),
            "t": self.times,
            "differs": differ,
        }


@dataclass
class DecisionRecorder:
    """An :class:`EdgeModel` that also scores every greedy decision with the logged costs.

    It forwards each call to ``model``. A call with a single start node is one greedy decision
    (:func:`~imu_ipp_ros.core.planning.greedy.plan_greedy` evaluates its ``K`` candidates from the
    current node in one call); for it the accepted candidates go to ``log``. What the planner
    does is unchanged.

    Attributes:
        model: the planner's edge model.
        log: where the decisions are recorded.
    """

    model: EdgeModel
    log: DecisionLog

    @property
    def filter_steps(self) -> int:
        """The wrapped model's forecast step count."""
        return self.model.filter_steps

    @filter_steps.setter
    def filter_steps(self, value: int) -> None:
        self.model.filter_steps = value

    def edges(
        self,
        starts: Sequence[NodeData],
        goal_p: Array,
        goal_R: Array,
        trajectories: Sequence[Trajectory | None] | None = None,
        verdicts: Sequence[EdgeVerdict | None] | None = None,
    ) -> list[Edge | str]:
        """The wrapped model's edges; a single-start call is recorded as a decision."""
        results = self.model.edges(starts, goal_p, goal_R, trajectories, verdicts)
        first = starts[0] if starts else None
        if first is not None and first.P is not None and all(s is first for s in starts):
            ends = [r.P_end for r in results if isinstance(r, Edge) and r.P_end is not None]
            if ends:
                self.log.add(first.state.t, first.P, np.stack(ends))
        return results


def decisions_differ_fraction(records: Sequence[Mapping[str, Any]]) -> float | None:
    """The share of all recorded decisions at which the compared costs chose differently.

    Args:
        records: run records; those with a ``decisions`` entry (:meth:`DecisionLog.record`)
            count, pooled over runs and methods.

    Returns:
        the fraction in [0, 1], or ``None`` when no decision was recorded.
    """
    count = differ = 0
    for rec in records:
        entry = rec.get("decisions")
        if entry:
            count += int(entry["count"])
            differ += int(entry["differ"])
    return differ / count if count else None


def lambda_crossing_s(
    t: ArrayLike, delta: ArrayLike, threshold: float, plan_start_s: float
) -> float | None:
    """Time from the start of planning until the bias uncertainty ``δ`` first falls below ``λ``.

    Args:
        t: times of the ``δ`` samples, increasing, (N,) [s].
        delta: ``δ`` of the run's filter at those times, (N,) (unit of ``λ``).
        threshold: ``λ`` (``cost.threshold``), > 0.
        plan_start_s: when planning starts [s].

    Returns:
        seconds after ``plan_start_s`` (0 when ``δ < λ`` already then), or ``None`` when ``δ``
        never falls below ``λ`` in the samples.

    Raises:
        ExperimentError: for series of different lengths or ``λ`` not > 0.
    """
    times = np.asarray(t, dtype=np.float64).reshape(-1)
    values = np.asarray(delta, dtype=np.float64).reshape(-1)
    if times.shape != values.shape:
        raise ExperimentError(
            f"t and delta must have the same length, got {times.size} and {values.size}"
        )
    if not (np.isfinite(threshold) and threshold > 0):
        raise ExperimentError(f"the threshold λ must be finite and > 0, got {threshold}")
    below = np.flatnonzero((times >= plan_start_s - 1e-9) & (values < threshold))
    if below.size == 0:
        return None
    return max(0.0, float(times[below[0]] - plan_start_s))


def median_crossing_s(crossings: Sequence[float | None]) -> float | None:
    """Median of per-run crossing times, a run that never crossed counting as later than any.

    Returns:
        the median [s], or ``None`` when it falls on runs that never crossed (or there are none).
    """
    if not crossings:
        return None
    values = np.array([np.inf if c is None else float(c) for c in crossings])
    median = float(np.median(values))
    return median if np.isfinite(median) else None


def method_diagnostics(records: Sequence[Mapping[str, Any]], plan_start_s: float) -> dict[str, Any]:
    """The diagnostics of one method's runs for ``summary.json`` (keys absent from old records are
    skipped).

    * ``lambda_crossing_s``: median over runs of the seconds from the start of planning until the
      filter's ``δ`` fell below ``λ`` (:func:`median_crossing_s`), with the per-run values and the
      count of runs that never crossed;
    * ``mean_position_nees``, ``mean_bias_nees``: the NEES averaged over runs at each recorded time,
      then over the planned part (χ² means: 3 and 6), with the 95 % band of the run average
      (:func:`.consistency.nees_band`);
    * ``diverged_runs``: runs whose planned-part NEES of either block says the filter diverged
      (:func:`.consistency.diverged`) or whose filter's covariance was no longer positive definite
      (a refused range update, ``failed_updates``, or a plan from the repaired covariance,
      ``repaired_plans``), with their indices;
    * ``aided_fraction``: mean share of the planned part's range epochs with a landmark in reach.
    """
    ordered = sorted(records, key=lambda r: int(r["run"]))
    out: dict[str, Any] = {}
    if ordered and all("lambda_crossing_s" in r for r in ordered):
        crossings = [r["lambda_crossing_s"] for r in ordered]
        out["lambda_crossing_s"] = median_crossing_s(crossings)
        out["per_run_lambda_crossing_s"] = crossings
        out["runs_never_crossing_lambda"] = sum(c is None for c in crossings)
    if ordered and all("position_nees" in r for r in ordered):
        t = np.asarray(ordered[0]["t"], dtype=np.float64)
        planned = t >= plan_start_s - 1e-9
        blocks = (("position", 3), ("bias", 6))
        diverged_runs = []
        for rec in ordered:
            broken = rec.get("failed_updates", 0) + rec.get("repaired_plans", 0) > 0
            if broken or any(
                diverged(np.asarray(rec[f"{name}_nees"], dtype=np.float64)[planned], dof)
                for name, dof in blocks
            ):
                diverged_runs.append(int(rec["run"]))
        for name, dof in blocks:
            values = np.array([r[f"{name}_nees"] for r in ordered], dtype=np.float64)
            out[f"mean_{name}_nees"] = float(values[:, planned].mean(axis=0).mean())
            out[f"{name}_nees_band"] = list(nees_band(dof, len(ordered)))
        out["diverged_runs"] = len(diverged_runs)
        out["diverged_run_indices"] = diverged_runs
    aided = [r["aided_fraction"] for r in ordered if r.get("aided_fraction") is not None]
    if aided:
        out["aided_fraction"] = float(np.mean(aided))
    return out
