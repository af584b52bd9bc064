"""Environment obstacles around the UR5 (table, boxes, keep-out zones) as coal collision geometry.

All obstacles are fixed in ``base_link`` (the arm's world frame ``W``). Each is a small frozen
dataclass validated on construction; :func:`obstacle_from_dict` reads one from its YAML mapping.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import coal
import numpy as np

from imu_ipp_ros.core.errors import ConfigError

from .. import so3
from ..checks import Array, check_vector


def placement(center: Array, rpy: Array) -> Array:
    """The pose (4, 4) in ``base_link`` of a body at ``center`` [m] turned by URDF ``rpy`` [rad]."""
    T = np.eye(4)
    T[:3, :3] = so3.matrix_from_rpy(rpy)
    T[:3, 3] = center
    return T


def _freeze_placement(obstacle: Box | Cylinder) -> None:
    """Check and freeze the centre, orientation and ignored links of a placed obstacle."""
    name = obstacle.name
    object.__setattr__(
        obstacle, "center", check_vector(f"obstacles.{name}.center", obstacle.center)
    )
    object.__setattr__(obstacle, "rpy", check_vector(f"obstacles.{name}.rpy", obstacle.rpy))
    object.__setattr__(obstacle, "ignore_links", tuple(obstacle.ignore_links))


@dataclass(frozen=True)
class Box:
    """A box obstacle.

    Attributes:
        name: Identifier used in collision messages.
        size: Edge lengths along the box axes, (3,) [m], each > 0.
        center: Box centre in ``base_link``, (3,) [m].
        rpy: Box orientation as URDF roll, pitch, yaw, (3,) [rad].
        ignore_links: Robot links never checked against this obstacle.
    """

    name: str
    size: Array
    center: Array
    rpy: Array = field(default_factory=lambda: np.zeros(3))
    ignore_links: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        size = check_vector(f"obstacles.{self.name}.size", self.size)
        if np.any(size <= 0.0):
            raise ConfigError(
                f"obstacles.{self.name}.size must be positive edge lengths [m], got {size.tolist()}"
            )
        object.__setattr__(self, "size", size)
        _freeze_placement(self)

    def geometry(self) -> tuple[coal.CollisionGeometry, Array]:
        """The coal shape and its pose in ``base_link`` (4, 4)."""
        return coal.Box(*self.size), placement(self.center, self.rpy)


@dataclass(frozen=True)
class Cylinder:
    """A cylinder obstacle (e.g. the keep-out volume of a hanging cable).

    Attributes:
        name: Identifier used in collision messages.
        radius: Radius [m], > 0.
        length: Length along the cylinder's z axis [m], > 0.
        center: Centre in ``base_link``, (3,) [m].
        rpy: Orientation as URDF roll, pitch, yaw, (3,) [rad].
        ignore_links: Robot links never checked against this obstacle.
    """

    name: str
    radius: float
    length: float
    center: Array
    rpy: Array = field(default_factory=lambda: np.zeros(3))
    ignore_links: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for key in ("radius", "length"):
            value = float(getattr(self, key))
            if not np.isfinite(value) or value <= 0.0:
                raise ConfigError(f"obstacles.{self.name}.{key} must be > 0 [m], got {value}")
            object.__setattr__(self, key, value)
        _freeze_placement(self)

    def geometry(self) -> tuple[coal.CollisionGeometry, Array]:
        """The coal shape and its pose in ``base_link`` (4, 4)."""
        return coal.Cylinder(self.radius, self.length), placement(self.center, self.rpy)


@dataclass(frozen=True)
class HalfSpace:
    """The solid half-space ``{x : normal . x <= offset}`` (a table top seen from above).

    Attributes:
        name: Identifier used in collision messages.
        normal: Outward normal in ``base_link``, (3,), normalized on construction.
        offset: Signed distance of the boundary plane from the origin along ``normal`` [m].
        ignore_links: Robot links never checked against this obstacle (e.g. the base bolted to it).
    """

    name: str
    normal: Array
    offset: float
    ignore_links: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        normal = check_vector(f"obstacles.{self.name}.normal", self.normal)
        norm = float(np.linalg.norm(normal))
        if norm < 1e-9:
            raise ConfigError(f"obstacles.{self.name}.normal must be non-zero, got {normal}")
        unit = normal / norm
        unit.setflags(write=False)
        object.__setattr__(self, "normal", unit)
        offset = float(self.offset)
        if not np.isfinite(offset):
            raise ConfigError(f"obstacles.{self.name}.offset must be finite [m], got {offset}")
        object.__setattr__(self, "offset", offset)
        object.__setattr__(self, "ignore_links", tuple(self.ignore_links))

    def geometry(self) -> tuple[coal.CollisionGeometry, Array]:
        """The coal shape and its pose in ``base_link`` (4, 4) (identity: the shape is global)."""
        return coal.Halfspace(self.normal, self.offset), np.eye(4)


Obstacle = Box | Cylinder | HalfSpace

_KINDS: dict[str, type[Box] | type[Cylinder] | type[HalfSpace]] = {
    "box": Box,
    "cylinder": Cylinder,
    "halfspace": HalfSpace,
}


def obstacle_from_dict(name: str, spec: Mapping[str, Any]) -> Obstacle:
    """Build one obstacle from its YAML mapping ``{type: box|cylinder|halfspace, ...}``.

    Raises:
        ConfigError: unknown type, missing or unknown keys, or invalid values (negative sizes, ...).
    """
    if not isinstance(spec, Mapping):
        raise ConfigError(f"obstacles.{name} must be a mapping, got {spec!r}")
    kind = spec.get("type")
    if kind not in _KINDS:
        raise ConfigError(f"obstacles.{name}.type must be one of {sorted(_KINDS)}, got {kind!r}")
    cls = _KINDS[kind]
    fields = set(cls.__dataclass_fields__) - {"name"}
    kwargs = {k: v for k, v in spec.items() if k != "type"}
    unknown = sorted(set(kwargs) - fields)
    if unknown:
        raise ConfigError(f"obstacles.{name} has unknown keys {unknown}; allowed: {sorted(fields)}")
    try:
        return cls(name=name, **kwargs)
    except TypeError as err:
        raise ConfigError(f"obstacles.{name}: {err}") from err
