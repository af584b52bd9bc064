"""Batched covariance forecast: equal to the full ESKF on the same schedule, batch-independent,
and the bias observability the planner relies on."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from motions import LissajousTrajectory
from numpy_forecast import NumpyForecaster

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import ConfigError, CovarianceError, InputError, NonFiniteError
from imu_ipp_ros.core.estimation.eskf import ESKF, NominalState
from imu_ipp_ros.core.estimation.forecast import Forecaster
from imu_ipp_ros.core.estimation.forecast_kernel import forecast_slot
from imu_ipp_ros.core.estimation.forecast_threads import (
    PARALLEL_MIN_STEPS,
    available_threads,
    resolve_threads,
)
from imu_ipp_ros.core.estimation.imu import ImuNoise
from imu_ipp_ros.core.estimation.pose_sensor import PoseSensor
from imu_ipp_ros.core.estimation.sensors import Measurement, PinholeCamera, RangeSensor
from imu_ipp_ros.core.trajectories.batch import ragged
from imu_ipp_ros.core.trajectories.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[3]
NOISE = ImuNoise(accel_bias_rw_std=1e-3, gyro_bias_rw_std=1e-4)
C = np.array([0.05, 0.02, -0.03])
R_IS = so3.exp([0.0, np.pi / 2, 0.0])  # camera looks along +x of the IMU
LANDMARKS = np.array(
    [
        [2.0, 0, 0.5],
        [-1.5, 1.0, 0.2],
        [0.0, -2.0, 1.5],
        [0.5, 2.0, -0.5],
        [1.5, 1.5, 2.0],
        [-1, -1, -1],
    ]
)
P0 = np.diag(
    np.r_[np.full(3, 1e-2), np.full(3, 1e-2), np.full(3, 1e-3), np.full(3, 1e-2),
          np.full(3, 1e-4), np.full(3, 1e-4), np.full(3, 1e-4)]
)  # fmt: skip


def _camera() -> PinholeCamera:
    """20 landmarks spread in front of the start pose (40 rows > 12 columns: compressed path)."""
    rng = np.random.default_rng(5)
    return PinholeCamera(
        np.column_stack([rng.uniform(2, 5, 20), rng.uniform(-2, 2, 20), rng.uniform(-1, 2, 20)])
    )


def _trajectory(duration: float, phase: float) -> Trajectory:
    traj = LissajousTrajectory(duration=duration, phase=(phase, 0.5, 1.0))
    return traj.evaluate(np.arange(0.0, duration + 1e-9, 0.05))


def _filter_covariance(traj: Trajectory, sensors: list, P0: np.ndarray, update_every: int) -> tuple:  # type: ignore[type-arg]
    """The full ESKF fed the trajectory's noise-free IMU and measurements equal to its predictions."""
    f, w = traj.specific_force(), traj.omega
    kf = ESKF(
        NominalState(traj.p[0], traj.v[0], traj.R[0], c=C, R_IS=R_IS), P0, NOISE, imu0=(f[0], w[0])
    )
    traces = [np.trace(P0[9:15, 9:15])]
    for k in range(1, len(traj)):
        kf.predict(f[k], w[k], traj.t[k] - traj.t[k - 1])
        if k % update_every == 0:
            for sensor in sensors:
                s = kf.state
                z, _, visible = sensor.model(s.r[None], s.R[None], s.c, s.R_IS)
                idx = np.flatnonzero(visible[0])
                kf.update(sensor, Measurement(sensor.ids[idx], z[0, idx]))
        traces.append(np.trace(kf.P[9:15, 9:15]))
    return kf.P, np.array(traces)


