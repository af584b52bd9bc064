"""The arm's coordinate-frame tree, as ``robot_state_publisher`` would publish it, from Pinocchio FK.

The tree is the URDF's joint tree (``world`` -> ``base_link`` -> every link -> ``tool0``) extended by
the sensor frames of the arm configuration: ``tool0`` -> ``imu`` (the mount ``T_tool0_imu``) ->
``camera`` (``T_imu_camera``). Edges of fixed joints (and the two sensor edges) never change: they
are :attr:`FrameTree.static`. The six revolute joints give the :meth:`FrameTree.moving` edges,
each the pose of the child link in its parent link, ``T_parent_child(q) = oMf[parent]^-1 oMf[child]``
from one Pinocchio forward-kinematics pass. The structure (which link hangs from which) is read
from the URDF itself, so a frame name is exactly what a URDF viewer (Foxglove, RViz) expects.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from imu_ipp_ros.core.errors import ConfigError, InputError

from ..checks import Array
from .description import URDF_NAME

if TYPE_CHECKING:
    from .ur5 import UR5

IMU_FRAME = "imu"
CAMERA_FRAME = "camera"
FLANGE_FRAME = "tool0"


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` of a URDF.

    Attributes:
        name: Joint name.
        kind: URDF joint type (``revolute``, ``fixed``, ...).
        parent: Parent link.
        child: Child link.
    """

    name: str
    kind: str
    parent: str
    child: str


@dataclass(frozen=True)
class FrameTransform:
    """Pose of ``child`` in ``parent``, ``T_parent_child`` (4, 4)."""

    parent: str
    child: str
    T: Array


def urdf_joints(urdf: str | Path) -> tuple[UrdfJoint, ...]:
    """The joints of the URDF file ``urdf``, in file order.

    Raises:
        ConfigError: the file is not XML or a joint lacks its parent or child link.
    """
    try:
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError) as err:
        raise ConfigError(f"cannot read the URDF {urdf}: {err}") from err
    out = []
    for joint in root.findall("joint"):  # the robot's own (a <transmission> names joints too)
        parent, child = joint.find("parent"), joint.find("child")
        if (
            parent is None
            or child is None
            or "link" not in parent.attrib
            or ("link" not in child.attrib)
        ):
            raise ConfigError(f"URDF {urdf}: joint {joint.get('name')!r} lacks parent/child link")
        out.append(
            UrdfJoint(joint.attrib["name"], joint.attrib["type"], parent.attrib["link"],
                      child.attrib["link"])
        )  # fmt: skip
    return tuple(out)


