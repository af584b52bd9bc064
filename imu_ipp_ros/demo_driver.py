"""How the demo advances simulated time: one simulation step at a time, behind a barrier, at a pace.

:class:`Driver` steps the arm simulation of ``imu-ipp demo`` (:mod:`imu_ipp_ros.demo`) from the
executor's thread: a step waits until everything the previous one published was recorded and the
estimator has taken every IMU sample of it, and, while the planner plans, until the pace allows
(:data:`PACES`). :func:`run_on_executor` runs a function on the executor's thread from the main
thread. rclpy is imported only when a driver is made, so importing this module loads no ROS.
"""

from __future__ import annotations

import time
from typing import Any

from .core.errors import ConfigError
from .ros import topics

__all__ = ["PACES", "Driver", "run_on_executor"]


def run_on_executor(executor: Any, fn: Any, *args: Any) -> Any:
    """Run ``fn(*args)`` on the executor's thread (between two callbacks) and return its result."""
    task = executor.create_task(fn, *args)
    while not task.done():
        time.sleep(1e-4)
    if task.exception() is not None:
        raise task.exception()
    return task.result()


class Driver:
    """Steps the simulation at ``pace`` (:data:`PACES`); :meth:`tick` runs on the executor's thread.

    Each call of :meth:`tick` does at most one step, and only when the previous step's messages have
    all been recorded and the estimator has taken every IMU sample of it (a barrier: the recorder
    subscribes to everything, so they were delivered) and, while the planner plans, when the pace
    allows it; otherwise it returns at once. So the estimator sees the same samples however slow
    the machine is, and the recording and the estimate do not depend on its load. ``done``
    completes after ``steps`` steps and a drain: until the recorder holds every message the
    simulation published, at most
    ``_FINAL_DRAIN_TIMEOUT_S``.
    """

    def __init__(
        self,
        arm: Any,
        estimator: Any,
        planner: Any,
        recorder: Any,
        steps: int,
        dt: float,
        pace: str = "realtime",
    ) -> None:
        from rclpy.task import Future

        if pace not in PACES:
            raise ConfigError(f"pace must be one of {PACES}, got {pace!r}")
        self.arm, self.estimator, self.planner, self.recorder = arm, estimator, planner, recorder
        self.steps, self.dt, self.k, self.pace = steps, dt, 0, pace
        self.done: Future = Future()
        self._before: dict[str, int] = {}
        self._imu_before = 0  # IMU samples the estimator had taken before the last step
        self._published: dict[str, int] = {}  # per topic (the arm publishes only in a step)
        self._since = time.perf_counter()

    def _delivered(self) -> bool:
        counts, last = self.recorder.counts, self.arm.last_counts
        taken = self.estimator.imu_stats.received - self._imu_before
        return taken >= last.get(topics.IMU, 0) and all(
            counts.get(t, 0) - self._before.get(t, 0) >= n for t, n in last.items()
        )

    def tick(self) -> bool:
        """One step if the barrier allows; returns whether it stepped."""
        if self.done.done():
            return False
        waited = time.perf_counter() - self._since
        if self.planner.busy and (self.pace == "lockstep" or waited < self.dt):
            return False  # realtime: while a plan is computed, the arm moves at its real pace
        if not self._delivered() and waited < _BARRIER_TIMEOUT_S:
            return False
        if self.k >= self.steps:
            counts = self.recorder.counts
            recorded = all(counts.get(t, 0) >= n for t, n in self._published.items())
            if (recorded and waited > _DRAIN_S) or waited > _FINAL_DRAIN_TIMEOUT_S:
                self.done.set_result(True)
            return False
        self._before = dict(self.recorder.counts)
        self._imu_before = self.estimator.imu_stats.received
        self.arm.advance(self.dt)
        for t, n in self.arm.last_counts.items():
            self._published[t] = self._published.get(t, 0) + n
        self.k += 1
        self._since = time.perf_counter()
        return True


PACES = ("realtime", "lockstep")
"""How simulated time passes while the planner plans: ``realtime`` — at most as fast as wall time,
as a real arm keeps moving (a plan later than ``lead_time`` makes the arm wait at the end of its
stretch, as it would on the rig); ``lockstep`` — it stops until the plan is published, so the run
is the same on any machine (tests, ``bench_planner_latency``). Otherwise it runs as fast as the
nodes keep up."""
# A step whose messages have not all arrived by then goes ahead anyway: only a message lost on the
# way can keep them that long (DDS on this host, reliable, deep queues), never a slow machine.
_BARRIER_TIMEOUT_S = 10.0
_DRAIN_S = 0.2  # after the last step, let the last messages through before finishing
_FINAL_DRAIN_TIMEOUT_S = 30.0  # a message lost on the way must not hold the run forever
