"""Receding-horizon execution: plan the next stretch from the latest estimate while this one runs.

The arm executes a *committed* joint motion (absolute times). Once less than ``lead_time`` of it is
left, the next stretch is planned:

1. **Where it starts.** At the end of the committed motion (every stretch ends at rest: the
   connectors end each edge with zero velocity and acceleration), at its last configuration ``q0``
   and the IMU pose ``fk(q0)``, at time ``t0 = t_end``. With nothing committed (an idle arm, or a
   plan that came too late), at the current joint state, now.
2. **From which belief.** The latest estimate ``P(t_est)`` (paper §Covariance Propagation: "the
   posterior covariance is initially obtained by the chosen estimation framework") forecast along
   the rest of the committed motion, ``t_est → t0``, with the same forecaster the planner uses, so
   the stretch is scored from the belief it will actually start with.
3. **Plan and convert.** The planner (belief RRT* or greedy) plans from that node; its SE(3)
   trajectory becomes a joint motion by IK (``core.arm.joint_trajectory``).
4. **Stitch.** The published motion is the committed one from *now* (its interpolated state, then
   its remaining waypoints) followed by the new stretch. Its first point is where the arm is, and the
   arm never stops between stretches as long as planning takes less than ``lead_time``. A stretch
   that comes late (the committed motion ended meanwhile, the arm is at rest at ``q0``) is shifted to
   start now.
5. **Gate.** :func:`~imu_ipp_ros.core.arm.joint_motion.check_motion` checks the stitched motion
   independently (limits and collisions at and between waypoints) and that it starts at the current
   configuration; a motion that fails is never committed.

Nothing here imports ROS: :class:`RecedingPlanner` is called by ``ros/planner_node.py`` and by tests.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..arm.joint_motion import JointMotion, KinematicArm, check_motion, imu_motion
from ..checks import Array
from ..errors import ConfigError, InputError, PlanningError
from ..trajectories.trajectory import KinematicState, Trajectory
from .belief import NodeData, check_belief_covariance
from .result import PlanResult

__all__ = [
    "RecedingConfig",
    "RecedingPlanner",
    "SafetyLimits",
    "Stretch",
    "StretchStart",
]

PlanFn = Callable[[NodeData, np.random.Generator], PlanResult]
"""``(start node, rng) -> PlanResult``: a belief RRT* or greedy planner bound to its edge model."""

ConvertFn = Callable[[Trajectory, Array], JointMotion]
"""``(SE(3) trajectory, q_start) -> JointMotion`` with the trajectory's absolute times."""

PropagateFn = Callable[[Array, Trajectory], Array]
"""``(P (21, 21), trajectory) -> P`` at the trajectory's end (a one-trajectory forecast)."""


