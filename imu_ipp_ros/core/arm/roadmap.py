"""A HAP-style roadmap of sensor poses whose task-space and joint-space distances agree.

The Hausdorff approximation planner (Sukkar et al. 2022, "Motion planning in task space with
Gromov-Hausdorff approximations") restricts task-space planning to a subspace on which moving a
short way in SE(3) is also a short move in joint space. Here:

1. vertices: configurations drawn uniformly from a joint box (one IK branch, the cable-safe wrist
   range), kept when collision-free with the IMU inside the workspace box; each vertex is the IMU
   pose ``(p, R)`` with its configuration ``q``;
2. edges: each vertex's ``k`` nearest neighbours in SE(3), under
   ``d_x = sqrt(|p_i - p_j|^2 + (w |log(R_i^T R_j)|)^2)``, kept when the joint distance
   ``d_q = |q_i - q_j|`` obeys the distortion bound ``|d_q - lambda d_x| <= epsilon`` and the
   straight joint path between them is collision-free;
3. the largest connected component is kept.

The roadmap is the RRT*'s pose sampler (``(rng, n) -> (p, R)``): poses near vertices or along edges,
slightly perturbed. Builds are cached on disk, keyed by a hash of the arm (URDF, mount, obstacles,
limits) and the roadmap configuration.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import ConfigError, InputError, PlanningError

from ..checks import Array
from .config import RoadmapConfig
from .ur5 import UR5

_CACHE_VERSION = 1
# Configurations drawn per batch while filling the vertex set, and the give-up factor.
_BATCH = 4096
_MAX_DRAWS_PER_VERTEX = 200


@dataclass(frozen=True)
class Roadmap:
    """The pruned roadmap.

    Attributes:
        p: IMU positions in ``base_link``, (V, 3) [m].
        R: IMU orientations ``R_WI``, (V, 3, 3).
        q: Configurations, (V, 6) [rad].
        edges: Vertex index pairs ``i < j``, (E, 2).
        scale: The joint-per-task scale ``lambda`` used [rad/m].
        config: The configuration it was built with.
    """

    p: Array
    R: Array
    q: Array
    edges: NDArray[np.int64]
    scale: float
    config: RoadmapConfig

    def __post_init__(self) -> None:
        for name in ("p", "R", "q", "edges"):
            arr = np.array(getattr(self, name), copy=True)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if len(self.edges) == 0:
            raise PlanningError("a roadmap needs at least one edge, got none")

    def __len__(self) -> int:
        return int(self.p.shape[0])

    def task_distance(self, i: NDArray[np.int64], j: NDArray[np.int64]) -> Array:
        """``d_x`` between vertices ``i`` and ``j`` (elementwise) [m]."""
        return _task_distance(self.p[i], self.R[i], self.p[j], self.R[j], self.config)

    def joint_distance(self, i: NDArray[np.int64], j: NDArray[np.int64]) -> Array:
        """``d_q`` between vertices ``i`` and ``j`` (elementwise) [rad]."""
        return np.linalg.norm(self.q[i] - self.q[j], axis=-1)

    def sample(self, rng: np.random.Generator, n: int) -> tuple[Array, Array]:
        """Draw ``n`` poses near the roadmap: the RRT*'s pose sampler.

        A share ``edge_fraction`` lies at a uniform point along a uniformly chosen edge (position
        linear, rotation geodesic), the rest at a uniformly chosen vertex; each is then perturbed by
        ``N(0, position_noise^2)`` in position and ``Exp(N(0, rotation_noise^2))`` in rotation
        (right perturbation, in the IMU frame).

        Returns:
            ``p`` (n, 3) [m] and ``R`` (n, 3, 3) (``R_WI``) in ``base_link``.
        """
        if int(n) != n or n < 0:
            raise InputError(f"n must be a non-negative integer, got {n!r}")
        n = int(n)
        cfg = self.config
        on_edge = rng.random(n) < cfg.edge_fraction
        e = self.edges[rng.integers(0, len(self.edges), n)]
        v = rng.integers(0, len(self), n)
        i = np.where(on_edge, e[:, 0], v)
        j = np.where(on_edge, e[:, 1], v)
        s = np.where(on_edge, rng.random(n), 0.0)
        p = (1.0 - s)[:, None] * self.p[i] + s[:, None] * self.p[j]
        rel = so3.log(np.swapaxes(self.R[i], -1, -2) @ self.R[j])
        R = self.R[i] @ so3.exp(s[:, None] * rel)
        p = p + rng.normal(0.0, 1.0, (n, 3)) * cfg.position_noise
        R = R @ so3.exp(rng.normal(0.0, 1.0, (n, 3)) * cfg.rotation_noise)
        return p, R

    def nearest_vertex(self, p: Array, R: Array) -> int:
        """Index of the vertex nearest the pose ``(p (3,), R (3, 3))`` in ``d_x``."""
        d = _task_distance(self.p, self.R, p[None], R[None], self.config)
        return int(np.argmin(d))


def _task_distance(p1: Array, R1: Array, p2: Array, R2: Array, cfg: RoadmapConfig) -> Array:
    angle = np.linalg.norm(so3.log(np.swapaxes(R1, -1, -2) @ R2), axis=-1)
    return np.sqrt(np.sum((p1 - p2) ** 2, axis=-1) + (cfg.rotation_weight * angle) ** 2)


def _sample_vertices(ur5: UR5, cfg: RoadmapConfig, rng: np.random.Generator) -> Array:
    """Collision-free configurations with the IMU inside the workspace box, (n_vertices, 6)."""
    lo = np.maximum(cfg.q_lower, ur5.lower)
    hi = np.minimum(cfg.q_upper, ur5.upper)
    if np.any(lo >= hi):
        raise ConfigError(
            f"roadmap joint box [{cfg.q_lower.tolist()}, {cfg.q_upper.tolist()}] does not overlap "
            f"the joint limits [{ur5.lower.tolist()}, {ur5.upper.tolist()}]"
        )
    w_lo, w_hi = cfg.workspace_lower, cfg.workspace_upper
    kept: list[Array] = []
    count, draws = 0, 0
    while count < cfg.n_vertices:
        if draws > _MAX_DRAWS_PER_VERTEX * cfg.n_vertices:
            raise PlanningError(
                f"only {count} of {cfg.n_vertices} roadmap vertices found in {draws} draws: the "
                "joint box, workspace box and obstacles leave (almost) no free sensor poses"
            )
        Q = rng.uniform(lo, hi, (_BATCH, 6))
        draws += _BATCH
        pos = ur5.fk_many(Q)[:, :3, 3]
        inside = np.all((pos >= w_lo) & (pos <= w_hi), axis=1)
        Q = Q[inside]
        Q = Q[~ur5.in_collision_many(Q)]
        kept.append(Q)
        count += len(Q)
    return np.concatenate(kept)[: cfg.n_vertices]


def _free_path(ur5: UR5, q1: Array, q2: Array, checks: int) -> NDArray[np.bool_]:
    """Whether the straight joint paths ``q1 -> q2`` (E, 6) are collision-free at interior points."""
    s = np.arange(1, checks + 1) / (checks + 1)
    Q = q1[:, None, :] + s[None, :, None] * (q2 - q1)[:, None, :]
    hit = ur5.in_collision_many(Q.reshape(-1, 6)).reshape(len(q1), checks)
    return np.asarray(~hit.any(axis=1), dtype=bool)


def build_roadmap(ur5: UR5, config: RoadmapConfig) -> Roadmap:
    """Build the roadmap (no cache); deterministic for a given ``config.seed``.

    Raises:
        PlanningError: too few free poses, or no edge satisfies the distortion bound.
    """
    cfg = config
    rng = np.random.default_rng(cfg.seed)
    Q = _sample_vertices(ur5, cfg, rng)
    T = ur5.fk_many(Q)
    p, R = T[:, :3, 3], T[:, :3, :3]
    # The chordal embedding |R_i - R_j|_F = 2 sqrt(2) sin(theta / 2) ~ sqrt(2) theta finds the
    # neighbours; the exact geodesic d_x is computed for them.
    embed = np.concatenate([p, R.reshape(-1, 9) * cfg.rotation_weight / np.sqrt(2.0)], axis=1)
    k = min(cfg.k, len(Q) - 1)
    _, nbr = cKDTree(embed).query(embed, k=k + 1)
    i = np.repeat(np.arange(len(Q)), k)
    j = nbr[:, 1:].reshape(-1)
    pairs = np.unique(np.sort(np.stack([i, j], axis=1), axis=1), axis=0)
    a, b = pairs[:, 0], pairs[:, 1]
    d_x = _task_distance(p[a], R[a], p[b], R[b], cfg)
    d_q = np.linalg.norm(Q[a] - Q[b], axis=1)
    scale = float(np.median(d_q / d_x)) if cfg.scale is None else cfg.scale
    ok = np.abs(d_q - scale * d_x) <= cfg.distortion
    pairs = pairs[ok]
    pairs = pairs[_free_path(ur5, Q[pairs[:, 0]], Q[pairs[:, 1]], cfg.edge_checks)]
    if len(pairs) == 0:
        raise PlanningError(
            f"no roadmap edge satisfies |d_q - {scale:.3g} d_x| <= {cfg.distortion} rad and is "
            "collision-free; raise roadmap.distortion or roadmap.k"
        )
    n = len(Q)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    keep = labels == np.bincount(labels).argmax()
    index = np.full(n, -1)
    index[keep] = np.arange(int(keep.sum()))
    edges = index[pairs[keep[pairs[:, 0]]]]
    return Roadmap(p=p[keep], R=R[keep], q=Q[keep], edges=edges, scale=scale, config=cfg)


def cache_key(ur5: UR5, config: RoadmapConfig) -> str:
    """SHA-256 of the arm's fingerprint and the roadmap configuration (without ``cache_dir``)."""
    payload = {"version": _CACHE_VERSION, "arm": ur5.fingerprint, "roadmap": config.fingerprint()}
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/imu_ipp_ros`` (``~/.cache/imu_ipp_ros`` when unset)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "imu_ipp_ros"


def load_or_build(ur5: UR5, config: RoadmapConfig) -> Roadmap:
    """The cached roadmap for this arm and configuration, building (and caching) it if needed.

    The cache file is ``<cache_dir>/roadmap-<key>.npz``; a corrupt file is rebuilt.
    """
    folder = Path(config.cache_dir) if config.cache_dir is not None else default_cache_dir()
    path = folder / f"roadmap-{cache_key(ur5, config)[:32]}.npz"
    if path.is_file():
        try:
            with np.load(path) as f:
                return Roadmap(
                    p=f["p"], R=f["R"], q=f["q"], edges=f["edges"], scale=float(f["scale"]),
                    config=config,
                )  # fmt: skip
        except (OSError, KeyError, ValueError):
            path.unlink(missing_ok=True)
    roadmap = build_roadmap(ur5, config)
    folder.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, p=roadmap.p, R=roadmap.R, q=roadmap.q, edges=roadmap.edges, scale=roadmap.scale)
    tmp.replace(path)
    return roadmap
