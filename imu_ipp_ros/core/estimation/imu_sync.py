"""Unite separate gyroscope and accelerometer streams (RealSense ``gyro/sample``, ``accel/sample``).

The RealSense driver publishes the two sensors as separate sensor_msgs/Imu streams at different
rates (e.g. gyro 200/400 Hz, accel 63/250 Hz). :class:`GyroAccelSync` emits one united sample per
gyro sample, with the accelerometer linearly interpolated onto the gyro time, as soon as an accel
sample at or after that time has arrived (like the driver's ``unite_imu_method: linear_interpolation``).
Gyro samples older than the first accel sample are dropped; each stream must be in time order
(a sample going back in time is rejected with ``TimestampError``), but either may run ahead of
the other. No ROS types: plain floats and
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

    Either stream may run ahead of the other (a node handles its two subscriptions in whatever
    order the executor takes them, and under load one backlog is drained before the other): every
    accel sample is kept until no pending or future gyro sample can need it, so a gyro sample is
    interpolated between the two accel samples that bracket it whenever they arrive.

    Args:
        max_buffer: Most samples of either stream held while waiting for the other (the oldest
            are dropped, and counted in :attr:`dropped`).
    """

    def __init__(self, max_buffer: int = 5000) -> None:
        self._gyro: deque[tuple[float, Array]] = deque()
        self._accel: deque[tuple[float, Array]] = deque()
        self._max = max_buffer
        self._last_gyro_t = -np.inf
        self.dropped = 0
        """Gyro samples that could not be interpolated (older than the accel data held)."""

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
        if len(self._accel) > self._max:
            self._accel.popleft()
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
        if len(self._gyro) > self._max:
            self._gyro.popleft()
            self.dropped += 1
        return self._drain()

    def _drain(self) -> list[tuple[float, Array, Array]]:
        out: list[tuple[float, Array, Array]] = []
        accel = self._accel
        while self._gyro and accel and self._gyro[0][0] <= accel[-1][0]:
            t, w = self._gyro.popleft()
            # Accel samples before the bracket of t are never needed again: gyro times increase.
            while len(accel) >= 2 and accel[1][0] <= t:
                accel.popleft()
            t_old, a_old = accel[0]
            if t < t_old:
                self.dropped += 1  # before the accel data we hold: cannot interpolate
                continue
            if t == t_old or len(accel) == 1:
                out.append((t, a_old, w))
                continue
            t_new, a_new = accel[1]
            s = (t - t_old) / (t_new - t_old)
            out.append((t, a_old + s * (a_new - a_old), w))
        return out
