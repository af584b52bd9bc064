"""core.estimation.imu_sync: accelerometer interpolated onto gyro times."""

from __future__ import annotations

import numpy as np
import pytest

from imu_ipp_ros.core.errors import TimestampError
from imu_ipp_ros.core.estimation.imu_sync import GyroAccelSync


def test_linear_accel_is_interpolated_exactly_onto_every_gyro_time() -> None:
    """With accel at 62.5 Hz following a linear signal and gyro at 200 Hz, every gyro sample
    inside the accel span comes out once, in order, with the exact linear accel value."""
    sync = GyroAccelSync()
    t_acc = 0.016 * np.arange(30) + 0.003
    t_gyr = 0.005 * np.arange(100)
    signal = lambda t: np.array([1.0 + 2.0 * t, -3.0 * t, 9.81])  # noqa: E731
    events = sorted([(t, "a") for t in t_acc] + [(t, "g") for t in t_gyr])
    out = []
    for t, kind in events:
        if kind == "a":
            out += sync.add_accel(t, signal(t))
        else:
            out += sync.add_gyro(t, np.array([t, 0.0, 0.0]))
    times = [t for t, _, _ in out]
    want = [t for t in t_gyr if t_acc[0] <= t <= t_acc[-1]]
    np.testing.assert_allclose(times, want)
    for t, a, w in out:
        np.testing.assert_allclose(a, signal(t), atol=1e-12)
        assert w[0] == t


def test_samples_going_back_in_time_are_rejected() -> None:
    """A gyro or accel stamp not after the previous one raises TimestampError."""
    sync = GyroAccelSync()
    sync.add_gyro(1.0, np.zeros(3))
    sync.add_accel(1.0, np.zeros(3))
    with pytest.raises(TimestampError, match=r"gyro sample at 0\.500000000 s does not follow"):
        sync.add_gyro(0.5, np.zeros(3))
    with pytest.raises(TimestampError, match=r"accel sample at 1\.000000000 s does not follow"):
        sync.add_accel(1.0, np.zeros(3))


@pytest.mark.parametrize("ahead", ["accel", "gyro"])
def test_either_stream_may_run_seconds_ahead_of_the_other(ahead: str) -> None:
    """The first 2 s of one stream delivered before anything of the other (a node draining one
    backlog first), then both in time order: every gyro sample inside the accel span comes out
    once, in order, with the exact linear accel value; only gyro samples before the first accel
    sample are dropped."""
    sync = GyroAccelSync()
    t_acc = 0.016 * np.arange(130) + 0.003
    t_gyr = 0.004 * np.arange(500)
    signal = lambda t: np.array([1.0 + 2.0 * t, -3.0 * t, 9.81])  # noqa: E731
    events = [(t, "a") for t in t_acc] + [(t, "g") for t in t_gyr]
    lead = [e for e in events if e[1] == ahead[0] and e[0] < 2.0]
    events = lead + sorted(e for e in events if e not in lead)
    out = []
    for t, kind in events:
        out += sync.add_accel(t, signal(t)) if kind == "a" else sync.add_gyro(t, [t, 0.0, 0.0])
    times = [t for t, _, _ in out]
    want = [t for t in t_gyr if t_acc[0] <= t <= t_acc[-1]]
    np.testing.assert_allclose(times, want)
    for t, a, w in out:
        np.testing.assert_allclose(a, signal(t), atol=1e-12)
        assert w[0] == t
    assert sync.dropped == sum(t < t_acc[0] for t in t_gyr) == 1
