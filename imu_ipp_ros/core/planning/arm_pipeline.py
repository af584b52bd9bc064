"""The arm's receding-horizon pipeline, assembled once for planner_node and the arm study.

:func:`arm_receding_planner` builds what planner_node runs (and ``imu-ipp experiment arm``
simulates): the UR5 edge validator, the edge model and planner of the settings
(:mod:`.settings`) over the pose bounds (optionally biased toward the HAP roadmap), the SE(3) →
joint conversion, the belief forecast along the committed motion and the final safety gate
(:func:`safety_limits`: the arm's joint, velocity and acceleration limits and its collision
check). Not re-exported by :mod:`imu_ipp_ros.core.planning` (it loads the arm model).
"""

from __future__ import annotations

import numpy as np

from ..arm.config import ArmSettings
from ..arm.joint_motion import JointMotion
from ..arm.joint_trajectory import to_joint_trajectory
from ..arm.ur5 import UR5
from ..arm.validator import ArmEdgeValidator
from ..checks import Array
from ..estimation.forecast import Forecaster
from ..estimation.imu import ImuNoise
from ..estimation.sensors import Sensor
from ..trajectories.trajectory import Trajectory
from .receding import RecedingConfig, RecedingPlanner, SafetyLimits
from .sampling import PoseBounds, PoseSampler
from .settings import PlannerSettings, make_edge_model, make_planner

__all__ = ["arm_receding_planner", "safety_limits"]


def safety_limits(arm_settings: ArmSettings, ur5: UR5) -> SafetyLimits:
    """The final gate's limits: ``arm.yaml``'s joint ranges, speeds, accelerations, and collisions."""
    limits = arm_settings.arm.limits
    return SafetyLimits(
        limits.lower, limits.upper, limits.velocity, limits.acceleration, ur5.in_collision
    )


def arm_receding_planner(
    settings: PlannerSettings,
    arm_settings: ArmSettings,
    ur5: UR5,
    imu: ImuNoise,
    sensor: Sensor,
    extrinsics: tuple[Array, Array],
    bounds: PoseBounds,
    receding: RecedingConfig,
    roadmap: PoseSampler | None = None,
) -> RecedingPlanner:
    """The receding-horizon planner of the UR5 (module docstring).

    Args:
        settings: Planner settings (``config/planner.yaml``).
        arm_settings: Mount, limits, obstacles, joint trajectory checks (``config/arm.yaml``).
        ur5: The arm model built from ``arm_settings``.
        imu: The IMU noise the forecast assumes.
        sensor: The exteroceptive model the forecast simulates.
        extrinsics: ``(c, R_IS)`` of that sensor in the IMU frame.
        bounds: The sampled pose region.
        receding: Timing and start tolerance of the stitcher.
        roadmap: The HAP roadmap's pose sampler (``rrt_star.roadmap_probability`` of the samples).
    """
    validator = ArmEdgeValidator(ur5, arm_settings.joint_trajectory)
    forecaster = Forecaster(imu, [sensor], threads=settings.forecast_threads)
    model = make_edge_model(settings, forecaster, extrinsics, validator)
    plan = make_planner(settings, model, bounds, roadmap)

    def convert(traj: Trajectory, q_start: Array) -> JointMotion:
        return to_joint_trajectory(ur5, traj, q_start, arm_settings.joint_trajectory)

    def propagate(P: Array, traj: Trajectory) -> Array:
        fc = forecaster.forecast(
            P, [traj], update_every=settings.update_every, extrinsics=extrinsics
        )
        return np.asarray(fc.P[0])

    return RecedingPlanner(
        ur5, plan, convert, propagate, safety_limits(arm_settings, ur5), receding
    )
