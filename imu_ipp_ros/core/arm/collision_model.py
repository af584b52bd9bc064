"""The UR5's collision geometry: convex link hulls, the sensor payload and the obstacles, paired.

The URDF's collision meshes are replaced by their convex hulls (coal, qhull), which contain the
meshes (conservative) and make a full check of all pairs a few tens of microseconds; the sensor
payload box sits on the flange; the environment obstacles (``obstacles``) are fixed in
``base_link``. The SRDF's disabled pairs (adjacent links) are dropped with
``pin.removeCollisionPairs``, as are pairs that cannot change (two bodies on the same joint, a fixed
link against a fixed obstacle).
"""

from __future__ import annotations

from pathlib import Path

import coal
import pinocchio as pin

from ..errors import ConfigError
from .config import ArmConfig
from .description import SRDF_NAME, URDF_NAME
from .obstacles import Box

__all__ = ["build_collision_model"]


def build_collision_model(model: pin.Model, root: Path, config: ArmConfig) -> pin.GeometryModel:
    """The collision geometry of the arm described under ``root``, with every checked pair.

    Args:
        model: The kinematic model built from ``root``'s URDF.
        root: The ``ur_description`` folder.
        config: Payload and obstacles.

    Raises:
        ConfigError: an obstacle's ``ignore_links`` names a link without collision geometry.
    """
    urdf, srdf = root / URDF_NAME, root / SRDF_NAME
    # share/ is the package:// root the URDF's mesh paths start from.
    geom = pin.buildGeomFromUrdf(
        model, str(urdf), pin.GeometryType.COLLISION, package_dirs=[str(root.parents[2])]
    )
    for obj in geom.geometryObjects:
        if isinstance(obj.geometry, coal.BVHModelBase):
            obj.geometry.buildConvexHull(True, "Qt")
            obj.geometry = obj.geometry.convex
    geom.addAllCollisionPairs()
    pin.removeCollisionPairs(model, geom, str(srdf))
    links = list(range(geom.ngeoms))
    if config.payload is not None:
        links.append(_add_payload(model, geom, config.payload, links))
    _add_obstacles(model, geom, config, links)
    return geom


def _add_payload(model: pin.Model, geom: pin.GeometryModel, payload: Box, links: list[int]) -> int:
    """Add the sensor box on the flange, paired with every link not on the wrist-3 joint."""
    tool0 = model.getFrameId("tool0")
    wrist3 = model.frames[tool0].parentJoint
    T_joint_tool0 = pin.SE3(model.frames[tool0].placement)
    shape, T = payload.geometry()
    pid = int(
        geom.addGeometryObject(
            pin.GeometryObject("payload", wrist3, tool0, T_joint_tool0 * pin.SE3(T), shape)
        )
    )
    for i in links:
        if geom.geometryObjects[i].parentJoint < wrist3:
            geom.addCollisionPair(pin.CollisionPair(i, pid))
    return pid


def _add_obstacles(
    model: pin.Model, geom: pin.GeometryModel, config: ArmConfig, links: list[int]
) -> None:
    """Add the obstacles, each paired with every moving body not in its ``ignore_links``."""
    # Moving bodies by the names ignore_links uses: the URDF link, or "payload".
    bodies = {
        i: "payload" if geom.geometryObjects[i].name == "payload"
        else model.frames[geom.geometryObjects[i].parentFrame].name
        for i in links
        if geom.geometryObjects[i].parentJoint > 0
    }  # fmt: skip
    known = {model.frames[geom.geometryObjects[i].parentFrame].name for i in links}
    known |= set(bodies.values())
    for obstacle in config.obstacles:
        unknown = sorted(set(obstacle.ignore_links) - known)
        if unknown:
            raise ConfigError(
                f"obstacles.{obstacle.name}.ignore_links has unknown links {unknown}; "
                f"links with collision geometry: {sorted(known)}"
            )
        shape, T = obstacle.geometry()
        oid = geom.addGeometryObject(pin.GeometryObject(obstacle.name, 0, 0, pin.SE3(T), shape))
        for i, body in bodies.items():
            if body not in obstacle.ignore_links:
                geom.addCollisionPair(pin.CollisionPair(i, oid))