class FrameTree:
    """The frame tree of ``arm`` (module docstring).

    Args:
        arm: The UR5 with its mount; its Pinocchio model is used (with a data of this tree's own,
            so FK here never disturbs the arm's).
    """

    def __init__(self, arm: UR5) -> None:
        self.model = arm.model
        self._data = arm.model.createData()
        self.urdf = arm.description_dir / URDF_NAME
        joints = urdf_joints(self.urdf)
        missing = sorted({j.child for j in joints} - {f.name for f in arm.model.frames})
        if missing:
            raise ConfigError(f"links {missing} of {self.urdf} are not frames of the arm model")
        self.joint_names: tuple[str, ...] = tuple(j.name for j in joints if j.kind != "fixed")
        self._moving = tuple((j.parent, j.child) for j in joints if j.kind != "fixed")
        self._moving_joints, self._left, self._right = self._joint_factors()
        fk = self._placements(arm.home)
        static = [
            FrameTransform(j.parent, j.child, _relative(fk, self.model, j.parent, j.child))
            for j in joints
            if j.kind == "fixed"
        ]
        static.append(FrameTransform(FLANGE_FRAME, IMU_FRAME, _frozen(arm.mount)))
        static.append(FrameTransform(IMU_FRAME, CAMERA_FRAME, _frozen(arm.config.T_imu_camera)))
        self.static: tuple[FrameTransform, ...] = tuple(static)
        children = [t.child for t in self.static] + [c for _, c in self._moving]
        parents = {t.parent for t in self.static} | {p for p, _ in self._moving}
        roots = sorted(parents - set(children))
        if len(roots) != 1 or len(set(children)) != len(children):
            raise ConfigError(f"{self.urdf} is not one tree: roots {roots}")
        self.root: str = roots[0]
        parent_of = {
            c: p for p, c in [(t.parent, t.child) for t in self.static] + list(self._moving)
        }
        order = [self.root]
        for frame in order:  # breadth first from the root: parents before children
            order += [c for c, p in parent_of.items() if p == frame]
        self.frames: tuple[str, ...] = tuple(order)

    def _joint_factors(self) -> tuple[list[int], Array, Array]:
        """Per revolute edge: the child's joint, ``placement(parent)^-1`` and ``placement(child)``.

        Raises:
            ConfigError: the parent link does not sit on the child joint's parent joint.
        """
        joints, left, right = [], [], []
        for parent, child in self._moving:
            fp = self.model.frames[self.model.getFrameId(parent)]
            fc = self.model.frames[self.model.getFrameId(child)]
            if fp.parentJoint != self.model.parents[fc.parentJoint]:
                raise ConfigError(f"link {parent!r} is not on the parent joint of {child!r}")
            joints.append(int(fc.parentJoint))
            left.append(fp.placement.inverse().homogeneous)
            right.append(fc.placement.homogeneous)
        return joints, np.array(left), np.array(right)

    def _check_q(self, q: ArrayLike) -> None:
        qa = np.asarray(q, dtype=np.float64)
        if qa.shape != (self.model.nq,) or not np.all(np.isfinite(qa)):
            raise InputError(
                f"q must be {self.model.nq} finite joint angles [rad], got {np.asarray(q).tolist()}"
            )

    def _placements(self, q: ArrayLike) -> list[pin.SE3]:
        self._check_q(q)
        pin.framesForwardKinematics(self.model, self._data, np.asarray(q, dtype=np.float64))
        return list(self._data.oMf)

    def moving(self, q: ArrayLike) -> list[FrameTransform]:
        """The revolute-joint edges at joint angles ``q`` (6,) [rad] (URDF joint order)."""
        T = self.moving_matrices(q)
        return [FrameTransform(p, c, T[k]) for k, (p, c) in enumerate(self._moving)]

    def moving_matrices(self, q: ArrayLike) -> Array:
        """``T_parent_child`` of the revolute-joint edges at ``q``, (6, 4, 4) (URDF joint order)."""
        self._check_q(q)
        pin.forwardKinematics(self.model, self._data, np.asarray(q, dtype=np.float64))
        # T_parent_child = placement(parent)^-1 liMi[joint] placement(child): the joint's motion
        # relative to its parent joint, between the two links' constant placements on their joints.
        li = np.array([self._data.liMi[j].homogeneous for j in self._moving_joints])
        return self._left @ li @ self._right

    @property
    def moving_edges(self) -> tuple[tuple[str, str], ...]:
        """``(parent, child)`` of each revolute joint, URDF joint order."""
        return self._moving

    def poses(self, q: ArrayLike, frames: tuple[str, ...]) -> Array:
        """Poses of ``frames`` in ``base_link``'s parent (the root) at ``q``, (len(frames), 4, 4).

        Composed from :meth:`moving` and :attr:`static` (what a TF listener would compute).
        """
        edges = {t.child: t for t in (*self.static, *self.moving(q))}
        out = np.empty((len(frames), 4, 4))
        for k, frame in enumerate(frames):
            if frame != self.root and frame not in edges:
                raise InputError(f"unknown frame {frame!r}; frames: {list(self.frames)}")
            T = np.eye(4)
            while frame != self.root:
                T = edges[frame].T @ T
                frame = edges[frame].parent
            out[k] = T
        return out


def _relative(fk: list[pin.SE3], model: pin.Model, parent: str, child: str) -> Array:
    T = fk[model.getFrameId(parent)].inverse() * fk[model.getFrameId(child)]
    return _frozen(T.homogeneous)


def _frozen(T: ArrayLike) -> Array:
    out = np.array(T, dtype=np.float64)
    out.setflags(write=False)
    return out
