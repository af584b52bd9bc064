"""What ``imu-ipp demo`` shows while it runs: a progress bar over simulated time.

The bar (tqdm, as the studies use) advances with the simulation clock and carries the number of
published stretches, the last planning latency (estimate received -> trajectory published, wall
time) and the estimator's current ``tr(P_b)``. With ``verbose`` every published stretch also
gets one line above the bar. :func:`loop_snapshot` reads the nodes' state; call it on the
executor's thread (between two callbacks), as the demo does.
"""

from __future__ import annotations

import dataclasses
import sys
from typing import Any, TextIO

import numpy as np
from tqdm import tqdm

from .core.estimation.state import BIAS

__all__ = ["DemoProgress", "LoopSnapshot", "StretchInfo", "loop_snapshot"]


@dataclasses.dataclass(frozen=True)
class StretchInfo:
    """One published stretch.

    Attributes:
        t_start: Simulated time its motion starts [s].
        duration: Planned duration [s].
        planning_s: Wall time of the plan [s].
        latency_s: Wall time from the estimate it started from to publication [s].
    """

    t_start: float
    duration: float
    planning_s: float
    latency_s: float


@dataclasses.dataclass(frozen=True)
class LoopSnapshot:
    """The closed loop at one moment: simulated time [s], stretches so far, current ``tr(P_b)``
    [(m/s^2)^2 + (rad/s)^2] (NaN before the estimator is initialised)."""

    t: float
    stretches: tuple[StretchInfo, ...]
    bias_trace: float


def loop_snapshot(arm: Any, estimator: Any, planner: Any) -> LoopSnapshot:
    """Read the demo's nodes (``ArmSimNode``, ``EstimatorNode``, ``PlannerNode``)."""
    P = None if estimator.filter is None else estimator.filter.P
    stretches = tuple(
        StretchInfo(float(s.motion.t[0]), s.plan.trajectory.duration, s.planning_s, lat)
        for s, lat in zip(planner.stretches, planner.latencies, strict=False)
    )
    trace = float(np.trace(P[BIAS, BIAS])) if P is not None else float("nan")
    return LoopSnapshot(float(arm.t), stretches, trace)


class DemoProgress:
    """The bar (module docstring).

    Args:
        duration: Simulated seconds of the run.
        verbose: One line per published stretch.
        file: Where to write (standard error when ``None``).
    """

    def __init__(self, duration: float, *, verbose: bool = False, file: TextIO | None = None):
        self.verbose = verbose
        self.file = sys.stderr if file is None else file
        self._shown = 0
        self._bar = tqdm(
            total=float(duration),
            desc="closed loop",
            unit="s",
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.0f} s simulated "
            "[{elapsed}<{remaining}{postfix}]",
            file=self.file,
            mininterval=0.5,
            dynamic_ncols=True,
        )

    def update(self, snap: LoopSnapshot) -> None:
        """Advance to ``snap.t``; in verbose mode, a line for each stretch not yet shown."""
        for k in range(self._shown, len(snap.stretches)):
            if self.verbose:
                self._bar.write(stretch_line(k + 1, snap.stretches[k], snap.bias_trace), self.file)
        self._shown = len(snap.stretches)
        postfix = f"stretches {len(snap.stretches)}"
        if snap.stretches:
            postfix += f", last latency {snap.stretches[-1].latency_s:.2f} s"
        if np.isfinite(snap.bias_trace):
            postfix += f", tr(P_b) {snap.bias_trace:.2e}"
        self._bar.set_postfix_str(postfix, refresh=False)
        self._bar.update(min(snap.t, self._bar.total) - self._bar.n)

    def close(self) -> None:
        """End the bar (its last state stays on screen)."""
        self._bar.close()


def stretch_line(index: int, s: StretchInfo, bias_trace: float) -> str:
    """The verbose line of the ``index``-th published stretch."""
    return (
        f"stretch {index}: starts at t = {s.t_start:.2f} s, {s.duration:.1f} s long, planned in "
        f"{s.planning_s:.2f} s (estimate -> published {s.latency_s:.2f} s), "
        f"tr(P_b) now {bias_trace:.3g}"
    )
