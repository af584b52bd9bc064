"""Frame alignment: static transforms, carrying estimates into the world frame, the still-window
estimate and its uncertainty (against finite differences of the nonlinear maps), refusals, resets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import AlignmentError, ConfigError
from imu_ipp_ros.core.estimation.alignment import (
    FrameAlignment,
    pose_disagreement,
    rotation_from_rpy,
)
from imu_ipp_ros.core.estimation.alignment_estimate import (
    AlignmentConfig,
    AlignmentWindow,
    EstimateJumpDetector,
    estimate_alignment,
)


def _random_spd(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    A = rng.normal(size=(n, n)) * scale
    return A @ A.T + np.eye(n) * scale**2 * 1e-3


def test_rpy_is_yaw_pitch_roll_about_fixed_axes() -> None:
    """``R(r, p, y) = R_z(y) R_y(p) R_x(r)`` against the elementary matrices written out."""
    r, p, y = 0.3, -0.4, 1.1
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    np.testing.assert_allclose(rotation_from_rpy([r, p, y]), Rz @ Ry @ Rx, atol=1e-15)


def test_a_static_alignment_maps_points_and_poses_as_the_homogeneous_transform() -> None:
    """Points and IMU poses in E land where ``T_WE @ x`` puts them; identity passes through."""
    rng = np.random.default_rng(0)
    a = FrameAlignment.static([0.4, -0.2, 0.1], [0.0, 0.0, math.pi / 2])
    np.testing.assert_allclose(a.points([[1.0, 0.0, 0.0]]), [[0.4, 0.8, 0.1]], atol=1e-15)
    T_WE = np.eye(4)
    T_WE[:3, :3], T_WE[:3, 3] = a.rotation, a.translation
    T_EI = np.eye(4)
    T_EI[:3, :3], T_EI[:3, 3] = so3.exp(rng.normal(size=3)), rng.normal(size=3)
    p, R = a.pose(T_EI[:3, 3], T_EI[:3, :3])
    T_WI = T_WE @ T_EI
    np.testing.assert_allclose(p, T_WI[:3, 3], atol=1e-14)
    np.testing.assert_allclose(R, T_WI[:3, :3], atol=1e-14)
    ident = FrameAlignment()
    assert ident.is_identity and not a.is_identity
    P = _random_spd(rng, 21, 0.1)
    np.testing.assert_array_equal(ident.covariance(P, T_EI[:3, 3], np.ones(3), T_EI[:3, :3]), P)


def _world_errors(
    a: FrameAlignment, p_E: np.ndarray, v_E: np.ndarray, R_EI: np.ndarray, d: np.ndarray
) -> np.ndarray:
    """The exact (nonlinear) errors ``(δr, δv, δθ)`` in W of an estimate perturbed by
    ``d = (δr_E, δv_E, δθ_E, δt, φ)``, each perturbation applied as the module defines it."""
    p0, R0 = a.pose(p_E, R_EI)
    v0 = a.rotation @ v_E
    R_WE = so3.exp(d[12:15]) @ a.rotation
    t_WE = a.translation + d[9:12]
    p1 = R_WE @ (p_E + d[0:3]) + t_WE
    v1 = R_WE @ (v_E + d[3:6])
    R1 = R_WE @ R_EI @ so3.exp(d[6:9])
    return np.concatenate([p1 - p0, v1 - v0, so3.log(R0.T @ R1)])


def test_the_carried_covariance_is_the_linearisation_of_the_exact_transform() -> None:
    """``P_W`` equals ``J P_E Jᵀ + G Σ Gᵀ`` with J and G taken by central differences of the
    exact nonlinear map (perturbed estimate and alignment -> errors in W); biases and extrinsics
    pass unchanged."""
    rng = np.random.default_rng(1)
    cov = _random_spd(rng, 6, 0.05)
    a = FrameAlignment(so3.exp(rng.normal(size=3)), rng.normal(size=3), cov, "joint_state")
    p_E, v_E, R_EI = rng.normal(size=3), rng.normal(size=3), so3.exp(rng.normal(size=3))
    P_E = _random_spd(rng, 21, 0.1)
    h = 1e-6
    D = np.zeros((9, 15))
    for k in range(15):
        e = np.zeros(15)
        e[k] = h
        D[:, k] = (_world_errors(a, p_E, v_E, R_EI, e) - _world_errors(a, p_E, v_E, R_EI, -e)) / (
            2 * h
        )
    J = np.eye(21)
    J[:9, :9] = D[:, :9]
    G = np.zeros((21, 6))
    G[:9] = D[:, 9:]
    expected = J @ P_E @ J.T + G @ cov @ G.T
    P_W = a.covariance(P_E, p_E, v_E, R_EI)
    np.testing.assert_allclose(P_W, expected, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(P_W[9:, 9:], P_E[9:, 9:], rtol=1e-12)
    idx = np.r_[0:3, 6:9]
    P6 = a.pose_covariance(p_E, R_EI, P_E[np.ix_(idx, idx)])
    np.testing.assert_allclose(P6, expected[np.ix_(idx, idx)], rtol=1e-6, atol=1e-9)


def _window(
    rng: np.random.Generator, T_WE: np.ndarray, *, n: int = 20, noise: float = 0.0
) -> dict[str, np.ndarray]:
    """A still window: FK poses of one IMU pose in W and the estimator's view of it in E."""
    R_WI, p_WI = so3.exp(rng.normal(size=3)), np.array([0.5, 0.1, 0.4])
    R_EW, t_EW = T_WE[:3, :3].T, -T_WE[:3, :3].T @ T_WE[:3, 3]
    R_EI, p_EI = R_EW @ R_WI, R_EW @ p_WI + t_EW
    return {
        "q": np.tile(np.linspace(0.1, 0.6, 6), (n, 1)) + rng.normal(0, 1e-5, (n, 6)),
        "p_WI": np.tile(p_WI, (n, 1)),
        "R_WI": np.tile(R_WI, (n, 1, 1)),
        "p_EI": p_EI + rng.normal(0, noise, (n, 3)),
        "R_EI": R_EI @ so3.exp(rng.normal(0, noise, (n, 3))),
        "P_pose": np.tile(np.diag([1e-4] * 3 + [4e-4] * 3), (n, 1, 1)),
    }