@dataclass(frozen=True)
class RecedingConfig:
    """When to plan and how strictly to stitch.

    Attributes:
        lead_time: Plan the next stretch once the committed motion has less than this left [s];
            > 0. Planning must finish within it for the arm never to stop.
        start_tolerance: Largest difference between the first point of a published motion and the
            current joint state [rad]; > 0.
        forecast_rate_hz: Sample rate of the committed motion's IMU trajectory used to forecast the
            belief to the next stretch's start [Hz]; > 0 (the planner's 20 Hz).
        dense_dt: Step of the final safety check between waypoints [s]; > 0 (the driver's 125 Hz).
    """

    lead_time: float = 3.0
    start_tolerance: float = 0.05
    forecast_rate_hz: float = 20.0
    dense_dt: float = 0.008

    def __post_init__(self) -> None:
        for name, unit in (
            ("lead_time", "[s]"),
            ("start_tolerance", "[rad]"),
            ("forecast_rate_hz", "[Hz]"),
            ("dense_dt", "[s]"),
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
                raise ConfigError(
                    f"receding.{name} must be a finite number > 0 {unit}, got {value!r}"
                )


@dataclass(frozen=True)
class SafetyLimits:
    """What the final gate checks against (the arm's limits, independent of the planner's checks).

    Attributes:
        lower, upper: Joint position limits, (J,) [rad].
        velocity: Joint speed limits, (J,) [rad/s].
        acceleration: Joint acceleration limits, (J,) [rad/s^2].
        in_collision: ``q -> bool`` (self and environment), or ``None`` to skip.
    """

    lower: Array
    upper: Array
    velocity: Array
    acceleration: Array
    in_collision: Callable[[Array], bool] | None = None


@dataclass(frozen=True)
class StretchStart:
    """Where and from which belief the next stretch starts.

    Attributes:
        t0: Start time [s].
        q0: Arm configuration at ``t0``, (J,) [rad].
        state: IMU kinematic state at ``t0`` (at rest).
        P0: Covariance at ``t0`` (the estimate forecast along the committed motion), (21, 21).
        generation: The committed motion this start belongs to (a stale plan is refused).
        idle: Whether the arm was idle (nothing committed to stitch to).
    """

    t0: float
    q0: Array
    state: KinematicState
    P0: Array
    generation: int
    idle: bool


@dataclass(frozen=True)
class Stretch:
    """A planned, stitched, checked motion ready to publish.

    Attributes:
        motion: The motion to publish (absolute times, first point = now).
        plan: The planner's result for the new stretch.
        start: Where the stretch started.
        planning_s: Wall time from the request to the checked motion [s].
    """

    motion: JointMotion
    plan: PlanResult
    start: StretchStart
    planning_s: float


_MAX_JOINT_STATE_LAG = 0.25
"""[s] A joint state older than this (31 ticks of the UR driver's 125 Hz) is compared with the
motion's first point, not with the committed motion at its stamp."""


class RecedingPlanner:
    """Plans stretches and stitches them onto the committed motion (see the module docstring).

    Args:
        arm: Kinematics of the IMU frame (``fk``, ``jacobian``, ``acceleration_drift``).
        plan: The planner, ``(start node, rng) -> PlanResult``.
        convert: SE(3) trajectory -> joint motion (IK, the arm's checks).
        propagate: Belief forecast along a trajectory (``None``: the estimate is used unchanged).
        limits: What the final gate checks.
        config: Timing and tolerances.
    """

    def __init__(
        self,
        arm: KinematicArm,
        plan: PlanFn,
        convert: ConvertFn,
        propagate: PropagateFn | None,
        limits: SafetyLimits,
        config: RecedingConfig | None = None,
    ) -> None:
        self.arm = arm
        self.plan_fn = plan
        self.convert = convert
        self.propagate = propagate
        self.limits = limits
        self.config = RecedingConfig() if config is None else config
        self.committed: JointMotion | None = None
        self.generation = 0
        self.segments = 0

    # -- when -------------------------------------------------------------------------------
    def due(self, now: float) -> bool:
        """Whether the next stretch should be planned at time ``now`` [s]."""
        return self.committed is None or self.committed.t_end - now <= self.config.lead_time

    def executing(self, now: float) -> bool:
        """Whether the committed motion is still running at ``now`` [s]."""
        return self.committed is not None and self.committed.t_end > now

    # -- where from -------------------------------------------------------------------------
    def start(self, now: float, q_now: ArrayLike, t_est: float, P_est: ArrayLike) -> StretchStart:
        """The start of the next stretch (step 1 and 2 of the module docstring).

        Args:
            now: Current time [s].
            q_now: Current joint state, (J,) [rad].
            t_est: Stamp of the estimate [s].
            P_est: The estimate's 21×21 covariance.

        Raises:
            PlanningError: a non-finite, asymmetric or indefinite covariance.
        """
        P = np.array(check_belief_covariance(P_est, "estimate covariance"))
        if self.executing(now):
            assert self.committed is not None
            q0 = self.committed.q[-1].copy()
            t0 = self.committed.t_end
            rest = self._remainder(max(t_est, self.committed.t_start), t0)
            if rest is not None and self.propagate is not None:
                P = np.array(
                    check_belief_covariance(self.propagate(P, rest), "forecast covariance")
                )
            idle = False
        else:
            q0 = np.array(q_now, dtype=np.float64)
            if q0.shape != (self.limits.lower.size,) or not np.all(np.isfinite(q0)):
                raise InputError(f"joint state must be {self.limits.lower.size} finite angles")
            t0, idle = float(now), True
        T = self.arm.fk(q0)
        state = KinematicState.at_rest(T[:3, 3], T[:3, :3], t0)
        return StretchStart(t0, q0, state, P, self.generation, idle)

    def _remainder(self, t_from: float, t_to: float) -> Trajectory | None:
        """The committed motion's IMU trajectory on ``[t_from, t_to]`` at ``forecast_rate_hz``."""

        assert self.committed is not None
        n = int(np.floor((t_to - t_from) * self.config.forecast_rate_hz))
        if n < 1:
            return None
        times = np.linspace(t_from, t_to, n + 1)
        return imu_motion(self.arm, self.committed, times)

    # -- plan, stitch, check ----------------------------------------------------------------
    def plan(self, start: StretchStart, rng: np.random.Generator) -> tuple[PlanResult, JointMotion]:
        """Plan the stretch from ``start`` and convert it to a joint motion (step 3).

        Raises:
            PlanningError, KinematicsError: from the planner or the conversion.
        """
        plan = self.plan_fn(NodeData(start.state, start.P0, start.q0), rng)
        stretch = self.convert(plan.trajectory, start.q0)
        if abs(stretch.t_start - start.t0) > 1e-6:
            raise PlanningError(
                f"the converted stretch starts at {stretch.t_start:.6f} s, not at the planned "
                f"start {start.t0:.6f} s"
            )
        return plan, stretch

    def stitch(
        self,
        start: StretchStart,
        stretch: JointMotion,
        now: float,
        q_now: ArrayLike,
        q_time: float | None = None,
    ) -> JointMotion:
        """The motion to publish at ``now`` and its safety check (steps 4 and 5).

        Raises:
            PlanningError: the plan is stale (the committed motion changed since ``start``), or
                the stitched motion fails the safety check or does not start at ``q_now``.
        """
        if start.generation != self.generation:
            raise PlanningError(
                f"stale plan: planned for committed motion {start.generation}, now "
                f"{self.generation}"
            )
        if start.t0 > now and self.committed is not None and not start.idle:
            motion = self.committed.after(now).then(stretch)
        else:
            motion = stretch.shifted(now - start.t0)
        self.check(motion, q_now, q_time)
        return motion

    def _expected_q(self, motion: JointMotion, q_time: float | None) -> Array:
        """Where the arm should be at the joint state's stamp ``q_time``: on the committed motion
        while that runs (a joint state is a few ms old, and at π rad/s 16 ms are 0.05 rad), else
        at ``motion``'s first point."""
        c = self.committed
        if q_time is None or c is None or not (c.t_start <= q_time < motion.t_start):
            return motion.q[0]
        if motion.t_start - q_time > _MAX_JOINT_STATE_LAG:
            return motion.q[0]  # a stalled joint-state stream proves nothing about the arm now
        return c.evaluate([min(q_time, c.t_end)])[0][0]

    def check(self, motion: JointMotion, q_now: ArrayLike, q_time: float | None = None) -> None:
        """The final, independent gate: starts at the arm's joint state and passes
        :func:`check_motion`.

        Args:
            motion: The motion about to be published.
            q_now: The latest joint state [rad].
            q_time: Its stamp [s]; when it predates ``motion`` and the committed motion runs,
                ``q_now`` is compared with the committed motion at that stamp.

        Raises:
            PlanningError: naming the violation.
        """
        L = self.limits
        expected = self._expected_q(motion, q_time)
        offset = float(np.max(np.abs(expected - np.asarray(q_now, dtype=np.float64))))
        if offset > self.config.start_tolerance:
            raise PlanningError(
                f"unsafe trajectory: it starts {offset:.3g} rad away from the current joint state "
                f"(tolerance {self.config.start_tolerance:g} rad)"
            )
        problem = check_motion(
            motion,
            L.lower,
            L.upper,
            L.velocity,
            L.acceleration,
            L.in_collision,
            dense_dt=self.config.dense_dt,
        )
        if problem is not None:
            raise PlanningError(f"unsafe trajectory: {problem}")

    def release(
        self, stretch: Stretch, now: float, q_now: ArrayLike, q_time: float | None = None
    ) -> JointMotion:
        """The stretch's motion re-timed for publication at ``now`` [s], after the final gate.

        Planning took a while since :meth:`stitch`: if the committed motion still runs, the
        published motion continues from where the arm is now (``motion.after(now)``); if the arm
        already waits at rest at the stretch's start, the stretch is shifted to start now.

        Raises:
            PlanningError: from :meth:`check` (the motion is then not to be published).
        """
        m = stretch.motion
        if now > m.t_start and self.executing(now):
            m = m.after(now)
        elif now > stretch.start.t0:
            m = m.after(stretch.start.t0).shifted(now - stretch.start.t0)
        self.check(m, q_now, q_time)
        return m

    def commit(self, motion: JointMotion) -> None:
        """Record ``motion`` as published: the next stretch stitches onto it."""
        self.committed = motion
        self.generation += 1
        self.segments += 1

    def stop(self) -> None:
        """Forget the committed motion (its stretches are no longer stitched to)."""
        self.committed = None
        self.generation += 1

    def next_stretch(
        self,
        now: Callable[[], float],
        q_now: Callable[[], Array],
        t_est: float,
        P_est: ArrayLike,
        rng: np.random.Generator,
        q_time: Callable[[], float | None] = lambda: None,
    ) -> Stretch:
        """Steps 1-5 in one call; ``now``, ``q_now`` and its stamp ``q_time`` are read again
        after planning.

        Raises:
            ImuIppError: anything that prevents a safe stretch (nothing is committed then).
        """
        tic = time.perf_counter()
        start = self.start(now(), q_now(), t_est, P_est)
        plan, stretch = self.plan(start, rng)
        motion = self.stitch(start, stretch, now(), q_now(), q_time())
        return Stretch(motion, plan, start, time.perf_counter() - tic)