@pytest.mark.parametrize("with_camera", [False, True])
def test_forecast_equals_the_full_filter_covariance_to_1e9_relative(with_camera: bool) -> None:
    """Batched forecast of 3 trajectories of different lengths = ESKF covariance on each (1e-9)."""
    sensors = [RangeSensor(LANDMARKS, max_range=3.0)] + ([_camera()] if with_camera else [])
    trajs = [_trajectory(3.0, 0.0), _trajectory(1.5, 0.7), _trajectory(2.2, 1.4)]
    P0s = np.stack([P0, 2 * P0, 0.5 * P0])
    result = Forecaster(NOISE, sensors).forecast(P0s, trajs, update_every=2, extrinsics=(C, R_IS))
    assert result.steps == sum(len(t) - 1 for t in trajs)
    for i, traj in enumerate(trajs):
        P_kf, traces = _filter_covariance(traj, sensors, P0s[i], update_every=2)
        assert np.abs(result.P[i] - P_kf).max() <= 1e-9 * np.abs(P_kf).max()
        np.testing.assert_allclose(np.diag(result.P[i]), np.diag(P_kf), rtol=1e-9)
        n = len(traj)
        np.testing.assert_allclose(result.bias_trace[i, :n], traces, rtol=1e-9)
        assert np.all(result.bias_trace[i, n:] == result.bias_trace[i, n - 1])  # padding
        np.testing.assert_allclose(
            result.position_trace[i, n - 1], np.trace(P_kf[:3, :3]), rtol=1e-9
        )


def test_a_trajectory_forecasts_the_same_alone_and_in_a_batch() -> None:
    """Batching, sorting and padding do not change any trajectory's result."""
    forecaster = Forecaster(NOISE, [RangeSensor(LANDMARKS)])
    trajs = [_trajectory(d, p) for d, p in [(1.0, 0.1), (2.5, 0.2), (0.05, 0.3), (1.7, 0.4)]]
    batch = forecaster.forecast(P0, trajs, extrinsics=(C, R_IS))
    for i, traj in enumerate(trajs):
        alone = forecaster.forecast(P0, [traj], extrinsics=(C, R_IS))
        np.testing.assert_allclose(batch.P[i], alone.P[0], rtol=1e-12, atol=1e-18)
    np.testing.assert_array_equal(batch.lengths, [len(t) for t in trajs])


def test_a_connector_batch_forecasts_as_the_list_of_its_trajectories() -> None:
    """The forecast reads a TrajectoryBatch's flat samples as they are laid out (each segment's
    first p and v from its offset): the same result, bit for bit, as the list it holds."""
    forecaster = Forecaster(NOISE, [RangeSensor(LANDMARKS)])
    trajs = [_trajectory(d, p) for d, p in [(1.0, 0.1), (2.5, 0.2), (0.05, 0.3), (1.7, 0.4)]]
    fields = {
        name: np.concatenate([getattr(tr, name) for tr in trajs])
        for name in ["t", "p", "v", "a", "R", "omega"]
    }
    batch = ragged([len(tr) for tr in trajs], **fields)
    P0s = np.stack([P0 * (1 + i) for i in range(len(trajs))])
    flat = forecaster.forecast(P0s, batch, extrinsics=(C, R_IS))
    listed = forecaster.forecast(P0s, list(batch), extrinsics=(C, R_IS))
    np.testing.assert_array_equal(flat.P, listed.P)
    np.testing.assert_array_equal(flat.variances, listed.variances)
    np.testing.assert_array_equal(flat.lengths, listed.lengths)


def test_bias_uncertainty_shrinks_under_motion_and_plateaus_when_still() -> None:
    """Excited motion shrinks tr(P_b); held still, the horizontal accel-bias variance plateaus."""
    sensor = RangeSensor(LANDMARKS, max_range=10.0)
    forecaster = Forecaster(ImuNoise(), [sensor])
    t = np.arange(0.0, 60.0 + 1e-9, 0.05)
    still = Trajectory.stationary(t, [0.3, 0.1, 0.5])
    moving = LissajousTrajectory(duration=60.0).evaluate(t)
    # Lever arm zero: ranges then see the position only, so tilt and horizontal bias stay confounded.
    res = forecaster.forecast(P0, [still, moving], extrinsics=(np.zeros(3), np.eye(3)))
    var = res.variances
    k30, k60 = np.searchsorted(t, 30.0), len(t) - 1
    bfx_still = var[0, :, 9]
    assert abs(bfx_still[k60] - bfx_still[k30]) < 0.01 * bfx_still[k60]  # plateau
    assert bfx_still[k60] > 0.1 * P0[9, 9]  # stays large: not observable when still
    assert var[0, k60, 11] < 0.01 * P0[11, 11]  # the vertical bias is observable (along g)
    assert res.bias_trace[1, k60] < 0.05 * res.bias_trace[1, 0]
    assert var[1, k60, 9] < 0.01 * bfx_still[k60]


