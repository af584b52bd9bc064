"""Properties of the SO(3) tools against closed forms and finite differences."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import InputError, RotationError


def _random_vectors(rng: np.random.Generator, n: int, max_angle: float) -> np.ndarray:
    axis = rng.standard_normal((n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return axis * rng.uniform(0.0, max_angle, (n, 1))


def test_exp_then_log_returns_the_rotation_vector_for_angles_below_pi() -> None:
    """Log(Exp(φ)) = φ for random φ with |φ| < π."""
    phi = _random_vectors(np.random.default_rng(0), 500, np.pi - 1e-3)
    np.testing.assert_allclose(so3.log(so3.exp(phi)), phi, atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-8, 1e-5, 1e-4, 2e-4])
def test_exp_log_round_trip_is_accurate_near_zero(angle: float) -> None:
    """The small-angle series keep exp/log accurate to float precision near the identity."""
    phi = np.array([0.3, -0.5, 0.81]) / np.linalg.norm([0.3, -0.5, 0.81]) * angle
    R = so3.exp(phi)
    K = so3.skew(phi)
    # Closed form to second order (third-order term below 1e-13 here).
    np.testing.assert_allclose(R, np.eye(3) + K + 0.5 * K @ K, atol=1e-12)
    np.testing.assert_allclose(so3.log(R), phi, atol=1e-15)


@pytest.mark.parametrize("gap", [1e-9, 1e-6, 1e-4, 1e-2])
def test_log_is_accurate_near_pi(gap: float) -> None:
    """Near π the axis comes from the symmetric part, so Log(Exp(φ)) = φ still holds."""
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    phi = axis * (np.pi - gap)
    np.testing.assert_allclose(so3.log(so3.exp(phi)), phi, atol=1e-8)


def test_log_of_a_half_turn_is_a_half_turn_about_the_axis() -> None:
    """Log of diag(1, -1, -1) is a rotation of π about x (either sign)."""
    phi = so3.log(np.diag([1.0, -1.0, -1.0]))
    np.testing.assert_allclose(np.abs(phi), [np.pi, 0.0, 0.0], atol=1e-12)


def test_right_jacobian_matches_central_finite_differences() -> None:
    """Exp(φ + δ) = Exp(φ) Exp(J_r(φ) δ): J_r against central differences of Log(Exp(φ)ᵀ Exp(φ + δ))."""
    rng = np.random.default_rng(1)
    h = 1e-6
    for phi in [*_random_vectors(rng, 20, 3.0), np.zeros(3), np.full(3, 1e-6)]:
        J = np.empty((3, 3))
        for i in range(3):
            e = np.zeros(3)
            e[i] = h
            R0t = so3.exp(phi).T
            J[:, i] = (so3.log(R0t @ so3.exp(phi + e)) - so3.log(R0t @ so3.exp(phi - e))) / (2 * h)
        np.testing.assert_allclose(so3.right_jacobian(phi), J, atol=1e-8)


def test_inverse_right_jacobian_inverts_the_right_jacobian() -> None:
    """J_r⁻¹(φ) J_r(φ) = I for angles in [0, 3] rad, including the series region."""
    phi = np.concatenate([_random_vectors(np.random.default_rng(2), 200, 3.0), [[1e-7, 0, 0]]])
    product = so3.right_jacobian_inv(phi) @ so3.right_jacobian(phi)
    np.testing.assert_allclose(product, np.broadcast_to(np.eye(3), product.shape), atol=1e-12)


def test_quaternion_round_trip_and_a_known_quaternion() -> None:
    """R -> q -> R is the identity map, and 90° about z is (0, 0, sin 45°, cos 45°)."""
    R = so3.exp(_random_vectors(np.random.default_rng(3), 300, np.pi))
    q = so3.quaternion_from_matrix(R)
    assert np.all(q[:, 3] >= 0)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(so3.matrix_from_quaternion(q), R, atol=1e-12)
    s = np.sqrt(0.5)
    np.testing.assert_allclose(
        so3.quaternion_from_matrix(so3.exp([0, 0, np.pi / 2])), [0, 0, s, s], atol=1e-12
    )


def test_skew_is_the_cross_product_and_vee_inverts_it() -> None:
    """skew(a) b = a × b and vee(skew(a)) = a, batched."""
    rng = np.random.default_rng(4)
    a, b = rng.standard_normal((2, 50, 3))
    np.testing.assert_allclose(np.einsum("nij,nj->ni", so3.skew(a), b), np.cross(a, b), atol=1e-14)
    np.testing.assert_allclose(so3.vee(so3.skew(a)), a, atol=0)


def test_bad_rotations_and_quaternions_are_rejected_by_message() -> None:
    """A scaled matrix raises RotationError naming det; a non-unit quaternion raises InputError."""
    with pytest.raises(RotationError, match=r"R0 is not a rotation.*det = 8"):
        so3.check_rotation(2 * np.eye(3), "R0")
    with pytest.raises(InputError, match="quaternion norm 2 is not 1"):
        so3.matrix_from_quaternion([0, 0, 0, 2.0])


def test_quaternion_is_the_half_angle_closed_form_of_the_rotation_vector() -> None:
    """q = (sin(θ/2) a, cos(θ/2)) for R = Exp(θ a), θ < π, and back to the same matrix."""
    phi = _random_vectors(np.random.default_rng(7), 300, np.pi - 1e-6)
    theta = np.linalg.norm(phi, axis=1, keepdims=True)
    expected = np.hstack([np.sin(theta / 2) * phi / theta, np.cos(theta / 2)])
    q = so3.quaternion_from_matrix(so3.exp(phi))
    np.testing.assert_allclose(q, expected, atol=1e-12)
    np.testing.assert_allclose(so3.matrix_from_quaternion(expected), so3.exp(phi), atol=1e-12)


def test_roll_pitch_yaw_is_the_fixed_axis_product_rz_ry_rx() -> None:
    """matrix_from_rpy([r, p, y]) = Exp(y e_z) Exp(p e_y) Exp(r e_x), batched, and 90° yaw maps x to y."""
    rpy = np.random.default_rng(8).uniform(-np.pi, np.pi, (50, 3))
    z = np.zeros(50)
    expected = (
        so3.exp(np.stack([z, z, rpy[:, 2]], 1))
        @ so3.exp(np.stack([z, rpy[:, 1], z], 1))
        @ so3.exp(np.stack([rpy[:, 0], z, z], 1))
    )
    np.testing.assert_allclose(so3.matrix_from_rpy(rpy), expected, atol=1e-12)
    np.testing.assert_allclose(
        so3.matrix_from_rpy([0, 0, np.pi / 2]) @ [1, 0, 0], [0, 1, 0], atol=1e-15
    )
    with pytest.raises(InputError, match="rpy must have a trailing dimension of 3"):
        so3.matrix_from_rpy([0.1, 0.2])


def _angles_and_axes(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    phi = so3.log(R)
    theta = np.linalg.norm(phi, axis=1)
    return theta, phi / theta[:, None]


@functools.cache
def _scipy_haar_angles_and_axes() -> tuple[np.ndarray, np.ndarray]:
    """Angles and axes of 400 000 of scipy's uniformly random rotations (the reference)."""
    from scipy.spatial.transform import Rotation

    return _angles_and_axes(Rotation.random(400_000, rng=np.random.default_rng(10)).as_matrix())


