"""Estimator-only demo: the ESKF on a simulated excited trajectory with range landmarks.

The IMU (paper noise: 0.0196 m/s², 0.0017 rad/s at 200 Hz, random-walk biases) rides a smooth 6-DoF
Lissajous motion; six landmarks give 0.02 m ranges at 10 Hz. The filter starts from a static
alignment-like prior with unknown biases and extrinsics. Saves ``<out>/estimator_demo.png`` (bias
and position standard deviations and errors over time) and prints a summary. Runs in seconds; no ROS.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ..core import so3
from ..core.checks import Array
from ..core.errors import ConfigError
from ..core.estimation.eskf import ESKF, NominalState
from ..core.estimation.imu import ImuNoise, simulate_imu
from ..core.estimation.sensors import RangeSensor
from ..core.estimation.state import (
    ACCEL_BIAS,
    ATTITUDE,
    EXTRINSIC_POSITION,
    EXTRINSIC_ROTATION,
    GYRO_BIAS,
    POSITION,
    STATE_DIM,
    VELOCITY,
)
from ..core.trajectories.trajectory import Trajectory

__all__ = ["excited_trajectory", "run_estimator_demo"]

IMU_RATE_HZ = 200.0
RANGE_EVERY = 20  # IMU samples between range updates: 10 Hz
LANDMARKS = np.array(
    [
        [2.0, 0.0, 0.5],
        [-1.5, 1.0, 0.2],
        [0.0, -2.0, 1.5],
        [0.5, 2.0, -0.5],
        [1.5, 1.5, 2.0],
        [-1.0, -1.0, -1.0],
    ]
)
EXTRINSIC_C = np.array([0.05, 0.0, 0.03])
# Initial std of δr, δv, δθ, δb_f, δb_w, δc, δz (3 each).
P0_STD = np.repeat([0.05, 0.05, 0.02, 0.1, 0.01, 0.02, 0.02], 3)


def excited_trajectory(duration: float, rate_hz: float = IMU_RATE_HZ) -> Trajectory:
    """Closed-form Lissajous position and sinusoidal rotation vector, sampled at ``rate_hz``.

    Rotation ``R = Exp(φ(t))``, body rate ``ω = J_r(φ) φ̇`` (exact), accelerations up to ~1 m/s²
    and rates up to ~1.5 rad/s: enough excitation for every bias to become observable.
    """
    t = np.arange(0.0, duration + 1e-9, 1.0 / rate_hz)[:, None]
    A, w, s = np.array([0.4, 0.3, 0.2]), np.array([1.1, 1.7, 2.3]), np.array([0.0, 0.5, 1.0])
    B, u, q = np.array([0.6, 0.5, 0.8]), np.array([1.3, 0.9, 1.9]), np.array([0.3, 1.2, 0.0])
    phi = B * np.sin(u * t + q)
    omega = np.einsum("nij,nj->ni", so3.right_jacobian(phi), B * u * np.cos(u * t + q))
    return Trajectory(
        t[:, 0],
        np.array([0.5, 0.0, 0.6]) + A * np.sin(w * t + s),
        A * w * np.cos(w * t + s),
        -A * w**2 * np.sin(w * t + s),
        so3.exp(phi),
        omega,
    )


def run_estimator_demo(args: argparse.Namespace) -> int:
    """Run the demo with ``args.out`` (folder), ``args.duration`` [s] and ``args.seed``; returns 0."""
    if not args.duration > 1.0:
        raise ConfigError(f"--duration must be > 1 s, got {args.duration!r}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    started = time.perf_counter()
    traj = excited_trajectory(float(args.duration))
    noise = ImuNoise()
    e0 = P0_STD * rng.standard_normal(STATE_DIM)
    imu = simulate_imu(traj, noise, rng, accel_bias0=e0[ACCEL_BIAS], gyro_bias0=e0[GYRO_BIAS])
    sensor = RangeSensor(LANDMARKS, noise_std=0.02, max_range=10.0)
    R_IS = np.eye(3)
    state = NominalState(
        r=traj.p[0] - e0[POSITION],
        v=traj.v[0] - e0[VELOCITY],
        R=traj.R[0] @ so3.exp(-e0[ATTITUDE]),
        c=EXTRINSIC_C - e0[EXTRINSIC_POSITION],
        R_IS=R_IS @ so3.exp(-e0[EXTRINSIC_ROTATION]),
    )
    kf = ESKF(state, np.diag(P0_STD**2), noise, imu0=(imu.accel[0], imu.gyro[0]), t0=imu.t[0])
    n = len(imu)
    std = np.empty((n, STATE_DIM))
    err = np.empty((n, 4))  # |position|, |velocity|, |accel bias|, |gyro bias| errors
    std[0] = P0_STD
    err[0] = [np.linalg.norm(e0[b]) for b in (POSITION, VELOCITY, ACCEL_BIAS, GYRO_BIAS)]
    for k in range(1, n):
        kf.predict_to(imu.t[k], imu.accel[k], imu.gyro[k])
        if k % RANGE_EVERY == 0:
            kf.update(sensor, sensor.measure(traj.p[k], traj.R[k], EXTRINSIC_C, R_IS, rng))
        s = kf.state
        std[k] = np.sqrt(np.diag(kf.P))
        err[k] = [
            np.linalg.norm(traj.p[k] - s.r),
            np.linalg.norm(traj.v[k] - s.v),
            np.linalg.norm(imu.accel_bias[k] - s.b_f),
            np.linalg.norm(imu.gyro_bias[k] - s.b_w),
        ]
    elapsed = time.perf_counter() - started
    figure = out / "experiments.estimator_demo.png"
    _plot(imu.t, std, err, figure)
    _summary(std, err, n, elapsed, figure)
    return 0


def _plot(t: Array, std: Array, err: Array, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    panels = [
        (axes[0], ACCEL_BIAS, 2, "accel bias [m/s²]"),
        (axes[1], GYRO_BIAS, 3, "gyro bias [rad/s]"),
        (axes[2], POSITION, 0, "position [m]"),
    ]
    for ax, block, e, label in panels:
        for axis, name in enumerate("xyz"):
            ax.semilogy(t, std[:, block][:, axis], label=f"σ {name}")
        ax.semilogy(t, err[:, e], "k", lw=0.8, alpha=0.6, label="|error|")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="upper right", fontsize=8, ncol=4)
    axes[0].set_title("ESKF on an excited trajectory with 6 range landmarks (10 Hz, 0.02 m)")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _summary(std: Array, err: Array, n: int, elapsed: float, figure: Path) -> None:
    def block(k: int, sl: slice) -> float:
        return float(np.sqrt(np.sum(std[k, sl] ** 2)))

    print(f"estimator demo: {n} IMU samples at {IMU_RATE_HZ:g} Hz in {elapsed:.1f} s")
    print(f"{'':22}{'start':>12}{'end':>12}{'end |error|':>14}")
    for name, sl, e in [
        ("position σ [m]", POSITION, 0),
        ("accel bias σ [m/s²]", ACCEL_BIAS, 2),
        ("gyro bias σ [rad/s]", GYRO_BIAS, 3),
    ]:
        print(f"{name:22}{block(0, sl):>12.3g}{block(n - 1, sl):>12.3g}{err[-1, e]:>14.3g}")
    print(f"figure: {figure}")
