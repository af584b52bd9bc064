"""GP vs minimum snap on the same waypoints and time allocation (paper Fig. "Accelerations on x, y
and z"): saves the per-axis acceleration plot and prints peak and RMS acceleration per axis.

Both trajectories pass through the same waypoints at the same knot times, allocated by the shared
trapezoid rule for the same v_max and a_max (config/trajectory.yaml). The GP trajectory is what the
planner builds: consecutive :class:`~imu_ipp_ros.core.trajectories.gp.GPConnector` segments, each node with
v = a = 0 ("higher derivatives constrained to zero"); the minimum-snap one is the single C⁴
polynomial of :func:`~imu_ipp_ros.core.trajectories.minsnap.minimum_snap` through all waypoints.
Run: ``.venv/bin/python bench/plot_gp_vs_minsnap.py OUT_DIR [--seed 0] [--waypoints 8]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from imu_ipp_ros.core.trajectories.connectors import ConnectorConfig
from imu_ipp_ros.core.trajectories.gp import GPConnector, load_trajectory_config
from imu_ipp_ros.core.trajectories.minsnap import minimum_snap
from imu_ipp_ros.core.trajectories.time_allocation import allocate_times
from imu_ipp_ros.core.trajectories.trajectory import KinematicState, Trajectory

CONFIG = Path(__file__).resolve().parents[1] / "config" / "trajectory.yaml"


def compare(
    waypoints: np.ndarray, connector: GPConnector, cfg: ConnectorConfig
) -> tuple[Trajectory, np.ndarray, np.ndarray]:
    """GP chain trajectory, min-snap accelerations at its sample times, and the knot times."""
    times = allocate_times(waypoints, cfg.v_max, cfg.a_max, min_duration=cfg.min_duration)
    state, parts = KinematicState.at_rest(waypoints[0], t=float(times[0])), []
    for k in range(1, len(waypoints)):
        parts.append(connector.connect(state, waypoints[k], np.eye(3), times[k] - times[k - 1]))
        state = parts[-1].final_state
    gp = Trajectory.concatenate(parts)
    return gp, minimum_snap(waypoints, times).evaluate(gp.t, 2), times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", type=Path, help="folder for gp_vs_minsnap_accelerations.png")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--waypoints", type=int, default=8)
    args = parser.parse_args()
    cfg, gp_cfg = load_trajectory_config(CONFIG)
    rng = np.random.default_rng(args.seed)
    # Waypoints in the UR5 workspace in front of the base (the planner's sampling box).
    pts = rng.uniform([0.2, -0.4, 0.2], [0.7, 0.4, 0.7], (args.waypoints, 3))
    gp, ms_acc, times = compare(pts, GPConnector(cfg, gp_cfg), cfg)
    print(
        f"{len(pts)} waypoints, {times[-1] - times[0]:.2f} s, v_max {cfg.v_max} m/s, a_max {cfg.a_max} m/s²"
    )
    print(f"{'axis':<5} {'GP peak':>9} {'MS peak':>9} {'GP RMS':>9} {'MS RMS':>9}   [m/s²]")
    for d, axis in enumerate("xyz"):
        g, m = gp.a[:, d], ms_acc[:, d]
        print(
            f"{axis:<5} {np.abs(g).max():>9.3f} {np.abs(m).max():>9.3f} "
            f"{np.sqrt(np.mean(g * g)):>9.3f} {np.sqrt(np.mean(m * m)):>9.3f}"
        )
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for d, ax in enumerate(axes):
        ax.plot(gp.t, gp.a[:, d], color="tab:blue", label="GP regression")
        ax.plot(gp.t, ms_acc[:, d], color="tab:orange", label="minimum snap")
        for tk in times:
            ax.axvline(tk, color="0.85", lw=0.8, zorder=0)
        ax.set_ylabel(f"$a_{'xyz'[d]}$ [m/s²]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right")
    axes[0].set_title(
        f"Accelerations on x, y and z (same waypoints and times, a_max = {cfg.a_max} m/s²)"
    )
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    out = args.out_dir / "gp_vs_minsnap_accelerations.png"
    fig.savefig(out, dpi=120)
    print(f"saved {out}")


if __name__ == "__main__":
    main()
