"""The planner's settings, and the one place that turns them into a connector, an edge model and a
planner.

:class:`PlannerSettings` is ``config/planner.yaml`` (``planner_node: ros__parameters``, the
planner's sections; planner_node declares the same fields as ROS parameters). Which connector (GP
or minimum snap), which cost mode (a field of ``cost``) and which planner (greedy or belief RRT*)
a run uses is chosen here only: by :func:`make_connector`, :func:`make_edge_model` and
:func:`make_planner`, which the scenario (``imu-ipp bench plan``), planner_node and the
simulation studies all call.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..checks import Array
from ..config import check_fields, config_path, from_mapping, param_field, read_yaml
from ..errors import ConfigError
from ..estimation.forecast import Forecaster
from ..trajectories.connectors import BoundaryConnector, ConnectorConfig
from ..trajectories.gp import GPConfig, GPConnector
from ..trajectories.minsnap import MinSnapConnector
from .belief import BeliefEdgeModel, EdgeModel, NodeData
from .cost import CostConfig
from .greedy import GreedyConfig, plan_greedy
from .rrt_star import PlanResult, RRTStarConfig, plan_rrt_star
from .sampling import PoseBounds, PoseSampler
from .validity import EdgeValidator

__all__ = [
    "ConnectorKind",
    "PlanFunction",
    "PlannerKind",
    "PlannerSettings",
    "load_planner_settings",
    "make_connector",
    "make_edge_model",
    "make_planner",
    "planner_settings_from_parameters",
]

PlannerKind = Literal["rrt_star", "greedy"]
ConnectorKind = Literal["gp", "minsnap"]

PlanFunction = Callable[[NodeData, np.random.Generator], PlanResult]
"""Plans once from a start node with a random generator."""


@dataclass(frozen=True)
class PlannerSettings:
    """The planner's parameters (``config/planner.yaml``, ``planner_node.ros__parameters``).

    The scalars are described by their ``param_field``; ``cost``, ``rrt_star``, ``greedy``,
    ``connector`` and ``gp`` are the component configs.
    """

    planner: PlannerKind = param_field("rrt_star", "Planner: rrt_star (paper) or greedy")
    connector_kind: ConnectorKind = param_field(
        "gp", "Connect: gp (the paper's GP regression) or minsnap (the baseline)"
    )
    update_every: int = param_field(
        1, "Exteroceptive update every this many forecast steps", low=1, high=1000
    )
    forecast_threads: int = param_field(
        0,
        "Threads of the covariance forecast: 0 = every core, n > 0 = n (at most the cores), "
        "n < 0 = every core but |n| (-1 leaves one core to the ROS executor); the plan does not "
        "depend on it",
        low=-1024,
        high=1024,
    )
    cost: CostConfig = field(default_factory=CostConfig)
    rrt_star: RRTStarConfig = field(default_factory=RRTStarConfig)
    greedy: GreedyConfig = field(default_factory=GreedyConfig)
    connector: ConnectorConfig = field(default_factory=ConnectorConfig)
    gp: GPConfig = field(default_factory=GPConfig)

    def __post_init__(self) -> None:
        check_fields(self)


def planner_settings_from_parameters(params: Mapping[str, Any], where: str) -> PlannerSettings:
    """:class:`PlannerSettings` from a ``ros__parameters`` mapping.

    Only the settings' own keys are read (planner_node's node-only keys sit next to them); inside a
    section an unknown key is an error.

    Raises:
        ConfigError: an unknown key inside a section or a bad value, with ``where`` in front.
    """
    names = {f.name for f in dataclasses.fields(PlannerSettings)}
    own = {key: value for key, value in params.items() if key in names}
    try:
        return from_mapping(PlannerSettings, own)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from err


def load_planner_settings(path: str | Path | None = None) -> PlannerSettings:
    """Load ``config/planner.yaml`` (or ``path``) into :class:`PlannerSettings`.

    Raises:
        ConfigError: for a missing file, a missing ``planner_node.ros__parameters`` mapping, an
            unknown key inside a section, or a value out of range.
    """
    file = config_path("planner.yaml") if path is None else Path(path)
    params = (read_yaml(file).get("planner_node") or {}).get("ros__parameters")
    if not isinstance(params, Mapping):
        raise ConfigError(f"{str(file)!r} must hold planner_node: ros__parameters: {{...}}")
    return planner_settings_from_parameters(params, str(file))


def make_connector(
    kind: ConnectorKind, connector: ConnectorConfig, gp: GPConfig
) -> BoundaryConnector:
    """The ``gp`` (the paper's Connect) or ``minsnap`` connector.

    Raises:
        ConfigError: for another kind.
    """
    if kind == "gp":
        return GPConnector(connector, gp)
    if kind == "minsnap":
        return MinSnapConnector(connector)
    raise ConfigError(f"connector kind must be one of 'gp', 'minsnap', got {kind!r}")


def make_edge_model(
    settings: PlannerSettings,
    forecaster: Forecaster,
    extrinsics: tuple[Array, Array],
    validator: EdgeValidator | None = None,
    connector: BoundaryConnector | None = None,
) -> BeliefEdgeModel:
    """The planner's edge model: connector + forecaster + cost (``settings.cost``, whose ``mode``
    is the adaptive or the position trace) + validity hook.

    Args:
        settings: The planner settings.
        forecaster: The covariance forecast (IMU noise and exteroceptive sensors).
        extrinsics: ``(c, R_IS)`` of the exteroceptive sensor.
        validator: Rejects infeasible edges (the arm's), or ``None``.
        connector: The connector to use (a study's own, say); :func:`make_connector` otherwise.
    """
    if connector is None:
        connector = make_connector(settings.connector_kind, settings.connector, settings.gp)
    return BeliefEdgeModel(
        connector,
        forecaster,
        settings.cost,
        validator=validator,
        extrinsics=extrinsics,
        update_every=settings.update_every,
    )


def make_planner(
    settings: PlannerSettings,
    model: EdgeModel,
    bounds: PoseBounds,
    roadmap: PoseSampler | None = None,
    progress: Callable[[int], None] | None = None,
) -> PlanFunction:
    """The greedy planner or the belief RRT* of ``settings.planner`` over ``bounds``;
    ``progress`` (RRT* only) is called with the tree's node count as it grows."""

    def plan(start: NodeData, rng: np.random.Generator) -> PlanResult:
        if settings.planner == "greedy":
            return plan_greedy(start, model, bounds, settings.greedy, rng, roadmap)
        return plan_rrt_star(
            start, model, bounds, settings.rrt_star, rng, roadmap, progress=progress
        )

    return plan
