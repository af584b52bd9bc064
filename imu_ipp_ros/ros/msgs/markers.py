"""visualization_msgs/MarkerArray: the planner's tree and chosen branch for RViz and Foxglove."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from numpy.typing import ArrayLike
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ...core.checks import Array, check_array
from ...core.errors import InputError
from .time import header

__all__ = ["tree_to_markers"]

_TREE_RGB = (0.6, 0.6, 0.6)  # grey: every edge
_BRANCH_RGB = (0.1, 0.8, 0.2)  # green: the branch that is executed


def _line_marker(
    ident: int,
    ns: str,
    kind: int,
    pts: Array,
    rgb: tuple[float, float, float],
    t: float,
    frame_id: str,
) -> Marker:
    m = Marker(header=header(t, frame_id), ns=ns, id=ident, type=kind, action=Marker.ADD)
    m.pose.orientation.w = 1.0
    m.scale.x = 0.004 if kind == Marker.LINE_LIST else 0.01  # line width [m]
    m.color = ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=1.0)
    m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in pts]
    return m


def tree_to_markers(
    p: ArrayLike, parent: ArrayLike, branch: ArrayLike, frame_id: str, t: float = 0.0
) -> MarkerArray:
    """A planning tree and its chosen branch -> visualization_msgs/MarkerArray.

    Args:
        p: Node positions, (n, 3) [m].
        parent: Parent index per node, (n,), negative for the root.
        branch: Positions along the chosen branch, (m, 3) [m].
        frame_id: Frame of the positions.
        t: Stamp [s].

    Returns:
        Marker ``tree`` (id 0, LINE_LIST, one segment per edge, grey) and marker ``branch`` (id 1,
        LINE_STRIP, green), both with ``action = ADD``.

    Raises:
        InputError, NonFiniteError: positions not (n, 3), parents out of range, NaN.
    """
    P = check_array("tree positions", p)
    if P.ndim != 2 or P.shape[1] != 3:
        raise InputError(f"tree positions must have shape (n, 3), got {P.shape}")
    par = np.asarray(parent, dtype=np.int64).reshape(-1)
    if par.shape != (P.shape[0],) or np.any(par >= P.shape[0]):
        raise InputError(f"tree parents must be {P.shape[0]} indices < {P.shape[0]}")
    B = check_array("branch positions", branch).reshape(-1, 3)
    child = np.flatnonzero(par >= 0)
    ends = np.stack([P[par[child]], P[child]], axis=1).reshape(-1, 3)
    return MarkerArray(
        markers=[
            _line_marker(0, "tree", Marker.LINE_LIST, ends, _TREE_RGB, t, frame_id),
            _line_marker(1, "branch", Marker.LINE_STRIP, B, _BRANCH_RGB, t, frame_id),
        ]
    )
