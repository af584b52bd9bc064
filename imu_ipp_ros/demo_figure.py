"""The demo's results read back from its recording: the time series and the figure ``demo.png``.

:func:`read_series` decodes the estimator's covariance, the estimated and true IMU positions and the
trajectory publication times from ``demo.mcap`` (``ros.bag``); :func:`plot_demo` draws the bias and
position standard deviations over time and the executed 3-D path; :func:`plot_compare` draws the
traces of several runs (``imu-ipp demo --compare``) in one figure; :func:`position_error` is the
estimate's distance from the truth.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .core.checks import Array
from .core.estimation.state import ACCEL_BIAS, BIAS, GYRO_BIAS, POSITION, STATE_DIM
from .ros import topics

__all__ = ["plot_compare", "plot_demo", "position_error", "read_series"]


def position_error(series: Mapping[str, Array]) -> tuple[float, float]:
    """Median and max |p_est - p_true| [m] from the first stretch on (truth at the nearest step)."""
    first = series["t_segments"][0] if series["t_segments"].size else -np.inf
    keep = series["t_est"] >= first
    t_est, p_est, t_true = series["t_est"][keep], series["p_est"][keep], series["t_truth"]
    if not t_est.size or not t_true.size:
        return (np.nan, np.nan)
    k = np.clip(np.searchsorted(t_true, t_est), 0, t_true.size - 1)
    err = np.linalg.norm(p_est - series["p_truth"][k], axis=1)
    return float(np.median(err)), float(err.max())


def read_series(mcap: Path) -> dict[str, Array]:
    """Time series for the figure, read back from the recording.

    Returns:
        ``t_cov``, ``accel_bias_std`` (N, 3), ``gyro_bias_std`` (N, 3), ``position_std`` (N, 3),
        ``bias_trace``, ``position_var`` (N,), ``t_truth``, ``p_truth`` (M, 3), ``t_est``,
        ``p_est`` (K, 3), ``t_segments`` (S,).
    """
    from .ros.bag import BagReader, decode

    cov: list[tuple[float, Array]] = []
    truth: list[tuple[float, Array]] = []
    est: list[tuple[float, Array]] = []
    seg: list[float] = []
    with BagReader(mcap) as bag:
        read = [topics.COVARIANCE, topics.GROUND_TRUTH, topics.ODOMETRY, topics.JOINT_TRAJECTORY]
        for m in bag.messages(read):
            t = m.log_time_ns * 1e-9
            msg = decode(m)
            if m.topic == topics.COVARIANCE:
                cov.append((t, np.diag(np.asarray(msg.data).reshape(STATE_DIM, STATE_DIM))))
            elif m.topic == topics.JOINT_TRAJECTORY:
                seg.append(t)
            else:
                pos = msg.pose.pose.position
                (truth if m.topic == topics.GROUND_TRUTH else est).append(
                    (t, np.array([pos.x, pos.y, pos.z]))
                )
    d = np.array([c for _, c in cov]).reshape(-1, STATE_DIM)
    return {
        "t_cov": np.array([t for t, _ in cov]),
        "accel_bias_std": np.sqrt(d[:, ACCEL_BIAS]),
        "gyro_bias_std": np.sqrt(d[:, GYRO_BIAS]),
        "position_std": np.sqrt(d[:, POSITION]),
        "bias_trace": d[:, BIAS].sum(axis=1),
        "position_var": d[:, POSITION].sum(axis=1),
        "t_truth": np.array([t for t, _ in truth]),
        "p_truth": np.array([p for _, p in truth]).reshape(-1, 3),
        "t_est": np.array([t for t, _ in est]),
        "p_est": np.array([p for _, p in est]).reshape(-1, 3),
        "t_segments": np.array(seg),
    }


def plot_demo(series: Mapping[str, Array], path: Path) -> None:
    """The demo figure: bias stds, position stds (segment starts marked) and the 3-D path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 4.5))
    t = series["t_cov"]
    axes = [
        fig.add_subplot(1, 3, 1),
        fig.add_subplot(1, 3, 2),
        fig.add_subplot(1, 3, 3, projection="3d"),
    ]
    for k, axis in enumerate("xyz"):
        axes[0].semilogy(t, series["accel_bias_std"][:, k], label=f"accel b_{axis} [m/s²]")
        axes[0].semilogy(t, series["gyro_bias_std"][:, k], "--", label=f"gyro b_{axis} [rad/s]")
        axes[1].plot(t, series["position_std"][:, k] * 1e3, label=f"σ_{axis}")
    for ax in axes[:2]:
        for ts in series["t_segments"]:
            ax.axvline(ts, color="0.8", lw=0.8, zorder=0)
        ax.set_xlabel("simulated time [s]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    axes[0].set_title("IMU bias standard deviations")
    axes[1].set_title("position standard deviation [mm]")
    # Estimates from the first stretch on (before it the filter is still being initialised).
    first = series["t_segments"][0] if series["t_segments"].size else -np.inf
    p, q = series["p_truth"], series["p_est"][series["t_est"] >= first]
    axes[2].plot(p[:, 0], p[:, 1], p[:, 2], lw=1.2, label="executed (truth)")
    if len(q):
        axes[2].plot(q[:, 0], q[:, 1], q[:, 2], lw=0.8, alpha=0.7, label="estimated")
    axes[2].set_title("executed IMU path in base_link [m]")
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_compare(runs: Mapping[str, Mapping[str, Array]], path: Path) -> None:
    """``tr(P_r)`` and ``tr(P_b)`` of the estimator over time, one line per run (``--compare``),
    each run's trajectory publications marked on its own line's colour."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for label, series in runs.items():
        t = series["t_cov"]
        (line,) = axes[0].semilogy(t, series["position_var"], label=label)
        axes[1].semilogy(t, series["bias_trace"], color=line.get_color(), label=label)
        for ts in series["t_segments"]:
            axes[0].axvline(ts, color=line.get_color(), lw=0.6, alpha=0.3, zorder=0)
    axes[0].set_ylabel("localization trace tr(P_r) [m²]")
    axes[1].set_ylabel("bias trace tr(P_b)")
    axes[1].set_xlabel("simulated time [s] (thin lines: trajectories published)")
    axes[0].set_title("Closed loop, same seed: the estimator's traces", fontsize=10)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
