"""Range and pinhole sensor models: predictions from first principles, Jacobians by finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import NonFiniteError, SensorError
from imu_ipp_ros.core.estimation.sensors import Measurement, PinholeCamera, RangeSensor

RNG = np.random.default_rng(7)
POSE_R = np.array([0.3, -0.2, 0.5])
POSE_ROT = so3.exp([0.2, -0.4, 0.9])
C = np.array([0.05, -0.03, 0.08])
R_IS = so3.exp([0.1, 0.2, -0.15])


def _perturbed_prediction(sensor, dx: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Prediction at the pose ⊞ dx (right perturbations of R and R_IS), all landmarks, flattened."""
    r = POSE_R + dx[0:3]
    R = POSE_ROT @ so3.exp(dx[6:9])
    c = C + dx[15:18]
    R_IS_p = R_IS @ so3.exp(dx[18:21])
    z, _, _ = sensor.model(r[None], R[None], c, R_IS_p)
    return z[0].reshape(-1)


def _numeric_jacobian(sensor) -> np.ndarray:  # type: ignore[no-untyped-def]
    h = 1e-6
    cols = []
    for i in range(21):
        e = np.zeros(21)
        e[i] = h
        cols.append(
            (_perturbed_prediction(sensor, e) - _perturbed_prediction(sensor, -e)) / (2 * h)
        )
    return np.stack(cols, axis=1)


def _camera_landmarks(n: int) -> np.ndarray:
    """Landmarks in front of the camera at POSE: spread in the image, 1-4 m deep."""
    q = np.column_stack(
        [RNG.uniform(-0.5, 0.5, n), RNG.uniform(-0.4, 0.4, n), RNG.uniform(1, 4, n)]
    )
    R_WS = POSE_ROT @ R_IS
    return (POSE_R + POSE_ROT @ C) + q @ R_WS.T


def test_range_prediction_is_the_distance_from_the_sensor_origin() -> None:
    """ρ = ‖l - (r + R c)‖ for every landmark, and out-of-range landmarks are invisible."""
    lm = RNG.uniform(-3, 3, (10, 3))
    sensor = RangeSensor(lm, max_range=3.0)
    z, _, visible = sensor.model(POSE_R[None], POSE_ROT[None], C, R_IS)
    origin = POSE_R + POSE_ROT @ C
    expected = np.sqrt(((lm - origin) ** 2).sum(axis=1))
    np.testing.assert_allclose(z[0, :, 0], expected, atol=1e-14)
    np.testing.assert_array_equal(visible[0], expected <= 3.0)


def test_range_jacobian_matches_central_finite_differences() -> None:
    """H of the range model (21 columns, right perturbations) equals central differences."""
    sensor = RangeSensor(RNG.uniform(-3, 3, (6, 3)))
    _, H, _ = sensor.model(POSE_R[None], POSE_ROT[None], C, R_IS)
    H = H[0].reshape(-1, 21)
    np.testing.assert_allclose(H, _numeric_jacobian(sensor), atol=1e-8)
    untouched = [i for i in range(21) if i not in sensor.state_columns]
    assert np.all(H[:, untouched] == 0)


def test_camera_prediction_is_the_pinhole_projection_in_the_sensor_frame() -> None:
    """(u, v) = (fx x/z + cx, fy y/z + cy) of the landmark in S = (r + R c, R R_IS)."""
    lm = _camera_landmarks(8)
    cam = PinholeCamera(lm, fx=400.0, fy=390.0, cx=330.0, cy=250.0)
    z, _, visible = cam.model(POSE_R[None], POSE_ROT[None], C, R_IS)
    R_WS = POSE_ROT @ R_IS
    q = (lm - (POSE_R + POSE_ROT @ C)) @ R_WS  # rows: R_WSᵀ (l - p_S)
    expected = np.column_stack([400 * q[:, 0] / q[:, 2] + 330, 390 * q[:, 1] / q[:, 2] + 250])
    np.testing.assert_allclose(z[0], expected, atol=1e-9)
    assert visible.all()


