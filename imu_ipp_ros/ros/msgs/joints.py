"""sensor_msgs/JointState and trajectory_msgs/JointTrajectory.

Joint positions are [rad], velocities [rad/s], accelerations [rad/s^2]; a trajectory's points are
timed from its ``header.stamp`` (0 = "start now" for the UR driver).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ...core.checks import Array, check_array
from ...core.errors import InputError, TimestampError
from .time import duration_from_sec, duration_to_sec, header, time_to_sec

__all__ = [
    "JointStateSample",
    "JointTrajectoryPoints",
    "joint_state_from_msg",
    "joint_state_to_msg",
    "joint_trajectory_from_msg",
    "joint_trajectory_to_msg",
]


@dataclass(frozen=True)
class JointStateSample:
    """Joint positions (and velocities) in a requested joint order.

    Attributes:
        t: Stamp [s].
        q: Positions [rad], (J,).
        qd: Velocities [rad/s], (J,), or None when the message has none.
    """

    t: float
    q: Array
    qd: Array | None


@dataclass(frozen=True)
class JointTrajectoryPoints:
    """A trajectory_msgs/JointTrajectory as arrays, in the message's joint order.

    Attributes:
        names: Joint names, length J.
        stamp: ``header.stamp`` [s]; 0 means "start now".
        t: ``time_from_start`` of each point [s], (N,), strictly increasing.
        q: Positions [rad], (N, J).
        qd: Velocities [rad/s], (N, J).
        qdd: Accelerations [rad/s^2], (N, J).
    """

    names: tuple[str, ...]
    stamp: float
    t: Array
    q: Array
    qd: Array
    qdd: Array


def joint_state_to_msg(
    t: float, names: Sequence[str], q: ArrayLike, qd: ArrayLike | None = None
) -> JointState:
    """Joint positions [rad] (and velocities [rad/s]) -> sensor_msgs/JointState."""
    q = check_array("joint positions", q, (len(names),))
    msg = JointState(header=header(t, ""), name=list(names), position=q.tolist())
    if qd is not None:
        msg.velocity = check_array("joint velocities", qd, (len(names),)).tolist()
    return msg


def joint_state_from_msg(msg: JointState, names: Sequence[str]) -> JointStateSample:
    """sensor_msgs/JointState -> :class:`JointStateSample` reordered to ``names``.

    Raises:
        InputError: A joint of ``names`` is missing, or position/velocity lengths differ from name.
        NonFiniteError: NaN/inf in a needed position or velocity.
    """
    index = {n: i for i, n in enumerate(msg.name)}
    missing = [n for n in names if n not in index]
    if missing:
        raise InputError(f"joint_states is missing joints {missing} (has {list(msg.name)})")
    if len(msg.position) != len(msg.name):
        raise InputError(
            f"joint_states has {len(msg.name)} names but {len(msg.position)} positions"
        )
    order = [index[n] for n in names]
    q = check_array("joint_states position", np.asarray(msg.position, dtype=np.float64)[order])
    qd = None
    if len(msg.velocity) > 0:
        if len(msg.velocity) != len(msg.name):
            raise InputError(
                f"joint_states has {len(msg.name)} names but {len(msg.velocity)} velocities"
            )
        qd = check_array("joint_states velocity", np.asarray(msg.velocity, dtype=np.float64)[order])
    return JointStateSample(time_to_sec(msg.header.stamp), q, qd)


def joint_trajectory_to_msg(
    names: Sequence[str],
    t_from_start: ArrayLike,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    stamp: float = 0.0,
) -> JointTrajectory:
    """Timed joint samples -> trajectory_msgs/JointTrajectory.

    Args:
        names: Joint names, length J.
        t_from_start: Times from ``stamp`` [s], (N,), strictly increasing, >= 0.
        q: Positions [rad], (N, J).
        qd: Velocities [rad/s], (N, J).
        qdd: Accelerations [rad/s^2], (N, J).
        stamp: Header stamp [s]; 0 means "start now" for the UR driver.

    Raises:
        InputError, NonFiniteError, TimestampError: bad shapes, NaN, non-increasing times.
    """
    t = check_array("time_from_start", t_from_start)
    n, j = t.shape[0] if t.ndim == 1 else -1, len(names)
    if t.ndim != 1 or n == 0:
        raise InputError(f"time_from_start must be a non-empty 1-D array, got shape {t.shape}")
    if t[0] < 0.0 or np.any(np.diff(t) <= 0.0):
        raise TimestampError("time_from_start must be >= 0 and strictly increasing")
    Q = check_array("positions", q, (n, j))
    Qd = check_array("velocities", qd, (n, j))
    Qdd = check_array("accelerations", qdd, (n, j))
    msg = JointTrajectory(header=header(stamp, ""), joint_names=list(names))
    msg.points = [
        JointTrajectoryPoint(
            positions=Q[i].tolist(),
            velocities=Qd[i].tolist(),
            accelerations=Qdd[i].tolist(),
            time_from_start=duration_from_sec(float(t[i])),
        )
        for i in range(n)
    ]
    return msg


def joint_trajectory_from_msg(msg: JointTrajectory) -> JointTrajectoryPoints:
    """trajectory_msgs/JointTrajectory -> :class:`JointTrajectoryPoints`.

    Missing velocities/accelerations are returned as zeros only when *all* points lack them; a
    partial set is an error.

    Raises:
        InputError, NonFiniteError, TimestampError: as :func:`joint_trajectory_to_msg`.
    """
    names = tuple(msg.joint_names)
    j = len(names)
    if not msg.points:
        raise InputError("joint trajectory has no points")
    t = np.array([duration_to_sec(p.time_from_start) for p in msg.points])
    if np.any(np.diff(t) <= 0.0):
        raise TimestampError("joint trajectory time_from_start is not strictly increasing")

    def field(attr: str) -> Array:
        rows = [list(getattr(p, attr)) for p in msg.points]
        if all(len(r) == 0 for r in rows) and attr != "positions":
            return np.zeros((len(rows), j))
        if any(len(r) != j for r in rows):
            raise InputError(f"joint trajectory {attr} must have {j} values in every point")
        return check_array(f"joint trajectory {attr}", rows)

    return JointTrajectoryPoints(
        names,
        time_to_sec(msg.header.stamp),
        t,
        field("positions"),
        field("velocities"),
        field("accelerations"),
    )
