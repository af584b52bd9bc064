"""sensor_msgs/CameraInfo: pinhole intrinsics of a calibrated camera."""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass

import numpy as np
from sensor_msgs.msg import CameraInfo

from ...core.checks import Array, check_array
from ...core.errors import InputError
from .fields import check_frame
from .time import header

__all__ = ["CameraIntrinsics", "camera_info_from_msg", "camera_info_to_msg"]


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics from sensor_msgs/CameraInfo.

    Attributes:
        width: Image width [px].
        height: Image height [px].
        K: Camera matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] [px], (3, 3).
        D: Distortion coefficients, (k,).
        distortion_model: e.g. ``plumb_bob``.
        frame_id: Optical frame.
    """

    width: int
    height: int
    K: Array
    D: Array
    distortion_model: str
    frame_id: str


def camera_info_from_msg(
    msg: CameraInfo, frames: Collection[str] | None = None
) -> CameraIntrinsics:
    """sensor_msgs/CameraInfo -> :class:`CameraIntrinsics`.

    Raises:
        InputError: Zero image size or non-positive focal length (an uncalibrated camera).
        NonFiniteError: NaN in K or D.
    """
    frame = check_frame("camera_info header.frame_id", msg.header.frame_id, frames)
    K = check_array("camera_info K", np.reshape(msg.k, (3, 3)))
    D = check_array("camera_info D", np.asarray(msg.d, dtype=np.float64))
    if msg.width == 0 or msg.height == 0:
        raise InputError(f"camera_info image size {msg.width}x{msg.height} must be positive")
    if K[0, 0] <= 0.0 or K[1, 1] <= 0.0 or K[2, 2] != 1.0:
        raise InputError(
            f"camera_info K = {K.ravel().tolist()} is not calibrated (fx, fy > 0, K[2,2] = 1)"
        )
    return CameraIntrinsics(int(msg.width), int(msg.height), K, D, msg.distortion_model, frame)


def camera_info_to_msg(cam: CameraIntrinsics, t: float = 0.0) -> CameraInfo:
    """:class:`CameraIntrinsics` -> sensor_msgs/CameraInfo (R = I, P = [K | 0])."""
    K = check_array("K", cam.K, (3, 3))
    P = np.zeros((3, 4))
    P[:, :3] = K
    return CameraInfo(
        header=header(t, cam.frame_id),
        width=cam.width,
        height=cam.height,
        distortion_model=cam.distortion_model,
        d=check_array("D", cam.D).tolist(),
        k=K.ravel(),
        r=np.eye(3).ravel(),
        p=P.ravel(),
    )