@pytest.mark.parametrize("max_angle", [0.5, 1.0, np.pi])
def test_random_rotations_follow_scipys_haar_measure_restricted_to_the_ball(
    max_angle: float,
) -> None:
    """Angles and axes match scipy's uniform rotations kept when their angle is ≤ max_angle
    (two-sample Kolmogorov-Smirnov, fixed seeds); no angle exceeds max_angle."""
    from scipy.stats import ks_2samp

    R = so3.random_rotations(np.random.default_rng(9), 4000, max_angle)
    theta, axis = _angles_and_axes(R)
    assert R.shape == (4000, 3, 3) and theta.max() <= max_angle + 1e-12
    ref_theta, ref_axis = _scipy_haar_angles_and_axes()
    keep = ref_theta <= max_angle
    assert keep.sum() > 2000  # 0.5 rad keeps 0.65 %
    assert ks_2samp(theta, ref_theta[keep]).pvalue > 0.01
    for i in range(3):
        assert ks_2samp(axis[:, i], ref_axis[keep, i]).pvalue > 0.01


def test_random_rotations_reject_a_non_positive_ball() -> None:
    """max_angle ≤ 0 or NaN is refused by name."""
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InputError, match="max_angle must be a finite angle > 0"):
            so3.random_rotations(np.random.default_rng(0), 3, bad)


def test_the_rotation_check_rejects_exactly_what_its_tolerance_says() -> None:
    """The compiled check on a batch: a column stretched by 2·tol, a reflection and a NaN are
    rejected and named by index; a stretch of 0.2·tol and rounding are accepted."""
    rng = np.random.default_rng(11)
    R = so3.exp(_random_vectors(rng, 400, np.pi))
    so3.check_rotation(R, "R")
    so3.check_rotation(R.transpose(0, 2, 1), "R")  # a non-contiguous view
    tol = 1e-6
    within = R.copy()
    within[5, :, 0] *= 1.0 + 0.2 * tol
    so3.check_rotation(within, "R", tol)
    for k, defect in [(37, "stretch"), (211, "reflect"), (399, "nan")]:
        bad = R.copy()
        if defect == "stretch":
            bad[k, :, 0] *= 1.0 + 2 * tol
        elif defect == "reflect":
            bad[k] = -bad[k]
        else:
            bad[k, 1, 2] = np.nan
        message = (
            "contains NaN" if defect == "nan" else rf"R\[{k // 20}, {k % 20}\] is not a rotation"
        )
        with pytest.raises(RotationError, match=message):
            so3.check_rotation(bad.reshape(20, 20, 3, 3), "R", tol)
