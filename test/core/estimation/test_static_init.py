"""Static initialisation: gravity alignment and gyro bias, on simulated data and a real bag."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from motions import still
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import EstimationError, InputError, NonFiniteError
from imu_ipp_ros.core.estimation.imu import ImuNoise, simulate_imu
from imu_ipp_ros.core.estimation.static_init import static_initialization


def _first_seconds(bag: Path, topic: str, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Accelerometer and gyro readings of the first ``seconds`` of ``topic`` (header stamps)."""
    t, accel, gyro = [], [], []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        for conn, _, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, conn.msgtype)
            t.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
            a, w = msg.linear_acceleration, msg.angular_velocity
            accel.append([a.x, a.y, a.z])
            gyro.append([w.x, w.y, w.z])
            if t[-1] - t[0] > seconds:
                break
    keep = np.asarray(t) - t[0] <= seconds
    return np.asarray(accel)[keep], np.asarray(gyro)[keep]


def test_static_initialization_finds_the_phidgets_imu_upside_down(bags_dir: Path) -> None:
    """First 2 s of phidgets_imu_upside_down: roll ≈ 180°, pitch small, bias = mean still gyro."""
    accel, gyro = _first_seconds(bags_dir / "phidgets_imu_upside_down", "/imu/data_raw", 2.0)
    assert len(accel) > 200
    init = static_initialization(accel, gyro)
    assert abs(abs(np.degrees(init.roll)) - 180.0) < 5.0
    assert abs(np.degrees(init.pitch)) < 5.0
    np.testing.assert_allclose(init.gyro_bias, gyro.mean(axis=0), rtol=1e-12)
    # The aligned orientation maps the measured specific force onto +z (opposite to gravity).
    f_world = init.R @ init.accel_mean
    np.testing.assert_allclose(f_world / np.linalg.norm(f_world), [0, 0, 1], atol=1e-12)


def test_static_initialization_recovers_simulated_roll_pitch_and_gyro_bias() -> None:
    """A still IMU at roll 20°, pitch -35° with noise: attitude within 0.2°, bias within 3σ/√N."""
    R_true = so3.exp([0, np.radians(-35), 0]) @ so3.exp([np.radians(20), 0, 0])
    b_w = np.array([0.01, -0.02, 0.003])
    imu = simulate_imu(
        still(2.0, R=R_true), ImuNoise(accel_bias_rw_std=0, gyro_bias_rw_std=0),
        np.random.default_rng(3), gyro_bias0=b_w,
    )  # fmt: skip
    init = static_initialization(imu.accel, imu.gyro)
    assert np.degrees(abs(init.roll - np.radians(20))) < 0.2
    assert np.degrees(abs(init.pitch + np.radians(35))) < 0.2
    tilt_err = np.linalg.norm(np.cross(init.R.T @ [0, 0, 1], R_true.T @ [0, 0, 1]))
    assert tilt_err < np.radians(0.2)
    np.testing.assert_allclose(init.gyro_bias, b_w, atol=3 * 0.0017 / np.sqrt(len(imu)))


def test_static_initialization_rejects_motion_nan_and_bad_shapes() -> None:
    """Non-gravity mean force, NaN samples and mismatched shapes are rejected by message."""
    g = np.tile([0.0, 0.0, 9.81], (10, 1))
    with pytest.raises(EstimationError, match=r"\|f\| = 12.81 m/s\^2 differs from gravity 9.81"):
        static_initialization(g + np.array([0.0, 0.0, 3.0]), np.zeros((10, 3)))
    bad = np.zeros((10, 3))
    bad[4, 1] = np.nan
    with pytest.raises(NonFiniteError, match=r"gyro sample 4 is \[0.0, nan, 0.0\]"):
        static_initialization(g, bad)
    with pytest.raises(InputError, match=r"must both have shape \(N >= 2, 3\)"):
        static_initialization(g, np.zeros((9, 3)))