def _T(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def test_a_still_window_recovers_the_full_pose_and_a_yaw_only_pose() -> None:
    """Noise-free windows: dof 6 recovers any T_WE, dof 4 a gravity-aligned one (yaw + offset)
    exactly; the carried estimate then equals FK's pose."""
    rng = np.random.default_rng(2)
    T_full = _T(so3.exp([0.3, -0.2, 2.0]), np.array([1.0, -2.0, 0.5]))
    w = _window(rng, T_full)
    a6 = estimate_alignment(**w, config=AlignmentConfig(dof=6))
    np.testing.assert_allclose(a6.rotation, T_full[:3, :3], atol=1e-12)
    np.testing.assert_allclose(a6.translation, T_full[:3, 3], atol=1e-12)
    T_yaw = _T(so3.exp([0.0, 0.0, -2.5]), np.array([0.2, 0.7, -0.3]))
    w = _window(rng, T_yaw)
    a4 = estimate_alignment(**w, config=AlignmentConfig(dof=4))
    np.testing.assert_allclose(a4.rotation, T_yaw[:3, :3], atol=1e-12)
    np.testing.assert_allclose(a4.translation, T_yaw[:3, 3], atol=1e-12)
    p, R = a4.pose(w["p_EI"][0], w["R_EI"][0])
    assert pose_disagreement(p, R, w["p_WI"][0], w["R_WI"][0]) == pytest.approx((0, 0), abs=1e-12)


def _alignment_errors(
    w: dict[str, np.ndarray], config: AlignmentConfig, d: np.ndarray, ref: FrameAlignment
) -> np.ndarray:
    """``(δt, φ)`` of the alignment estimated from the window with every estimate perturbed by
    ``d = (δp, δθ)`` (the same error over the still window)."""
    pert = dict(w, p_EI=w["p_EI"] + d[:3], R_EI=w["R_EI"] @ so3.exp(d[3:]))
    a = estimate_alignment(**pert, config=config)
    return np.concatenate([a.translation - ref.translation, so3.log(a.rotation @ ref.rotation.T)])


@pytest.mark.parametrize("dof", [4, 6])
def test_the_alignment_covariance_is_the_linearised_estimate(dof: int) -> None:
    """The alignment's covariance equals ``A P Aᵀ`` with A the central-difference Jacobian of the
    whole estimate (window -> T_WE) w.r.t. the estimator's pose error; for dof 4 only yaw varies."""
    rng = np.random.default_rng(3)
    T = _T(so3.exp([0.0, 0.0, 0.8]), np.array([0.3, 0.2, 0.1]))
    w = _window(rng, T)
    config = AlignmentConfig(dof=dof)
    ref = estimate_alignment(**w, config=config)
    h = 1e-6
    A = np.zeros((6, 6))
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        A[:, k] = (_alignment_errors(w, config, e, ref) - _alignment_errors(w, config, -e, ref)) / (
            2 * h
        )
    np.testing.assert_allclose(ref.cov, A @ w["P_pose"][0] @ A.T, rtol=1e-5, atol=1e-12)
    if dof == 4:
        np.testing.assert_allclose(ref.cov[3:5], 0.0, atol=1e-15)


def test_windows_are_refused_with_the_reason() -> None:
    """A moving arm, a drifting estimate, a tilted frame under dof 4 and too few samples each
    give an AlignmentError naming the cause and the numbers; a tilted frame is fine under dof 6."""
    rng = np.random.default_rng(4)
    T = _T(so3.exp([0.0, 0.0, 0.5]), np.zeros(3))
    config = AlignmentConfig()
    w = _window(rng, T)
    moving = dict(w, q=w["q"] + np.linspace(0, 0.01, 20)[:, None])
    with pytest.raises(
        AlignmentError, match=r"arm moved.*0\.01\d* rad > alignment\.max_joint_spread"
    ):
        estimate_alignment(**moving, config=config)
    drifting = dict(w, p_EI=w["p_EI"] + np.linspace(0, 0.05, 20)[:, None])
    with pytest.raises(AlignmentError, match=r"not steady.*position spread 0\.043\d* m"):
        estimate_alignment(**drifting, config=config)
    tilted = _window(rng, _T(rotation_from_rpy([0.2, 0.0, 0.5]), np.zeros(3)))
    with pytest.raises(
        AlignmentError, match=r"not gravity-aligned.*0\.2 rad > alignment\.max_tilt"
    ):
        estimate_alignment(**tilted, config=config)
    estimate_alignment(**tilted, config=AlignmentConfig(dof=6))
    few = {k: v[:2] for k, v in w.items()}
    with pytest.raises(AlignmentError, match=r"too few samples.*2 joint states and 2 estimates"):
        estimate_alignment(**few, config=config)
    with pytest.raises(ConfigError, match=r"alignment\.dof = 5 must be 4 or 6"):
        AlignmentConfig(dof=5)


def test_the_window_keeps_only_its_last_seconds_and_waits_until_covered() -> None:
    """Samples older than the window are dropped; before the window is spanned the estimate is
    refused as 'collecting'; a moving start that left the window no longer matters."""
    rng = np.random.default_rng(5)
    T = _T(so3.exp([0.0, 0.0, -1.0]), np.array([0.1, 0.0, 0.0]))
    w = _window(rng, T, n=40)
    window = AlignmentWindow(AlignmentConfig(window=1.0))
    for k in range(40):
        t = 0.05 * k
        q = w["q"][k] + (0.5 if k < 10 else 0.0)  # moved during the first 0.5 s
        window.add_joints(t, q, _T(w["R_WI"][k], w["p_WI"][k]))
        window.add_estimate(t, w["p_EI"][k], w["R_EI"][k], w["P_pose"][k])
        if k == 10:
            with pytest.raises(AlignmentError, match="collecting a 1 s still window"):
                window.estimate()
    a = window.estimate()
    np.testing.assert_allclose(a.rotation, T[:3, :3], atol=1e-9)


def test_a_reset_is_a_jump_the_velocity_and_covariance_do_not_explain() -> None:
    """Estimates moving at their velocity pass; a 0.3 m jump or a 0.5 rad turn is reported."""
    det = EstimateJumpDetector()
    P = np.diag([1e-6] * 3 + [1e-6] * 3)
    v, w = np.array([0.2, 0.0, 0.0]), np.array([0.0, 0.0, 0.5])
    for k in range(10):
        t = 0.1 * k
        reason = det.check(t, v * t, so3.exp(w * t), v, w, P)
        assert reason is None
    assert "jumped by 0.3" in (det.check(1.0, v * 1.0 + [0, 0.3, 0], so3.exp(w), v, w, P) or "")
    det.reset()
    assert det.check(2.0, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), P) is None
    reason = det.check(2.1, np.zeros(3), so3.exp([0.5, 0, 0]), np.zeros(3), np.zeros(3), P)
    assert reason is not None and "orientation jumped by 0.5" in reason
