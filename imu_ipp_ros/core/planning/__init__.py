"""Planning: the adaptive-trace cost, edge evaluation and the belief RRT* and greedy planners.

Here live the edge cost (``cost``), the pose bounds, sampling and steering (``sampling``), the
validity hook an arm implements (``validity``), batched edge evaluation with the covariance
forecast (``belief``), the belief RRT* (``rrt_star``, with its node storage ``tree``, near sets
``near``, rewiring ``rewire`` and subtree re-propagation ``repropagate``), the greedy baseline
(``greedy``), what a planner returns (``result``), the planner's settings and the one place that
builds its connector, edge model and planner from them (``settings``), the default scenario
(``scenario``), the receding-horizon planner that stitches plans onto the executing arm motion
(``receding``) and the arm's whole pipeline that planner_node and the arm study build
(``arm_pipeline``). It may import NumPy, SciPy, the foundation modules, ``estimation`` and
``trajectories``; ``receding`` and ``arm_pipeline`` also import ``arm`` (the joint motion, the
validator), so they, ``settings`` and ``scenario`` (config files) are imported from their modules
rather than re-exported here: importing ``planning`` loads no arm model. Never ``experiments`` or
``ros``.
"""

from .belief import BeliefEdgeModel, Edge, EdgeModel, NodeData, check_belief_covariance
from .cost import (
    CostConfig,
    bias_phase,
    bias_trace,
    bias_uncertainty,
    block_logdet,
    block_trace,
    edge_cost,
    position_trace,
    utility,
)
from .greedy import GreedyConfig, plan_greedy
from .result import PlanResult, PlanStats, TreeSnapshot, assemble_plan, check_start
from .rrt_star import BeliefRRTStar, RRTStarConfig, plan_rrt_star
from .sampling import PoseBounds, PoseSampler, mixture_sampler, pose_distance, rotation_angle, steer
from .validity import EdgeValidator, EdgeVerdict

__all__ = [
    "BeliefEdgeModel",
    "BeliefRRTStar",
    "CostConfig",
    "Edge",
    "EdgeModel",
    "EdgeValidator",
    "EdgeVerdict",
    "GreedyConfig",
    "NodeData",
    "PlanResult",
    "PlanStats",
    "PoseBounds",
    "PoseSampler",
    "RRTStarConfig",
    "TreeSnapshot",
    "assemble_plan",
    "bias_phase",
    "bias_trace",
    "bias_uncertainty",
    "block_logdet",
    "block_trace",
    "check_belief_covariance",
    "check_start",
    "edge_cost",
    "mixture_sampler",
    "plan_greedy",
    "plan_rrt_star",
    "pose_distance",
    "position_trace",
    "rotation_angle",
    "steer",
    "utility",
]