def test_bad_forecast_inputs_are_rejected_by_message() -> None:
    """An empty batch, a P0 batch of the wrong size and an indefinite P0 raise specific errors."""
    forecaster = Forecaster(NOISE, [RangeSensor(LANDMARKS)])
    traj = _trajectory(0.5, 0.0)
    with pytest.raises(InputError, match="needs at least one trajectory, got 0"):
        forecaster.forecast(P0, [])
    with pytest.raises(InputError, match=r"P0 must have shape \(21, 21\) or \(1, 21, 21\)"):
        forecaster.forecast(np.stack([P0, P0]), [traj])
    bad = P0.copy()
    bad[0, 0] = -1.0
    with pytest.raises(CovarianceError, match=r"P0\[0\] is not positive definite"):
        forecaster.forecast(bad, [traj])
    # In a batch the kernel checks each P0; the first defective one in batch order is named.
    asym, nan = P0.copy(), P0.copy()
    asym[0, 1] += 1e-6
    nan[3, 3] = np.nan
    with pytest.raises(CovarianceError, match=r"P0\[1\] is not symmetric"):
        forecaster.forecast(np.stack([P0, asym, nan, bad]), [traj] * 4)
    with pytest.raises(NonFiniteError, match=r"P0\[2\]"):
        forecaster.forecast(np.stack([P0, P0, nan, bad]), [traj] * 4)
    # A P0 symmetric to rounding (1e-12 relative) is accepted, and used symmetrized.
    near = P0.copy()
    near[0, 1] += 1e-12 * np.abs(P0).max()
    got = forecaster.forecast(np.stack([P0, near]), [traj] * 2).P
    np.testing.assert_allclose(got[1], got[0], rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("with_camera", [False, True])
def test_compiled_forecast_equals_the_numpy_forecast_it_replaced(with_camera: bool) -> None:
    """Kernel = the previous numpy implementation (kept in the tests) on every output, to 1e-12."""
    sensors = [RangeSensor(LANDMARKS, max_range=3.0)] + ([_camera()] if with_camera else [])
    trajs = [_trajectory(d, p) for d, p in [(2.0, 0.1), (0.05, 0.3), (3.1, 0.2), (1.2, 0.9)]]
    P0s = np.stack([P0, 3 * P0, 0.5 * P0, P0])
    kwargs = {"update_every": 3, "extrinsics": (C, R_IS)}
    new = Forecaster(NOISE, sensors).forecast(P0s, trajs, **kwargs)  # type: ignore[arg-type]
    old = NumpyForecaster(NOISE, sensors).forecast(P0s, trajs, **kwargs)  # type: ignore[arg-type]
    assert new.steps == old.steps
    np.testing.assert_array_equal(new.lengths, old.lengths)
    for i in range(len(trajs)):
        assert np.abs(new.P[i] - old.P[i]).max() <= 1e-12 * np.abs(old.P[i]).max()
    np.testing.assert_allclose(new.variances, old.variances, rtol=1e-12)


def test_the_result_does_not_depend_on_the_thread_count() -> None:
    """One thread and every core give bit-identical covariances (each trajectory is computed by
    one thread with the same code), on a batch large enough to be split over the threads."""
    sensors = [RangeSensor(LANDMARKS), _camera()]
    trajs = [_trajectory(20.0 + 3.0 * i, 0.1 * i) for i in range(7)]
    assert sum(len(t) - 1 for t in trajs) >= PARALLEL_MIN_STEPS
    one = Forecaster(NOISE, sensors, threads=1).forecast(P0, trajs, extrinsics=(C, R_IS))
    every = Forecaster(NOISE, sensors, threads=0).forecast(P0, trajs, extrinsics=(C, R_IS))
    np.testing.assert_array_equal(one.P, every.P)
    np.testing.assert_array_equal(one.variances, every.variances)


def test_thread_settings_resolve_to_a_count_within_the_cores() -> None:
    """0 = every core, n > 0 at most the cores, n < 0 leaves |n| cores (keeping one)."""
    n = available_threads()
    assert resolve_threads(0) == n
    assert resolve_threads(1) == 1
    assert resolve_threads(n + 5) == n
    assert resolve_threads(-1) == max(1, n - 1)
    assert resolve_threads(-n - 3) == 1
    with pytest.raises(
        ConfigError, match=r"threads must be an integer \(0 = every core\), got 1.5"
    ):
        Forecaster(NOISE, threads=1.5)  # type: ignore[arg-type]


def test_a_sensor_without_compiled_rows_is_rejected_by_name() -> None:
    """Only the sensors whose rows the kernel computes are accepted."""
    with pytest.raises(
        ConfigError, match=r"must be RangeSensor or PinholeCamera .* got PoseSensor"
    ):
        Forecaster(NOISE, [PoseSensor(np.zeros(3), np.eye(3), np.diag(np.full(6, 1e-4)))])  # type: ignore[list-item]


_CONCURRENT = """
import sys, threading
import numpy as np
sys.path.insert(0, {test_dir!r})
from test_forecast import LANDMARKS, NOISE, P0, C, R_IS, _trajectory
from imu_ipp_ros.core.estimation.forecast import Forecaster
from imu_ipp_ros.core.estimation.forecast_kernel import forecast_slot
from imu_ipp_ros.core.estimation.forecast_threads import PARALLEL_MIN_STEPS
from imu_ipp_ros.core.estimation.sensors import RangeSensor
import numba

forecaster = Forecaster(NOISE, [RangeSensor(LANDMARKS)])
trajs = [_trajectory(30.0 + 2.0 * i, 0.1 * i) for i in range(6)]
assert sum(len(t) - 1 for t in trajs) >= PARALLEL_MIN_STEPS  # the parallel path
expected = Forecaster(NOISE, [RangeSensor(LANDMARKS)], threads=1).forecast(
    P0, trajs, extrinsics=(C, R_IS)
).P
errors = []

def work():
    for _ in range(5):
        got = forecaster.forecast(P0, trajs, extrinsics=(C, R_IS)).P
        if not np.array_equal(got, expected):
            errors.append("mismatch")

threads = [threading.Thread(target=work) for _ in range(4)]
for t in threads:
    t.start()
for t in threads:
    t.join()
print(numba.threading_layer(), len(errors))
"""


@pytest.mark.parametrize("layer", ["workqueue", "default"])
def test_concurrent_forecasts_from_python_threads_neither_crash_nor_differ(layer: str) -> None:
    """Four Python threads forecasting at once (as the planner node's worker thread and a caller
    may): the process survives — numba's workqueue layer aborts on concurrent launches without the
    kernel's lock — and every result equals the single-threaded one."""
    env = {**os.environ, "NUMBA_THREADING_LAYER": layer}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    code = _CONCURRENT.format(test_dir=str(Path(__file__).parent))
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=240
    )
    assert out.returncode == 0, out.stderr[-2000:]
    used, mismatches = out.stdout.split()
    assert mismatches == "0"
    if layer == "workqueue":
        assert used == "workqueue"


def test_read_only_inputs_reuse_the_one_compiled_kernel() -> None:
    """Read-only extrinsics and covariances (as the planner's nodes hold them) run the same
    compiled specialization as fresh arrays: numba types a read-only array differently, and each
    new specialization would cost a full compilation."""
    c, R = C.copy(), R_IS.copy()
    P = P0.copy()
    for a in (c, R, P):
        a.setflags(write=False)
    forecaster = Forecaster(NOISE, [RangeSensor(LANDMARKS)], threads=1)
    traj = [_trajectory(0.5, 0.0)]
    forecaster.forecast(P0, traj, extrinsics=(C, R_IS))
    before = len(forecast_slot.signatures)
    forecaster.forecast(P, traj, extrinsics=(c, R))
    assert len(forecast_slot.signatures) == before
