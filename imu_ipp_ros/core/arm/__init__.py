"""The UR5 carrying the IMU: what the arm can execute, and what it executes.

Here live the arm's configuration (``config``, ``obstacles``; values in ``config/arm.yaml``), its
model (``description``, ``collision_model``, ``ur5``: Pinocchio kinematics, closed-form IK
``ur_ik``, coal collisions), the conversion of an SE(3) IMU trajectory into a checked joint motion
(``ik_path``, ``joint_rates``, ``spline_kernels``, ``joint_trajectory``, ``rejection``), the one
joint-trajectory type the driver executes and its safety gate (``joint_motion``), the planner's edge
validator (``validator``), the HAP-style roadmap sampler (``roadmap``) and the simulated flange
sensors (``flange_sim``). It may import NumPy, SciPy, Pinocchio, coal, the foundation modules (``so3``,
``errors``, ``checks``), ``estimation``, ``trajectories`` and ``planning.validity`` (the hook it
implements); never ``experiments`` or ``ros``.
"""

from .config import (
    JOINT_NAMES,
    ArmConfig,
    ArmSettings,
    JointLimits,
    JointTrajectoryConfig,
    RoadmapConfig,
    check_se3,
    load_arm_settings,
    settings_from_dict,
)
from .description import find_ur_description
from .flange_sim import FlangeSimulator, SimStep
from .joint_motion import JointMotion, KinematicArm, check_motion, critical_times, imu_motion
from .joint_trajectory import to_joint_trajectories, to_joint_trajectory
from .obstacles import Box, Cylinder, HalfSpace, Obstacle, obstacle_from_dict
from .rejection import REASONS, JointTrajectoryError
from .roadmap import Roadmap, build_roadmap, load_or_build
from .ur5 import UR5
from .validator import ArmEdgeValidator

__all__ = [
    "JOINT_NAMES",
    "REASONS",
    "UR5",
    "ArmConfig",
    "ArmEdgeValidator",
    "ArmSettings",
    "Box",
    "Cylinder",
    "FlangeSimulator",
    "HalfSpace",
    "JointLimits",
    "JointMotion",
    "JointTrajectoryConfig",
    "JointTrajectoryError",
    "KinematicArm",
    "Obstacle",
    "Roadmap",
    "RoadmapConfig",
    "SimStep",
    "build_roadmap",
    "check_motion",
    "check_se3",
    "critical_times",
    "find_ur_description",
    "imu_motion",
    "load_arm_settings",
    "load_or_build",
    "obstacle_from_dict",
    "settings_from_dict",
    "to_joint_trajectories",
    "to_joint_trajectory",
]
