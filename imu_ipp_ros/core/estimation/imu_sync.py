"""Unite separate gyroscope and accelerometer streams (RealSense ``gyro/sample``, ``accel/sample``).

The RealSense driver publishes the two sensors as separate sensor_msgs/Imu streams at different
rates (e.g. gyro 200/400 Hz, accel 63/250 Hz). :class:`GyroAccelSync` emits one united sample per
gyro sample, with the accelerometer linearly interpolated onto the gyro time, as soon as an accel
sample at or after that time has arrived (like the driver's ``unite_imu_method: linear_interpolation``).
Gyro samples older than the first accel sample are dropped; both streams must be in time order
(a sample going back in time is rejected with ``TimestampError``). No ROS types: plain floats and
arrays, so the logic is tested without a node.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..checks import Array
from ..errors import TimestampError

__all__ = ["GyroAccelSync"]


class GyroAccelSync:
    """Interpolates accelerometer samples onto gyroscope times.

    Args:
        max_buffer: Most pending gyro samples kept while waiting for accel data (oldest dropped).
    """

    def __init__(self, max_buffer: int = 1000) -> None:
        self._gyro: deque[tuple[float, Array]] = deque(maxlen=max_buffer)
        self._accel: deque[tuple[float, Array]] = deque(maxlen=2)
        self._last_gyro_t = -np.inf

    def add_accel(self, t: float, accel: Array) -> list[tuple[float, Array, Array]]:
        """Add an accelerometer sample ``accel`` [m/s^2] at ``t`` [s].

        Returns:
            United samples ``(t, accel (3,), gyro (3,))`` now complete, in time order.

        Raises:
            TimestampError: ``t`` does not increase.
        """
        if self._accel and t <= self._accel[-1][0]:
            raise TimestampError(
                f"accel sample at {t:.9f} s does not follow the previous one at {self._accel[-1][0]:.9f} s"
            )
        self._accel.append((t, np.asarray(accel, dtype=np.float64)))
        return self._drain()

    def add_gyro(self, t: float, gyro: Array) -> list[tuple[float, Array, Array]]:
        """Add a gyroscope sample ``gyro`` [rad/s] at ``t`` [s]; returns completed samples.

        Raises:
            TimestampError: ``t`` does not increase.
        """
        if t <= self._last_gyro_t:
            raise TimestampError(
                f"gyro sample at {t:.9f} s does not follow the previous one at {self._last_gyro_t:.9f} s"
            )
        self._last_gyro_t = t
        self._gyro.append((t, np.asarray(gyro, dtype=np.float64)))
        return self._drain()

    def _drain(self) -> list[tuple[float, Array, Array]]:
        out: list[tuple[float, Array, Array]] = []
        if not self._accel:
            return out
        t_new, a_new = self._accel[-1]
        t_old, a_old = self._accel[0]
        while self._gyro and self._gyro[0][0] <= t_new:
            t, w = self._gyro.popleft()
            if t < t_old:
                continue  # before the accel data we hold: cannot interpolate
            s = 0.0 if t_new == t_old else (t - t_old) / (t_new - t_old)
            out.append((t, a_old + s * (a_new - a_old), w))
        return out
