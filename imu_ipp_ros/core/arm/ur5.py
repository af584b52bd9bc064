"""The UR5 carrying the IMU: Pinocchio kinematics, closed-form IK, and coal collision checking.

The robot model is the UR5 of ``example-robot-data`` (:mod:`.description`). The arm's
world frame ``W`` is ``base_link``. The sensor (IMU) frame is ``tool0`` composed with the mount
transform, ``T_W_imu(q) = T_W_tool0(q) T_tool0_imu``; it is added to the Pinocchio model as the
operational frame ``imu`` (and the camera as ``camera``), so Pinocchio gives its placement and
Jacobian directly.

Collision geometry: :mod:`.collision_model` (convex link hulls, payload, obstacles), every pair
with the configured security margin.

IK is the closed-form UR solution (``ur_ik``: all eight branches), mapped to the joint
representation nearest the seed inside the limits, filtered for collisions and checked with
Pinocchio's forward kinematics. Closed form rather than damped least squares: it finds every
solution, so "nearest to the seed" is global and a branch flip is never silent; it proves a pose
unreachable and says by how much; and it vectorizes over all poses of a trajectory.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from imu_ipp_ros.core.errors import ConfigError, InputError, KinematicsError, NonFiniteError

from ..checks import Array
from . import ur_ik
from .collision_check import CollisionChecker
from .collision_model import build_collision_model
from .config import JOINT_NAMES, ArmConfig, JointLimits, check_se3
from .description import URDF_NAME, check_description, find_ur_description, fingerprint
from .kinematics import SerialKinematics
from .obstacles import Box, Obstacle

# FK check of every returned IK solution [m] and [rad]; the closed form is exact to ~1e-11.
_IK_CHECK_TOL = 1e-8


def _joint_vector(q: ArrayLike, name: str = "q") -> Array:
    arr = np.asarray(q, dtype=np.float64)
    if arr.shape != (6,):
        raise InputError(f"{name} must have shape (6,) [rad], got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} has a NaN or inf: {arr.tolist()}")
    return arr


def _configurations(Q: ArrayLike, name: str = "Q") -> Array:
    arr = np.asarray(Q, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 6:
        raise InputError(f"{name} must have shape (N, 6) [rad], got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} has a NaN or inf")
    return arr


def _poses(T: ArrayLike, name: str) -> Array:
    arr = np.asarray(T, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-2:] != (4, 4):
        raise InputError(f"{name} must have shape (4, 4) or (N, 4, 4), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} has a NaN or inf")
    return arr.reshape(-1, 4, 4)


class UR5:
    """The UR5 with the IMU mounted on its flange.

    Args:
        mount: Pose of the IMU in ``tool0``, (4, 4); validated as SE(3).
        obstacles: Environment obstacles in ``base_link``.
        limits: Joint limits (default: UR5 ±2π, elbow ±π, π rad/s, 5 rad/s^2).
        payload: Collision box of the sensor in ``tool0``.
        collision_margin: Security margin of every collision pair [m].
        home: Reference configuration (default IK seed) (6,) [rad].
        T_imu_camera: Camera pose in the IMU frame (4, 4).
        description_dir: A ``ur_description`` folder to use instead of the installed package's.
    """

    def __init__(
        self,
        mount: ArrayLike | None = None,
        obstacles: Sequence[Obstacle] = (),
        *,
        limits: JointLimits | None = None,
        payload: Box | None = None,
        collision_margin: float = 0.01,
        home: ArrayLike | None = None,
        T_imu_camera: ArrayLike | None = None,
        description_dir: str | Path | None = None,
    ) -> None:
        kwargs: dict[str, Any] = {
            "obstacles": tuple(obstacles),
            "payload": payload,
            "collision_margin": collision_margin,
        }
        for key, value in (
            ("T_tool0_imu", mount),
            ("limits", limits),
            ("home", home),
            ("T_imu_camera", T_imu_camera),
        ):
            if value is not None:
                kwargs[key] = value
        self.config = ArmConfig(**kwargs)
        if description_dir is None:
            root = find_ur_description()
        else:
            root = Path(description_dir)
            check_description(root)
        self.description_dir = root
        self._build(root)

    @classmethod
    def from_config(cls, config: ArmConfig, description_dir: str | Path | None = None) -> UR5:
        """The arm described by a validated :class:`ArmConfig`."""
        return cls(
            config.T_tool0_imu,
            config.obstacles,
            limits=config.limits,
            payload=config.payload,
            collision_margin=config.collision_margin,
            home=config.home,
            T_imu_camera=config.T_imu_camera,
            description_dir=description_dir,
        )

    def _build(self, root: Path) -> None:
        urdf = root / URDF_NAME
        model = pin.buildModelFromUrdf(str(urdf))
        names = tuple(model.names[1:])
        if names != JOINT_NAMES:
            raise ConfigError(f"{urdf} has joints {names}, expected the UR names {JOINT_NAMES}")
        tool0 = model.getFrameId("tool0")
        wrist3 = model.frames[tool0].parentJoint
        # A copy: addFrame reallocates model.frames, which would leave a reference dangling.
        T_joint_tool0 = pin.SE3(model.frames[tool0].placement)
        T_joint_imu = T_joint_tool0 * pin.SE3(self.config.T_tool0_imu)
        self._imu = model.addFrame(pin.Frame("imu", wrist3, tool0, T_joint_imu, pin.OP_FRAME))
        self._camera = model.addFrame(
            pin.Frame(
                "camera", wrist3, self._imu, T_joint_imu * pin.SE3(self.config.T_imu_camera),
                pin.OP_FRAME,
            )
        )  # fmt: skip
        # The DH base frame ("base", the UR controller's) in base_link, fixed.
        self._T_W_base = model.frames[model.getFrameId("base")].placement.homogeneous.copy()
        self._T_base_W = np.linalg.inv(self._T_W_base)
        self._T_imu_tool0 = np.linalg.inv(self.config.T_tool0_imu)

        geom = build_collision_model(model, root, self.config)
        self.model = model
        self.data = model.createData()
        self.geom = geom
        self.geom_data = pin.GeometryData(geom)
        for request in self.geom_data.collisionRequests:
            request.security_margin = self.config.collision_margin
        self.kinematics = SerialKinematics(model, self._imu)
        self._checker = CollisionChecker(
            model, self.data, geom, self.geom_data, self.kinematics, self.config.collision_margin
        )
        if self.in_collision(self.config.home):
            raise ConfigError(
                f"home {self.config.home.tolist()} is in collision: "
                f"{self.colliding_pairs(self.config.home)}"
            )
        self._fingerprint = fingerprint(root, self.config)

    # Properties ------------------------------------------------------------------------------

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The six UR joint names in driver order."""
        return JOINT_NAMES

    @property
    def limits(self) -> JointLimits:
        """Joint position, velocity and acceleration limits."""
        return self.config.limits

    @property
    def lower(self) -> Array:
        """Lower joint limits (6,) [rad]."""
        return self.config.limits.lower

    @property
    def upper(self) -> Array:
        """Upper joint limits (6,) [rad]."""
        return self.config.limits.upper

    @property
    def velocity_limit(self) -> Array:
        """Joint speed limits (6,) [rad/s]."""
        return self.config.limits.velocity

    @property
    def acceleration_limit(self) -> Array:
        """Joint acceleration limits (6,) [rad/s^2]."""
        return self.config.limits.acceleration

    @property
    def home(self) -> Array:
        """The reference configuration (6,) [rad]."""
        return self.config.home

    @property
    def mount(self) -> Array:
        """The IMU pose in ``tool0`` (4, 4)."""
        return self.config.T_tool0_imu

    @property
    def fingerprint(self) -> str:
        """SHA-256 of the URDF, SRDF, mount, payload, limits and obstacles (a cache key)."""
        return self._fingerprint

    # Kinematics ------------------------------------------------------------------------------

    def fk(self, q: ArrayLike) -> Array:
        """Pose of the IMU frame in ``base_link``, ``T_W_imu(q)``, (4, 4).

        Args:
            q: Joint angles (6,) [rad].
        """
        pin.forwardKinematics(self.model, self.data, _joint_vector(q))
        return pin.updateFramePlacement(self.model, self.data, self._imu).homogeneous.copy()

    def fk_camera(self, q: ArrayLike) -> Array:
        """Pose of the camera in ``base_link`` (4, 4)."""
        pin.forwardKinematics(self.model, self.data, _joint_vector(q))
        return pin.updateFramePlacement(self.model, self.data, self._camera).homogeneous.copy()

    def fk_many(self, Q: ArrayLike) -> Array:
        """IMU poses for a batch of configurations, (N, 6) [rad] -> (N, 4, 4) (vectorized)."""
        return self.kinematics.frame_poses(_configurations(Q))

    def jacobians(self, Q: ArrayLike) -> Array:
        """:meth:`jacobian` for a batch of configurations, (N, 6) -> (N, 6, 6) (vectorized)."""
        return self.kinematics.jacobians(_configurations(Q))

    def acceleration_drifts(self, Q: ArrayLike, Qdot: ArrayLike) -> Array:
        """:meth:`acceleration_drift` for a batch, (N, 6) and (N, 6) -> (N, 6) (vectorized)."""
        return self.kinematics.acceleration_drifts(
            _configurations(Q), _configurations(Qdot, "Qdot")
        )

    def jacobian(self, q: ArrayLike) -> Array:
        """Jacobian of the IMU frame, ``[v_W; omega_W] = J(q) qdot``, (6, 6).

        Linear velocity of the IMU origin and angular velocity, both in ``base_link``
        (Pinocchio's LOCAL_WORLD_ALIGNED).
        """
        return pin.computeFrameJacobian(
            self.model, self.data, _joint_vector(q), self._imu, pin.LOCAL_WORLD_ALIGNED
        ).copy()

    def acceleration_drift(self, q: ArrayLike, qdot: ArrayLike) -> Array:
        """The velocity-product term ``Jdot(q, qdot) qdot`` of the IMU acceleration, (6,).

        ``[a_W; alpha_W] = J qddot + Jdot qdot`` with ``a_W`` the classical (not spatial) linear
        acceleration of the IMU origin and ``alpha_W`` the angular acceleration, in ``base_link``.
        """
        qd = _joint_vector(qdot, "qdot")
        pin.forwardKinematics(self.model, self.data, _joint_vector(q), qd, np.zeros(6))
        return pin.getFrameClassicalAcceleration(
            self.model, self.data, self._imu, pin.LOCAL_WORLD_ALIGNED
        ).vector.copy()

    def ik_branches(self, T_target: ArrayLike, q6_seed: Array | float = 0.0) -> ur_ik.IKSolutions:
        """The eight closed-form IK branches of IMU poses, angles in (-pi, pi].

        Args:
            T_target: IMU poses in ``base_link``, (N, 4, 4) or (4, 4).
            q6_seed: Wrist-3 angle used where the wrist is singular, scalar or (N,) [rad].
        """
        T = _poses(T_target, "T_target")
        return ur_ik.solve(self._T_base_W @ T @ self._T_imu_tool0, q6_seed)

    def nearest_representation(
        self, q_branches: Array, q_ref: Array
    ) -> tuple[Array, NDArray[np.bool_]]:
        """Each branch in the joint representation (angle + 2 pi k) nearest ``q_ref``.

        Args:
            q_branches: Angles (..., 6) [rad] (NaN rows for missing branches).
            q_ref: Reference configuration(s), broadcastable to ``q_branches`` [rad].

        Returns:
            The shifted angles (..., 6) and whether each lies inside the joint limits (...,).
            When the nearest representation leaves the limits, the one 2 pi the other way is used
            if it fits.
        """
        qb, ref = np.broadcast_arrays(np.asarray(q_branches, dtype=np.float64), q_ref)
        q, inside = ur_ik.nearest_representation(
            np.ascontiguousarray(qb.reshape(-1, 6)), np.ascontiguousarray(ref.reshape(-1, 6)),
            self.lower, self.upper,
        )  # fmt: skip
        return q.reshape(qb.shape), inside.reshape(qb.shape[:-1])

    def ik_candidates(
        self, T_target: ArrayLike, q_seed: ArrayLike
    ) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_], Array]:
        """All closed-form IK solutions, each in the joint representation nearest the seed.

        Args:
            T_target: IMU poses in ``base_link``, (N, 4, 4) or (4, 4).
            q_seed: Seeds, (6,) or (N, 6) [rad].

        Returns:
            ``q`` (N, 8, 6) [rad], ``exists`` (N, 8) (the branch has a solution),
            ``in_limits`` (N, 8) (it also lies inside the joint limits) and ``violation`` (N,)
            [m], how far each pose lies outside the workspace (0 when reachable).
        """
        T = _poses(T_target, "T_target")
        seed = np.broadcast_to(np.asarray(q_seed, dtype=np.float64), (len(T), 6))
        sols = self.ik_branches(T, seed[:, 5])
        q, inside = self.nearest_representation(sols.q, seed[:, None, :])
        return q, sols.valid, sols.valid & inside, sols.violation

    def ik(self, T_target: ArrayLike, q_seed: ArrayLike | None = None) -> Array:
        """The collision-free, within-limits IK solution nearest the seed.

        Args:
            T_target: Desired IMU pose in ``base_link`` (4, 4); validated as SE(3).
            q_seed: Seed configuration (6,) [rad]; ``home`` when omitted.

        Returns:
            Joint angles (6,) [rad] with ``fk(q) = T_target``.

        Raises:
            KinematicsError: the pose is unreachable (saying how far outside the workspace it is),
                or every solution violates the joint limits or collides.
        """
        T = check_se3(T_target, "T_target")
        seed = self.home if q_seed is None else _joint_vector(q_seed, "q_seed")
        q, exists, in_limits, violation = self.ik_candidates(T, seed)
        if not exists[0].any():
            raise KinematicsError(
                f"IMU pose at {T[:3, 3].round(4).tolist()} m is unreachable: "
                f"{violation[0]:.4f} m outside the UR5 workspace"
            )
        if not in_limits[0].any():
            raise KinematicsError(
                f"all {int(exists[0].sum())} IK solutions of the IMU pose at "
                f"{T[:3, 3].round(4).tolist()} m violate the joint limits"
            )
        candidates = q[0][in_limits[0]]
        order = np.argsort(np.linalg.norm(candidates - seed, axis=1))
        for qi in candidates[order]:
            if not self.in_collision(qi):
                self._check_fk(qi, T)
                return qi
        pair = self.colliding_pairs(candidates[order[0]])
        raise KinematicsError(
            f"all {len(candidates)} IK solutions within the joint limits of the IMU pose at "
            f"{T[:3, 3].round(4).tolist()} m are in collision (nearest: {pair})"
        )

    def pose_error(self, q: ArrayLike, T_target: ArrayLike) -> tuple[float, float]:
        """Position [m] and rotation [rad] error between ``fk(q)`` and ``T_target``."""
        T = self.fk(q)
        Tt = np.asarray(T_target, dtype=np.float64)
        dp = float(np.linalg.norm(T[:3, 3] - Tt[:3, 3]))
        dR = pin.log3(T[:3, :3].T @ Tt[:3, :3])
        return dp, float(np.linalg.norm(dR))

    def _check_fk(self, q: Array, T_target: Array) -> None:
        dp, dr = self.pose_error(q, T_target)
        if dp > _IK_CHECK_TOL or dr > _IK_CHECK_TOL:
            raise KinematicsError(
                f"closed-form IK disagrees with Pinocchio FK by {dp:.3g} m, {dr:.3g} rad at q = "
                f"{q.tolist()} (model and DH parameters differ?)"
            )

    # Collisions ------------------------------------------------------------------------------

    def in_collision(self, q: ArrayLike) -> bool:
        """Whether configuration ``q`` (6,) [rad] collides with itself or an obstacle."""
        return bool(
            pin.computeCollisions(
                self.model, self.data, self.geom, self.geom_data, _joint_vector(q), True
            )
        )

    def in_collision_many(self, Q: ArrayLike) -> NDArray[np.bool_]:
        """Collision flags for a batch of configurations (N, 6) -> (N,)."""
        Qa = _configurations(Q)
        args = (self.model, self.data, self.geom, self.geom_data)
        return np.fromiter(
            (pin.computeCollisions(*args, q, True) for q in Qa), dtype=bool, count=len(Qa)
        )

    def first_collision(self, Q: ArrayLike) -> int | None:
        """Index of the first colliding configuration of a batch (N, 6), ``None`` when all are free.

        Checks every configuration with coal, in order, and stops at the first hit: the exact
        reference that :meth:`first_collisions` reproduces with a broad phase.
        """
        args = (self.model, self.data, self.geom, self.geom_data)
        for i, q in enumerate(_configurations(Q)):
            if pin.computeCollisions(*args, q, True):
                return i
        return None

    def first_collisions(
        self, Q: ArrayLike, starts: Sequence[int] | NDArray[np.int_]
    ) -> list[int | None]:
        """:meth:`first_collision` of each run ``Q[starts[e] : starts[e + 1]]`` (the last to the
        end), the same indices, with coal only on the pairs a capsule broad phase cannot clear
        (:mod:`.collision_check`)."""
        return self._checker.first_collisions(_configurations(Q), starts)

    def colliding_pairs(self, q: ArrayLike) -> list[tuple[str, str]]:
        """Names of every pair of geometries in collision at ``q`` (empty when free); coal decides
        only the pairs the broad phase cannot clear (:mod:`.collision_check`)."""
        objs, pairs = self.geom.geometryObjects, self.geom.collisionPairs
        return [
            (objs[pairs[k].first].name, objs[pairs[k].second].name)
            for k in self._checker.colliding_pairs(_joint_vector(q))
        ]


__all__ = ["UR5"]
