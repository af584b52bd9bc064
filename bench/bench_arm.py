"""Benchmark the UR5 feasibility layer: IK, FK, collision checks, joint trajectories, roadmap.

Run: ``.venv/bin/python bench/bench_arm.py`` (prints a table; builds a 2000-pose roadmap in a
temporary cache folder, then loads it again from the cache).
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.arm.config import load_arm_settings
from imu_ipp_ros.core.arm.joint_trajectory import to_joint_trajectory
from imu_ipp_ros.core.arm.roadmap import load_or_build
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.arm.validator import ArmEdgeValidator
from imu_ipp_ros.core.trajectories.trajectory import Trajectory

ARM_YAML = Path(__file__).resolve().parents[1] / "config" / "arm.yaml"


def per_call(fn: Callable[[int], object], n: int) -> float:
    """Mean wall time of ``fn(i)`` over ``n`` calls [s]."""
    start = time.perf_counter()
    for i in range(n):
        fn(i)
    return (time.perf_counter() - start) / n


def edge_trajectory(arm: UR5, q0: np.ndarray, rate_hz: float, duration: float) -> Trajectory:
    """The IMU trajectory of a smooth 2 s joint motion around ``q0`` (FK + central differences)."""
    amp = np.array([0.3, 0.2, 0.2, 0.3, 0.3, 0.5])
    w = np.array([1.0, 1.3, 0.7, 1.1, 0.9, 1.5])
    t = np.arange(0.0, duration + 1e-9, 1.0 / rate_hz)
    eps = 1e-4
    T0, Tp, Tm = (arm.fk_many(q0 + amp * np.sin(w * (t[:, None] + d))) for d in (0, eps, -eps))
    p, R = T0[:, :3, 3], T0[:, :3, :3]
    v = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * eps)
    a = (Tp[:, :3, 3] - 2 * p + Tm[:, :3, 3]) / eps**2
    omega = (
        so3.log(np.swapaxes(R, 1, 2) @ Tp[:, :3, :3])
        - so3.log(np.swapaxes(R, 1, 2) @ Tm[:, :3, :3])
    ) / (2 * eps)
    return Trajectory(t, p, v, a, R, omega)


def main() -> None:
    settings = load_arm_settings(ARM_YAML)
    t0 = time.perf_counter()
    arm = UR5.from_config(settings.arm)
    load_s = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    Q = rng.uniform(arm.lower, arm.upper, (8000, 6))
    hit = arm.in_collision_many(Q)
    free, colliding = Q[~hit][:1000], Q[hit][:1000]
    poses = arm.fk_many(free)
    seeds = free + rng.normal(0.0, 0.05, free.shape)

    rows: list[tuple[str, float, str]] = [
        ("model load (URDF, convex hulls, pairs)", load_s * 1e3, "ms")
    ]
    rows.append(("FK (IMU frame)", per_call(lambda i: arm.fk(free[i]), len(free)) * 1e6, "us"))
    rows.append(
        (
            "collision check, free q",
            per_call(lambda i: arm.in_collision(free[i]), len(free)) * 1e6,
            "us",
        )
    )
    rows.append(
        (
            "collision check, colliding q",
            per_call(lambda i: arm.in_collision(colliding[i]), len(colliding)) * 1e6,
            "us",
        )
    )
    rows.append(
        (
            "IK warm-started (8 branches + collision)",
            per_call(lambda i: arm.ik(poses[i], seeds[i]), len(free)) * 1e6,
            "us",
        )
    )
    t0 = time.perf_counter()
    arm.ik_candidates(poses, seeds)
    rows.append(
        ("IK batched, per pose (all poses)", (time.perf_counter() - t0) / len(free) * 1e6, "us")
    )
    q0 = np.array([0.0, -1.7, 1.5, -1.4, -1.57, 0.0])
    edge = edge_trajectory(arm, q0, 20.0, 2.0)
    rows.append(
        (
            f"joint trajectory, {len(edge)}-sample edge (4 substeps)",
            per_call(lambda i: to_joint_trajectory(arm, edge, q0), 20) * 1e3,
            "ms",
        )
    )
    validator = ArmEdgeValidator(arm)
    rows.append(
        (
            f"edge validator, batch of 8 {len(edge)}-sample edges, per edge",
            per_call(lambda i: validator.validate_many([edge] * 8, [q0] * 8), 20) / 8 * 1e3,
            "ms",
        )
    )
    with tempfile.TemporaryDirectory() as cache:
        cfg = dataclasses.replace(settings.roadmap, cache_dir=cache)
        t0 = time.perf_counter()
        roadmap = load_or_build(arm, cfg)
        rows.append(
            (f"roadmap build, {cfg.n_vertices} poses -> {len(roadmap)} kept, "
             f"{len(roadmap.edges)} edges", time.perf_counter() - t0, "s")
        )  # fmt: skip
        t0 = time.perf_counter()
        load_or_build(arm, cfg)
        rows.append(("roadmap load from cache", (time.perf_counter() - t0) * 1e3, "ms"))
    t0 = time.perf_counter()
    roadmap.sample(rng, 10000)
    rows.append(
        ("roadmap sampler, per pose (10000)", (time.perf_counter() - t0) / 10000 * 1e6, "us")
    )

    width = max(len(r[0]) for r in rows)
    print(f"{'measure':<{width}}  {'value':>10}  unit")
    for name, value, unit in rows:
        print(f"{name:<{width}}  {value:>10.2f}  {unit}")


if __name__ == "__main__":
    main()
