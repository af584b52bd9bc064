"""ESKF: Jacobians by finite differences, Kalman update by a generic solver, NEES/NIS consistency,
observability of the biases, and every bad input by its message."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats
from motions import LissajousTrajectory

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import (
    ConfigError,
    CovarianceError,
    InputError,
    NonFiniteError,
    RotationError,
    TimestampError,
)
from imu_ipp_ros.core.estimation.eskf import ESKF, EskfConfig, NominalState
from imu_ipp_ros.core.estimation.imu import ImuNoise, simulate_imu, strapdown_step
from imu_ipp_ros.core.estimation.sensors import Measurement, RangeSensor
from imu_ipp_ros.core.estimation.transition import (
    noise_jacobian,
    transition_blocks,
    transition_matrix,
)

RNG = np.random.default_rng(11)
X0 = dict(
    r=np.array([0.4, -0.1, 0.7]),
    v=np.array([0.3, -0.2, 0.1]),
    R=so3.exp([0.3, -0.6, 1.1]),
    b_f=np.array([0.05, -0.03, 0.02]),
    b_w=np.array([0.01, -0.02, 0.005]),
)
F0, W0, F1, W1 = (
    np.array([0.8, -0.4, 9.6]),
    np.array([0.7, -1.1, 0.4]),
    np.array([1.1, 0.2, 9.9]),
    np.array([0.5, -0.9, 0.8]),
)
DT = 0.05
P0_STD = np.r_[np.full(3, 0.05), np.full(3, 0.05), np.full(3, 0.02), np.full(3, 0.05),
               np.full(3, 0.005), np.full(3, 0.01), np.full(3, 0.01)]  # fmt: skip


def _step(dx: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """Error after one nonlinear step of the perturbed state (dx) with noise eps, ⊟ the nominal."""

    def run(dx: np.ndarray, eps: np.ndarray) -> tuple[np.ndarray, ...]:
        r, v = X0["r"] + dx[0:3], X0["v"] + dx[3:6]
        R = X0["R"] @ so3.exp(dx[6:9])
        b_f, b_w = X0["b_f"] + dx[9:12], X0["b_w"] + dx[12:15]
        f0, f1 = F0 - b_f - eps[0:3], F1 - b_f - eps[0:3]
        w0, w1 = W0 - b_w - eps[3:6], W1 - b_w - eps[3:6]
        r1, v1, R1 = strapdown_step(r, v, R, f0, w0, f1, w1, DT)
        return r1, v1, R1, b_f + eps[6:9], b_w + eps[9:12], dx[15:21]

    a, b = run(dx, eps), run(np.zeros(21), np.zeros(12))
    return np.concatenate(
        [a[0] - b[0], a[1] - b[1], so3.log(b[2].T @ a[2]), a[3] - b[3], a[4] - b[4], a[5] - b[5]]
    )


def _blocks():  # type: ignore[no-untyped-def]
    return transition_blocks(
        X0["R"], F0 - X0["b_f"], W0 - X0["b_w"], F1 - X0["b_f"], W1 - X0["b_w"], np.asarray(DT)
    )


def test_transition_matrix_matches_central_finite_differences_of_the_step() -> None:
    """F is the Jacobian of the discrete nonlinear step w.r.t. the 21-dim error state."""
    h = 1e-6
    num = np.stack(
        [(_step(h * e, np.zeros(12)) - _step(-h * e, np.zeros(12))) / (2 * h) for e in np.eye(21)],
        axis=1,
    )
    np.testing.assert_allclose(transition_matrix(_blocks()), num, atol=1e-8)


def test_noise_jacobian_matches_central_finite_differences_of_the_step() -> None:
    """G is the Jacobian of the step w.r.t. (η_f, η_ω, Δb_f, Δb_ω)."""
    h = 1e-6
    num = np.stack(
        [(_step(np.zeros(21), h * e) - _step(np.zeros(21), -h * e)) / (2 * h) for e in np.eye(12)],
        axis=1,
    )
    np.testing.assert_allclose(noise_jacobian(_blocks()), num, atol=1e-8)


def _filter(P: np.ndarray | None = None, **kw: object) -> ESKF:
    state = NominalState(**X0, c=np.array([0.05, 0.0, 0.03]))
    return ESKF(state, np.diag(P0_STD**2) if P is None else P, ImuNoise(), **kw)  # type: ignore[arg-type]


def test_update_equals_the_kalman_update_of_a_generic_solver() -> None:
    """Joseph-form covariance and injected mean equal the textbook update computed with inv()."""
    kf = _filter()
    sensor = RangeSensor(RNG.uniform(-2, 2, (6, 3)))
    s = kf.state
    z, H, _ = sensor.model(s.r[None], s.R[None], s.c, s.R_IS)
    y = RNG.normal(0, 0.02, 6)
    P = kf.P
    H = H[0, :, 0]
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + 0.02**2 * np.eye(6))
    res = kf.update(sensor, Measurement(sensor.ids, z[0, :, 0] + y))
    dx = K @ y
    np.testing.assert_allclose(kf.state.r, s.r + dx[0:3], atol=1e-14)
    np.testing.assert_allclose(kf.state.R, s.R @ so3.exp(dx[6:9]), atol=1e-14)
    Gr = np.eye(21)
    Gr[6:9, 6:9] -= 0.5 * so3.skew(dx[6:9])
    Gr[18:21, 18:21] -= 0.5 * so3.skew(dx[18:21])
    np.testing.assert_allclose(kf.P, Gr @ (P - K @ H @ P) @ Gr.T, atol=1e-15)
    np.testing.assert_allclose(res.innovation, y, atol=1e-14)
    np.linalg.cholesky(kf.P)
    np.testing.assert_array_equal(kf.P, kf.P.T)


def _error(truth: NominalState, est: NominalState) -> np.ndarray:
    """x_true ⊟ x̂ in the error-state order."""
    return np.concatenate([
        truth.r - est.r, truth.v - est.v, so3.log(est.R.T @ truth.R), truth.b_f - est.b_f,
        truth.b_w - est.b_w, truth.c - est.c, so3.log(est.R_IS.T @ truth.R_IS),
    ])  # fmt: skip


def test_monte_carlo_nees_and_nis_lie_within_the_95_percent_chi_square_bounds() -> None:
    """Over 50 seeded runs with range updates, mean NEES (21 dof) and NIS are χ²-consistent."""
    runs, duration, rate = 50, 3.0, 50.0
    traj = LissajousTrajectory(duration=duration)
    noise = ImuNoise(accel_bias_rw_std=1e-3, gyro_bias_rw_std=1e-4)
    landmarks = np.array(
        [
            [2.0, 0, 0.5],
            [-1.5, 1.0, 0.2],
            [0.0, -2.0, 1.5],
            [0.5, 2.0, -0.5],
            [1.5, 1.5, 2.0],
            [-1, -1, -1],
        ]
    )
    sensor = RangeSensor(landmarks, max_range=10.0)
    P0 = np.diag(P0_STD**2)
    L0 = np.linalg.cholesky(P0)
    nees, nis, nis_dof = [], 0.0, 0
    for seed in range(runs):
        rng = np.random.default_rng(1000 + seed)
        e0 = L0 @ rng.standard_normal(21)
        imu = simulate_imu(
            traj, noise, rng, accel_bias0=e0[9:12], gyro_bias0=e0[12:15], rate_hz=rate
        )
        truth = traj.evaluate(imu.t)
        c_true, R_IS_true = np.array([0.1, 0.05, -0.05]), so3.exp([0.0, 0.1, 0.0])
        est0 = NominalState(
            r=truth.p[0] - e0[0:3], v=truth.v[0] - e0[3:6], R=truth.R[0] @ so3.exp(-e0[6:9]),
            c=c_true - e0[15:18], R_IS=R_IS_true @ so3.exp(-e0[18:21]),
        )  # fmt: skip
        kf = ESKF(est0, P0, noise, imu0=(imu.accel[0], imu.gyro[0]), t0=imu.t[0])
        for k in range(1, len(imu)):
            kf.predict_to(imu.t[k], imu.accel[k], imu.gyro[k])
            if k % 5 == 0:
                m = sensor.measure(truth.p[k], truth.R[k], c_true, R_IS_true, rng)
                res = kf.update(sensor, m)
                nis += res.nis
                nis_dof += res.innovation.size
        true_state = NominalState(
            truth.p[-1], truth.v[-1], truth.R[-1], imu.accel_bias[-1], imu.gyro_bias[-1],
            c_true, R_IS_true,
        )  # fmt: skip
        e = _error(true_state, kf.state)
        nees.append(e @ np.linalg.solve(kf.P, e))
    lo, hi = scipy.stats.chi2.ppf([0.025, 0.975], 21 * runs) / runs
    assert lo < np.mean(nees) < hi, (np.mean(nees), lo, hi)
    lo, hi = scipy.stats.chi2.ppf([0.025, 0.975], nis_dof) / nis_dof
    assert lo < nis / nis_dof < hi, (nis / nis_dof, lo, hi)


def test_bad_imu_input_raises_errors_naming_the_value() -> None:
    """NaN/inf readings, repeated, backward and too-long timestamps are rejected by message."""
    kf = _filter(config=EskfConfig(max_dt=0.02), t0=1.0)
    with pytest.raises(
        NonFiniteError,
        match=r"accel contains NaN or inf \(1 entries\): accel\[0\] = nan \(expected finite\)",
    ):
        kf.predict([np.nan, 0.0, 9.81], [0.0, 0.0, 0.0], 0.01)
    with pytest.raises(
        NonFiniteError, match=r"gyro contains NaN or inf \(1 entries\): gyro\[1\] = inf"
    ):
        kf.predict([0.0, 0.0, 9.81], [0.0, np.inf, 0.0], 0.01)
    with pytest.raises(TimestampError, match=r"t = 1.000000000 s repeats"):
        kf.predict_to(1.0, [0.0, 0.0, 9.81], np.zeros(3))
    with pytest.raises(
        TimestampError, match=r"t = 0.990000000 s goes backwards from 1.000000000 s"
    ):
        kf.predict_to(0.99, [0.0, 0.0, 9.81], np.zeros(3))
    with pytest.raises(TimestampError, match=r"dt = 0.05 s: IMU gap longer than max_dt = 0.02 s"):
        kf.predict_to(1.05, [0.0, 0.0, 9.81], np.zeros(3))
    with pytest.raises(
        TimestampError, match=r"dt = -0.01 s: IMU timestamps must strictly increase"
    ):
        kf.predict([0.0, 0.0, 9.81], np.zeros(3), -0.01)
    before = kf.P
    kf.predict_to(1.01, [0.0, 0.0, 9.81], np.zeros(3))
    assert kf.t == pytest.approx(1.01) and not np.array_equal(before, kf.P)
    assert np.all(np.isfinite(kf.P))


def test_bad_covariances_rotations_and_config_are_rejected_by_message() -> None:
    """Asymmetric, indefinite or NaN P, a non-rotation R and a bad max_dt raise specific errors."""
    P = np.diag(P0_STD**2)
    asym = P.copy()
    asym[0, 1] = 1e-3
    with pytest.raises(CovarianceError, match="P is not symmetric"):
        _filter(asym)
    neg = P.copy()
    neg[4, 4] = -1e-3
    with pytest.raises(CovarianceError, match=r"not positive definite: smallest eigenvalue -0.001"):
        _filter(neg)
    nan = P.copy()
    nan[2, 2] = np.nan
    with pytest.raises(NonFiniteError, match=r"P\[2, 2\] = nan"):
        _filter(nan)
    with pytest.raises(InputError, match=r"P must have shape \(21, 21\), got \(15, 15\)"):
        _filter(np.eye(15))
    with pytest.raises(RotationError, match="R is not a rotation"):
        NominalState(np.zeros(3), np.zeros(3), np.diag([1.0, 1.0, 1.1]))
    with pytest.raises(
        NonFiniteError, match=r"state.v contains NaN or inf \(1 entries\): state.v\[1\] = nan"
    ):
        NominalState(np.zeros(3), np.array([0.0, np.nan, 0.0]), np.eye(3))
    with pytest.raises(ConfigError, match=r"max_dt must be a finite number > 0 \[s\], got 0"):
        EskfConfig(max_dt=0.0)


def test_a_gap_grows_the_covariance_as_constant_errors_and_the_noise_over_it() -> None:
    """Bridging a 0.5 s dropout of a still, level IMU with a diagonal prior grows the covariance as
    the kinematics of constant errors say (``δv(T) = δv + δb_f T``, ``δr(T) = δr + δv T +
    ½ δb_f T²``, ``δθ(T) = δθ - δb_ω T`` on the vertical axis) plus the noise over the gap:
    velocity random walk ``σ_f² T / rate``, angle random walk ``σ_ω² T / rate``, the averaged
    accelerometer noise held over the gap in position ``σ_f² T³ / (4 rate)``, bias random walks
    ``σ_rw² T``; the mean stays put and the next reading starts the next interval."""
    noise = ImuNoise()
    std = np.r_[np.full(3, 0.01), np.full(3, 0.02), np.full(3, 0.03), np.full(3, 0.05),
                np.full(3, 0.004), np.full(3, 0.01), np.full(3, 0.01)]  # fmt: skip
    P0 = np.diag(std**2)
    g = np.array([0.0, 0.0, 9.81])
    kf = ESKF(NominalState(np.zeros(3), np.zeros(3), np.eye(3)), P0, noise, imu0=(g, np.zeros(3)))
    T = 0.5
    assert kf.bridge_gap(T, g, np.zeros(3)) == pytest.approx(T)
    P = kf.P
    var = np.diag(P)
    sf, sw, rate = noise.accel_noise_std, noise.gyro_noise_std, noise.rate_hz
    assert var[5] == pytest.approx(std[5] ** 2 + T**2 * std[11] ** 2 + sf**2 * T / rate, rel=1e-9)
    r_z = std[2] ** 2 + T**2 * std[5] ** 2 + T**4 / 4 * std[11] ** 2 + sf**2 * T**3 / (4 * rate)
    assert var[2] == pytest.approx(r_z, rel=1e-9)
    assert var[8] == pytest.approx(std[8] ** 2 + T**2 * std[14] ** 2 + sw**2 * T / rate, rel=1e-9)
    assert var[11] == pytest.approx(std[11] ** 2 + noise.accel_bias_rw_std**2 * T, rel=1e-9)
    assert np.all(var >= np.diag(P0))
    np.testing.assert_allclose(kf.state.r, 0.0, atol=1e-12)
    assert kf.t == T
    kf.predict_to(T + 0.005, g, np.zeros(3))  # the reading at T started the next interval
    with pytest.raises(TimestampError, match=r"t = 0.100000000 s is not after 0.505000000 s"):
        kf.bridge_gap(0.1, g, np.zeros(3))


def test_predict_each_equals_predict_step_by_step_to_the_bit_with_updates_between() -> None:
    """Readings fed to ``predict_each`` in a block, with a range update after every third step
    (which changes the biases the batched terms were computed from), give exactly the state,
    covariance and time of ``predict`` fed one reading at a time."""
    sensor = RangeSensor(RNG.uniform(-2, 2, (6, 3)))
    n = 20
    accel = np.array([0.3, -0.2, 9.7]) + RNG.normal(0.0, 0.5, (n, 3))
    gyro = RNG.normal(0.0, 0.8, (n, 3))
    ranges = RNG.normal(0.0, 0.02, (n, 6))

    def update(kf: ESKF, j: int) -> None:
        if j % 3 == 2:
            s = kf.state
            z = sensor.model(s.r[None], s.R[None], s.c, s.R_IS)[0][0, :, 0]
            kf.update(sensor, Measurement(sensor.ids, z + ranges[j]))

    one, block = _filter(imu0=(F0, W0)), _filter(imu0=(F0, W0))
    for j in range(n):
        one.predict(accel[j], gyro[j], DT)
        update(one, j)
    for j in block.predict_each(accel, gyro, DT):
        update(block, j)
    assert block.t == one.t
    np.testing.assert_array_equal(block.P, one.P)
    for f in ("r", "v", "R", "b_f", "b_w", "c", "R_IS"):
        np.testing.assert_array_equal(getattr(block.state, f), getattr(one.state, f))
    assert not np.array_equal(block.state.b_w, X0["b_w"])  # the updates did move the biases


def test_predict_each_rejects_bad_readings_before_any_step() -> None:
    """Mismatched shapes, a NaN reading anywhere in the block and a bad ``dt`` raise by message
    before the first step, so the filter keeps its state."""
    kf = _filter(t0=1.0)
    P = kf.P
    good = np.tile([0.0, 0.0, 9.81], (4, 1))
    with pytest.raises(InputError, match=r"accel and gyro must both have shape \(n, 3\), got "
                       r"\(4, 3\) and \(3, 3\)"):  # fmt: skip
        next(kf.predict_each(good, np.zeros((3, 3)), DT))
    bad = good.copy()
    bad[2, 1] = np.nan
    with pytest.raises(NonFiniteError, match=r"accel contains NaN or inf \(1 entries\): "
                       r"accel\[2, 1\] = nan"):  # fmt: skip
        next(kf.predict_each(bad, np.zeros((4, 3)), DT))
    with pytest.raises(TimestampError, match=r"dt = 0 s: IMU timestamps must strictly increase"):
        next(kf.predict_each(good, np.zeros((4, 3)), 0.0))
    assert kf.t == 1.0
    np.testing.assert_array_equal(kf.P, P)
