"""core.estimation.pose_sensor: Jacobians against finite differences and the update against the textbook one."""

from __future__ import annotations

import numpy as np
import pytest

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import CovarianceError, SensorError
from imu_ipp_ros.core.estimation.eskf import ESKF, NominalState
from imu_ipp_ros.core.estimation.imu import ImuNoise
from imu_ipp_ros.core.estimation.pose_sensor import PoseSensor


def _setup(
    rng: np.random.Generator,
) -> tuple[PoseSensor, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    A = rng.standard_normal((6, 6))
    C = A @ A.T * 1e-3 + 1e-3 * np.eye(6)
    sensor = PoseSensor(rng.standard_normal(3), so3.exp(rng.standard_normal(3)), C)
    r, R = rng.standard_normal(3), so3.exp(rng.standard_normal(3))
    c, R_IS = 0.1 * rng.standard_normal(3), so3.exp(0.3 * rng.standard_normal(3))
    return sensor, r, R, c, R_IS


def _residual(
    sensor: PoseSensor, r: np.ndarray, R: np.ndarray, c: np.ndarray, R_IS: np.ndarray
) -> np.ndarray:
    """Unwhitened residual e = (p_S - p_m, Log(R_m^T R R_IS)), written out independently."""
    return np.concatenate([r + R @ c - sensor.p_m, so3.log(sensor.R_m.T @ R @ R_IS)])


def test_jacobian_matches_central_finite_differences() -> None:
    """L H equals the finite-difference derivative of the residual w.r.t. every error-state
    column (right perturbations of R and R_IS)."""
    rng = np.random.default_rng(0)
    sensor, r, R, c, R_IS = _setup(rng)
    _, H, _ = sensor.model(r[None], R[None], c, R_IS)
    J = np.linalg.cholesky(sensor.cov) @ H[0, 0]
    eps = 1e-6
    for k in range(21):
        d = np.zeros(21)
        d[k] = eps

        def perturbed(s: float, d: np.ndarray = d) -> np.ndarray:
            x = s * d
            return _residual(
                sensor, r + x[0:3], R @ so3.exp(x[6:9]), c + x[15:18], R_IS @ so3.exp(x[18:21])
            )

        fd = (perturbed(1.0) - perturbed(-1.0)) / (2 * eps)
        np.testing.assert_allclose(J[:, k], fd, atol=1e-6, err_msg=f"column {k}")


def test_prediction_is_the_whitened_residual() -> None:
    """h = L^{-1} e, so h^T h is the Mahalanobis distance of the pose error under cov."""
    rng = np.random.default_rng(1)
    sensor, r, R, c, R_IS = _setup(rng)
    h, _, visible = sensor.model(r[None], R[None], c, R_IS)
    e = _residual(sensor, r, R, c, R_IS)
    assert visible.all()
    np.testing.assert_allclose(h[0, 0] @ h[0, 0], e @ np.linalg.solve(sensor.cov, e), rtol=1e-9)


def test_eskf_update_equals_the_information_form_with_the_full_covariance() -> None:
    """After a pose update, the posterior covariance equals (P^-1 + J^T C^-1 J)^-1 computed with
    the unwhitened Jacobian and the full 6×6 covariance."""
    rng = np.random.default_rng(2)
    near, r, R, c, R_IS = _setup(rng)
    # a measurement close to the prediction, so the reset after injection is negligible
    p_m = r + R @ c + 1e-4 * rng.standard_normal(3)
    sensor = PoseSensor(p_m, R @ R_IS @ so3.exp(1e-4 * rng.standard_normal(3)), near.cov)
    state = NominalState(r=r, v=np.zeros(3), R=R, c=c, R_IS=R_IS)
    A = rng.standard_normal((21, 21))
    P0 = A @ A.T * 1e-2 + 1e-2 * np.eye(21)
    f = ESKF(state, P0, ImuNoise())
    _, H, _ = sensor.model(r[None], R[None], c, R_IS)
    J = np.linalg.cholesky(sensor.cov) @ H[0, 0]
    want = np.linalg.inv(np.linalg.inv(P0) + J.T @ np.linalg.solve(sensor.cov, J))
    f.update(sensor, sensor.measurement)
    # the residual is ~1e-4, so the reset Jacobian I - [dθ]x/2 perturbs P by ~1e-4 relative
    np.testing.assert_allclose(f.P, want, atol=2e-4 * np.abs(want).max())


def test_bad_covariance_and_ids_are_rejected() -> None:
    """A singular covariance and an id other than 0 raise with clear messages."""
    with pytest.raises(CovarianceError, match="not positive definite"):
        PoseSensor(np.zeros(3), np.eye(3), np.zeros((6, 6)))
    sensor = PoseSensor(np.zeros(3), np.eye(3), np.eye(6))
    with pytest.raises(SensorError, match=r"only id 0, got \[3\]"):
        sensor.select(np.array([3]))
