"""The HAP-style roadmap: the distortion bound on its edges, connectivity, sampling, the cache."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from imu_ipp_ros.core.arm import roadmap as roadmap_module
from imu_ipp_ros.core.arm.config import ArmSettings, RoadmapConfig
from imu_ipp_ros.core.arm.roadmap import Roadmap, build_roadmap, cache_key, load_or_build
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.errors import ConfigError, InputError, KinematicsError


@pytest.fixture(scope="module")
def small_config(settings: ArmSettings, tmp_path_factory: pytest.TempPathFactory) -> RoadmapConfig:
    """The configured roadmap at 200 vertices, caching under a temporary folder."""
    cache = tmp_path_factory.mktemp("roadmap-cache")
    return dataclasses.replace(settings.roadmap, n_vertices=200, k=10, cache_dir=str(cache))


@pytest.fixture(scope="module")
def small(arm: UR5, small_config: RoadmapConfig) -> Roadmap:
    """A 200-vertex roadmap of the configured arm."""
    return load_or_build(arm, small_config)


def test_every_edge_satisfies_the_distortion_bound(small: Roadmap, arm: UR5) -> None:
    """|d_q - lambda d_x| <= epsilon on every edge, with d_x recomputed from FK of the vertices."""
    i, j = small.edges.T
    T = arm.fk_many(small.q)
    angle = np.array(
        [np.linalg.norm(pin.log3(T[a, :3, :3].T @ T[b, :3, :3])) for a, b in zip(i, j, strict=True)]
    )
    w = small.config.rotation_weight
    d_x = np.sqrt(np.sum((T[i, :3, 3] - T[j, :3, 3]) ** 2, axis=1) + (w * angle) ** 2)
    d_q = np.linalg.norm(small.q[i] - small.q[j], axis=1)
    assert np.all(np.abs(d_q - small.scale * d_x) <= small.config.distortion + 1e-12)
    assert len(small.edges) >= len(small) - 1


def test_vertices_are_free_inside_the_boxes_and_match_fk(small: Roadmap, arm: UR5) -> None:
    """Each vertex pose is FK of its configuration, collision-free, inside the joint and work boxes."""
    cfg = small.config
    T = arm.fk_many(small.q)
    np.testing.assert_allclose(T[:, :3, 3], small.p, atol=1e-12)
    np.testing.assert_allclose(T[:, :3, :3], small.R, atol=1e-12)
    assert not arm.in_collision_many(small.q).any()
    assert np.all((small.q >= cfg.q_lower) & (small.q <= cfg.q_upper))
    assert np.all((small.p >= cfg.workspace_lower) & (small.p <= cfg.workspace_upper))
    assert len(small) >= 0.8 * cfg.n_vertices


def test_roadmap_is_one_connected_component(small: Roadmap) -> None:
    """A breadth-first search from vertex 0 along the edges reaches every vertex."""
    neighbours: list[set[int]] = [set() for _ in range(len(small))]
    for a, b in small.edges:
        neighbours[a].add(int(b))
        neighbours[b].add(int(a))
    seen, frontier = {0}, [0]
    while frontier:
        nxt = [n for v in frontier for n in neighbours[v] if n not in seen]
        seen.update(nxt)
        frontier = list(set(nxt))
    assert len(seen) == len(small)


def test_sampled_poses_are_feasible(small: Roadmap, arm: UR5) -> None:
    """>= 90 % of sampled poses have a collision-free IK solution within the limits."""
    p, R = small.sample(np.random.default_rng(2), 200)
    assert p.shape == (200, 3) and R.shape == (200, 3, 3)
    np.testing.assert_allclose(
        np.swapaxes(R, 1, 2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    feasible = 0
    for pk, Rk in zip(p, R, strict=True):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = Rk, pk
        try:
            arm.ik(T, small.q[small.nearest_vertex(pk, Rk)])
        except KinematicsError:
            continue
        feasible += 1
    assert feasible >= 180


def test_samples_stay_near_the_roadmap(small: Roadmap) -> None:
    """Every sample lies within 6 sigma of the noise from a vertex or an edge segment's chord."""
    p, _ = small.sample(np.random.default_rng(3), 300)
    a, b = small.p[small.edges[:, 0]], small.p[small.edges[:, 1]]
    ab = b - a
    s = np.clip(np.einsum("nei,ei->ne", p[:, None] - a[None], ab) / np.sum(ab * ab, 1), 0, 1)
    closest = a[None] + s[..., None] * ab[None]
    dist = np.min(np.linalg.norm(p[:, None] - closest, axis=2), axis=1)
    assert np.all(dist <= 6 * small.config.position_noise * np.sqrt(3))


def test_cache_returns_the_same_roadmap_without_rebuilding(
    arm: UR5, small: Roadmap, small_config: RoadmapConfig, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A second load reads the file keyed by the config hash; another seed means another key."""
    files = list(Path(str(small_config.cache_dir)).glob("roadmap-*.npz"))
    assert len(files) == 1

    def no_build(*_: object) -> Roadmap:
        raise AssertionError("rebuilt despite the cache")

    monkeypatch.setattr(roadmap_module, "build_roadmap", no_build)
    again = load_or_build(arm, small_config)
    np.testing.assert_array_equal(again.q, small.q)
    np.testing.assert_array_equal(again.edges, small.edges)
    assert cache_key(arm, small_config) != cache_key(arm, dataclasses.replace(small_config, seed=1))
    assert cache_key(arm, small_config) == cache_key(
        arm, dataclasses.replace(small_config, cache_dir="/elsewhere")
    )


def test_build_is_deterministic_for_a_seed(arm: UR5, small_config: RoadmapConfig) -> None:
    """Two builds with the same seed give identical vertices and edges."""
    cfg = dataclasses.replace(small_config, n_vertices=40, k=6)
    first, second = build_roadmap(arm, cfg), build_roadmap(arm, cfg)
    np.testing.assert_array_equal(first.q, second.q)
    np.testing.assert_array_equal(first.edges, second.edges)


def test_bad_roadmap_config_and_sample_count_are_rejected(small: Roadmap) -> None:
    """Negative distortion, inverted boxes, a non-finite corner, too few neighbours and a
    negative sample count raise clear errors naming the parameter, the value and the range."""
    with pytest.raises(
        ConfigError,
        match=r"roadmap\.distortion = -0\.1 is out of range: allowed \(0, inf\) .*\[rad\]",
    ):
        RoadmapConfig(distortion=-0.1)
    with pytest.raises(
        ConfigError, match=r"roadmap\.workspace_lower must be < roadmap\.workspace_upper"
    ):
        RoadmapConfig(workspace_lower=[1.0, 0.0, 0.0], workspace_upper=[0.5, 1.0, 1.0])
    with pytest.raises(ConfigError, match=r"roadmap\.q_lower must be 6 finite numbers, got \[0\.0"):
        RoadmapConfig(q_lower=[0.0, float("nan"), 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ConfigError, match=r"roadmap\.k = 0 is out of range: allowed \[1, inf\)"):
        RoadmapConfig(k=0)
    with pytest.raises(InputError, match="n must be a non-negative integer, got -1"):
        small.sample(np.random.default_rng(0), -1)