def test_camera_jacobian_matches_central_finite_differences() -> None:
    """H of the pinhole model (u and v rows, 21 columns incl. δc and δz) equals central differences."""
    cam = PinholeCamera(_camera_landmarks(5))
    _, H, _ = cam.model(POSE_R[None], POSE_ROT[None], C, R_IS)
    np.testing.assert_allclose(H[0].reshape(-1, 21), _numeric_jacobian(cam), rtol=1e-6, atol=1e-4)


def test_camera_sees_only_landmarks_in_front_and_inside_the_image() -> None:
    """A landmark behind the camera or outside the field of view is not visible."""
    R_WS = POSE_ROT @ R_IS
    origin = POSE_R + POSE_ROT @ C
    q = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, -2.0], [5.0, 0.0, 2.0], [0.0, -3.0, 2.0]])
    cam = PinholeCamera(origin + q @ R_WS.T)
    _, _, visible = cam.model(POSE_R[None], POSE_ROT[None], C, R_IS)
    np.testing.assert_array_equal(visible[0], [True, False, False, False])


def test_batched_linearization_equals_per_pose_models() -> None:
    """linearize over B poses stacks the per-pose Jacobians; camera rows are (u, v) per landmark."""
    poses_r = POSE_R + RNG.normal(0, 0.05, (4, 3))
    poses_R = POSE_ROT @ so3.exp(RNG.normal(0, 0.05, (4, 3)))
    for sensor in (RangeSensor(RNG.uniform(-3, 3, (5, 3))), PinholeCamera(_camera_landmarks(5))):
        H, noise_var, visible = sensor.linearize(poses_r, poses_R, C, R_IS)
        for b in range(4):
            _, Hb, vb = sensor.model(poses_r[b : b + 1], poses_R[b : b + 1], C, R_IS)
            np.testing.assert_array_equal(H[b], Hb[0].reshape(-1, 21))
            np.testing.assert_array_equal(visible[b], np.repeat(vb[0], sensor.dim))
        assert noise_var.shape == (5 * sensor.dim,)


def test_measurements_carry_the_ids_of_visible_landmarks_with_the_noise_std() -> None:
    """measure() returns visible ids only, with residuals of std 0.02 m (range)."""
    lm = np.vstack([RNG.uniform(-2, 2, (400, 3)), [[50.0, 0, 0]]])
    sensor = RangeSensor(lm, ids=np.arange(100, 501), max_range=10.0)
    m = sensor.measure(POSE_R, POSE_ROT, C, R_IS, np.random.default_rng(0))
    assert 500 not in m.ids and m.ids.size == 400
    z, _, _ = sensor.model(POSE_R[None], POSE_ROT[None], C, R_IS)
    resid = m.z[:, 0] - z[0, sensor.select(m.ids), 0]
    assert 0.017 < resid.std() < 0.023


def test_bad_sensor_configurations_and_measurements_raise_sensor_errors() -> None:
    """Empty maps, duplicate or unknown ids and NaN measurements are rejected by message."""
    with pytest.raises(SensorError, match="landmarks is empty"):
        RangeSensor(np.zeros((0, 3)))
    with pytest.raises(SensorError, match="landmarks is empty"):
        PinholeCamera(np.zeros((0, 3)))
    with pytest.raises(SensorError, match=r"landmark ids must be unique, got \[1, 1\]"):
        RangeSensor(np.zeros((2, 3)), ids=[1, 1])
    with pytest.raises(SensorError, match="unknown landmark id 9"):
        RangeSensor(np.zeros((2, 3))).select(np.array([0, 9]))
    with pytest.raises(SensorError, match="noise_std must be a finite number > 0"):
        RangeSensor(np.zeros((1, 3)), noise_std=0.0)
    with pytest.raises(SensorError, match="fx must be a finite number > 0"):
        PinholeCamera(np.ones((1, 3)), fx=-1.0)
    with pytest.raises(NonFiniteError, match="landmark id 4 is"):
        Measurement(np.array([3, 4]), np.array([1.0, np.nan]))
