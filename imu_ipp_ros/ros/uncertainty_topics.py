"""Plot-ready uncertainty topics derived from ``/estimator/covariance`` for a recording.

A plot panel (Foxglove's, PlotJuggler's) reads one field per series and cannot sum the diagonal
of the 21x21 covariance, so the demo's recording carries two derived topics beside it, written by
:meth:`~imu_ipp_ros.ros.mcap_recorder.McapRecorder.derive` at each covariance's log time:

- ``/demo/bias_trace`` (``std_msgs/Float64``): ``tr(P_b)``, the trace of the accelerometer- and
  gyro-bias blocks [(m/s^2)^2 + (rad/s)^2], the quantity the adaptive cost drives down first;
- ``/demo/position_std`` (``geometry_msgs/Vector3``): the position standard deviation per axis
  ``sqrt(P_rr)`` in the world frame [m].
"""

from __future__ import annotations

import struct
from typing import TYPE_CHECKING

import numpy as np
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray

from ..core.errors import BagError
from ..core.estimation.state import BIAS, POSITION
from . import topics
from .msgs import covariance_from_msg

if TYPE_CHECKING:
    from .mcap_recorder import McapRecorder

__all__ = ["CHANNELS", "record_uncertainty", "uncertainty_messages"]

CHANNELS = {
    topics.BIAS_TRACE: "std_msgs/msg/Float64",
    topics.POSITION_STD: "geometry_msgs/msg/Vector3",
}
"""Derived topic -> its message type."""

_CDR_LE = b"\x00\x01\x00\x00"  # encapsulation header; a float64 at offset 0 needs no padding


def uncertainty_messages(data: bytes) -> list[tuple[str, bytes]]:
    """The two derived messages (CDR) of one serialized ``/estimator/covariance``.

    Raises:
        BagError: the bytes are not a Float64MultiArray.
        InputError, NonFiniteError, CovarianceError: not a valid 21x21 covariance.
    """
    try:
        msg = deserialize_message(data, Float64MultiArray)
    except Exception as err:  # rclpy raises bare exceptions of its C layer
        raise BagError(f"covariance does not decode: {err}") from err
    d = np.diag(covariance_from_msg(msg))
    return [
        (topics.BIAS_TRACE, _CDR_LE + struct.pack("<d", float(d[BIAS].sum()))),
        (topics.POSITION_STD, _CDR_LE + struct.pack("<3d", *np.sqrt(d[POSITION]).tolist())),
    ]


def record_uncertainty(recorder: McapRecorder) -> None:
    """Make ``recorder`` write both derived topics for every ``/estimator/covariance`` it records.
    Call before :meth:`~McapRecorder.discover`."""
    for topic, type_name in CHANNELS.items():
        recorder.add_channel(topic, type_name)
    recorder.derive(topics.COVARIANCE, uncertainty_messages)
