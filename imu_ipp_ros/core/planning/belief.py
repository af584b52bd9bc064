"""Edge evaluation for the planners: connect + validity + covariance forecast + cost, batched.

The planners (:mod:`.rrt_star`, :mod:`.greedy`) are generic over an :class:`EdgeModel`: given ``B``
start nodes and ``B`` goal poses it returns ``B`` scored edges (or rejection reasons). The real one is
:class:`BeliefEdgeModel`: a connector (GP or minimum snap, :mod:`~imu_ipp_ros.core.trajectories`)
joins the start node's full kinematic state to the goal pose, an :class:`~.validity.EdgeValidator` may reject the sampled poses,
and one batched :meth:`Forecaster.forecast` call propagates every start covariance along its edge
(paper §Covariance Propagation, eqs. pred1/upd2); :func:`~imu_ipp_ros.core.planning.cost.edge_cost` scores it
(eqs. utility_fxn/planning_cost).

The belief of a node is its kinematic state (the mean of ``r, v, R`` along a plan is the planned
trajectory itself; the bias and extrinsics means do not change in a forecast) and its 21×21
covariance.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..checks import Array, check_covariance
from ..errors import InputError, PlanningError, TrajectoryError
from ..estimation.state import STATE_DIM
from ..trajectories.trajectory import KinematicState, Trajectory
from .cost import CostConfig, bias_trace, edge_cost, position_trace
from .validity import EdgeValidator, EdgeVerdict


@dataclass(frozen=True)
class NodeData:
    """What a tree node (or the greedy planner's current node) holds.

    Attributes:
        state: full kinematic state of the IMU at the node (p, v, a, R_WI, ω, t).
        P: error-state covariance at the node, (21, 21), or ``None`` for a belief-free model.
        q: arm configuration at the node, (n_joints,) [rad], or ``None`` without an arm.
    """

    state: KinematicState
    P: Array | None = None
    q: Array | None = None


@dataclass(frozen=True)
class Edge:
    """One evaluated, accepted edge.

    Attributes:
        trajectory: the sampled connecting trajectory; first sample = the start state.
        cost: the edge cost ``c(Connect(x_start, x_end))`` (eq. planning_cost).
        P_end: forecast covariance at the edge's end, (21, 21), or ``None`` (belief-free model).
        q_end: arm configuration at the edge's end, (n_joints,) [rad], or ``None``.
        bias_trace: ``tr(P_b)`` after each filter step of the edge, (len(trajectory) − 1,), or
            ``None`` for a belief-free model.
        position_trace: ``tr(P_r)`` after each filter step, like ``bias_trace`` [m^2].
    """

    trajectory: Trajectory
    cost: float
    P_end: Array | None = None
    q_end: Array | None = None
    bias_trace: Array | None = None
    position_trace: Array | None = None

    @cached_property
    def end(self) -> NodeData:
        """The node data at the edge's end (built on first use: most edges are never kept)."""
        return NodeData(self.trajectory.final_state, self.P_end, self.q_end)


class EdgeModel(Protocol):
    """Connects and scores edges in batches; ``filter_steps`` counts the forecast steps computed."""

    filter_steps: int

    def edges(
        self,
        starts: Sequence[NodeData],
        goal_p: Array,
        goal_R: Array,
        trajectories: Sequence[Trajectory | None] | None = None,
        verdicts: Sequence[EdgeVerdict | None] | None = None,
    ) -> list[Edge | str]:
        """Evaluate edge ``i`` from ``starts[i]`` to the pose ``(goal_p[i], goal_R[i])``.

        Args:
            starts: B start nodes.
            goal_p: goal positions, (B, 3) [m].
            goal_R: goal orientations ``R_WI``, (B, 3, 3).
            trajectories: optional precomputed trajectories (e.g. re-timed copies); ``None`` entries
                are connected.
            verdicts: optional known verdicts (e.g. of a re-timed edge whose start configuration
                is unchanged); ``None`` entries run the validity hook.

        Returns:
            Per edge, an :class:`Edge` or the rejection reason (a short key).
        """
        ...


def check_belief_covariance(P: ArrayLike, name: str = "start covariance") -> Array:
    """``P`` as a read-only symmetric positive definite (21, 21) float64 matrix.

    Raises:
        PlanningError: when ``P`` has the wrong shape, holds NaN/inf, is not symmetric or is not
            positive definite (the message is :func:`~imu_ipp_ros.core.checks.check_covariance`'s).
    """
    try:
        arr = check_covariance(name, P, STATE_DIM)
    except InputError as err:
        raise PlanningError(str(err)) from err
    arr.setflags(write=False)
    return arr


class BeliefEdgeModel:
    """Edges scored by the forecast covariance: the paper's planning cost.

    Args:
        connector: anything with ``connect_many(start, goal_p, goal_R)``
            (:class:`~imu_ipp_ros.core.trajectories.BoundaryConnector`), e.g. ``GPConnector`` or
            ``MinSnapConnector``; ``connect_pairs(starts, goal_p, goal_R)`` is used
            when it exists.
        forecaster: a ``Forecaster`` (batched covariance propagation).
        cost: how an edge is scored.
        validator: optional edge validity hook; it receives the arm configuration of the start node.
        extrinsics: ``(c (3,) [m], R_IS (3, 3))`` passed to the forecast, or ``None`` for its default.
        update_every: exteroceptive update every this many filter steps.
    """

    def __init__(
        self,
        connector: Any,
        forecaster: Any,
        cost: CostConfig,
        validator: EdgeValidator | None = None,
        extrinsics: tuple[Array, Array] | None = None,
        update_every: int = 1,
    ) -> None:
        self.connector = connector
        self.forecaster = forecaster
        self.cost = cost
        self.validator = validator
        self.extrinsics = extrinsics
        self.update_every = int(update_every)
        self.filter_steps = 0

    # -- connect ----------------------------------------------------------------------------
    def _connect(
        self, starts: Sequence[NodeData], goal_p: Array, goal_R: Array, todo: list[int]
    ) -> tuple[dict[int, Trajectory | str], Sequence[Trajectory] | None]:
        """Connect the edges ``todo``; one batched call per distinct start (or one in total).
        Returns the trajectory (or "connect") of each, and the connector's batch when a single
        call connected them all (the forecast reads its samples as they are laid out)."""
        out: dict[int, Trajectory | str] = {}
        whole: Sequence[Trajectory] | None = None
        pairs = getattr(self.connector, "connect_pairs", None)
        if pairs is not None:
            groups = [todo]
        else:
            by_start: dict[int, list[int]] = {}
            for i in todo:
                by_start.setdefault(id(starts[i]), []).append(i)
            groups = list(by_start.values())
        for group in groups:
            try:
                if pairs is not None:
                    trajs = pairs([starts[i].state for i in group], goal_p[group], goal_R[group])
                else:
                    trajs = self.connector.connect_many(
                        starts[group[0]].state, goal_p[group], goal_R[group]
                    )
            except TrajectoryError:
                # One ill-posed segment fails its batch: retry one by one to isolate it.
                trajs = []
                for i in group:
                    try:
                        trajs.append(
                            self.connector.connect_many(starts[i].state, goal_p[[i]], goal_R[[i]])[
                                0
                            ]
                        )
                    except TrajectoryError:
                        trajs.append("connect")
            else:
                whole = trajs if len(groups) == 1 else None
            out.update(zip(group, trajs, strict=True))
        return out, whole

    def _validate(
        self,
        starts: Sequence[NodeData],
        given: Sequence[Trajectory | None],
        connected: dict[int, Trajectory | str],
        verdicts: Sequence[EdgeVerdict | None] | None,
    ) -> dict[int, EdgeVerdict]:
        """The validator's verdict on every connected edge without a known one.

        A validator with a ``validate_many(trajs, q_starts)`` method (``ArmEdgeValidator``) gets
        the edges in one call, which batches their IK; any other is called per edge.
        """
        out: dict[int, EdgeVerdict] = {}
        todo: list[tuple[int, Trajectory]] = []
        for i in range(len(starts)):
            traj = given[i] or connected[i]
            if self.validator is None or isinstance(traj, str):
                continue
            known = verdicts[i] if verdicts is not None else None
            if known is not None:
                out[i] = known
            else:
                todo.append((i, traj))
        many = getattr(self.validator, "validate_many", None)
        if many is not None and todo:
            found = many([traj for _, traj in todo], [starts[i].q for i, _ in todo])
            out.update(zip([i for i, _ in todo], found, strict=True))
        elif self.validator is not None:
            out.update((i, self.validator(traj, starts[i].q)) for i, traj in todo)
        return out

    # -- the EdgeModel protocol --------------------------------------------------------------
    def edges(
        self,
        starts: Sequence[NodeData],
        goal_p: Array,
        goal_R: Array,
        trajectories: Sequence[Trajectory | None] | None = None,
        verdicts: Sequence[EdgeVerdict | None] | None = None,
    ) -> list[Edge | str]:
        """Connect, validate, forecast (one batched call) and score B edges; see :class:`EdgeModel`."""
        B = len(starts)
        given = list(trajectories) if trajectories is not None else [None] * B
        todo = [i for i in range(B) if given[i] is None]
        connected, whole = self._connect(starts, goal_p, goal_R, todo) if todo else ({}, None)
        result: list[Edge | str] = ["pending"] * B
        trajs: list[Trajectory | None] = [None] * B
        q_end: list[Array | None] = [None] * B
        checked = self._validate(starts, given, connected, verdicts)
        for i in range(B):
            traj = given[i] or connected[i]
            if isinstance(traj, str):
                result[i] = traj
                continue
            q_end[i] = starts[i].q
            if self.validator is not None:
                verdict = checked[i]
                if not verdict.ok:
                    result[i] = str(verdict.reason)
                    continue
                q_end[i] = verdict.q_end
            trajs[i] = traj
        live = [i for i in range(B) if trajs[i] is not None]
        if not live:
            return result
        P0 = np.stack([_require_P(starts[i]) for i in live])
        kwargs: dict[str, Any] = {"update_every": self.update_every}
        if self.extrinsics is not None:
            kwargs["extrinsics"] = self.extrinsics
        # Every edge connected in one call and kept: the connector's batch as it is.
        batch = whole if len(live) == B and whole is not None and len(whole) == B else None
        fc = self.forecaster.forecast(P0, batch or [tr for tr in trajs if tr is not None], **kwargs)
        self.filter_steps += int(fc.steps)
        costs = edge_cost(P0, fc.P, self.cost).tolist()
        # Row j of a trace holds the value at each of its trajectory's samples: after the start,
        # one value per filter step.
        bias, position = fc.bias_trace, fc.position_trace
        for j, (i, n) in enumerate(zip(live, fc.lengths.tolist(), strict=True)):
            kept = trajs[i]
            assert kept is not None
            result[i] = Edge(
                trajectory=kept,
                cost=costs[j],
                P_end=fc.P[j],
                q_end=q_end[i],
                bias_trace=bias[j, 1:n],
                position_trace=position[j, 1:n],
            )
        return result


def _require_P(node: NodeData) -> Array:
    if node.P is None:
        raise PlanningError("the belief edge model needs a covariance on every start node")
    return node.P


def initial_traces(P: Array) -> tuple[float, float]:
    """``(tr(P_b), tr(P_r))`` of one covariance: the first sample of a plan's trace arrays."""
    return float(bias_trace(P)[0]), float(position_trace(P)[0])
