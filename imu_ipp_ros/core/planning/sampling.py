"""6-D pose sampling for the planners: positions in a box, orientations in a cone, roadmap bias.

A *pose sampler* is a callable ``(rng, n) -> (p (n, 3), R (n, 3, 3))``; ``R`` is
``R_WI``. :class:`PoseBounds` describes the sampled region: an axis-aligned box for the position and a
geodesic ball ``angle(R_refᵀ R) ≤ max_angle`` for the orientation, sampled uniformly with respect to
the Haar measure restricted to the ball (``max_angle = π`` is uniform on SO(3)).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .. import so3
from ..checks import Array
from ..errors import ConfigError, PlanningError

PoseSampler = Callable[[np.random.Generator, int], tuple[Array, Array]]


def _vec3(x: ArrayLike, name: str) -> Array:
    arr = np.array(x, dtype=np.float64).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise PlanningError(f"{name} must be 3 finite numbers, got {np.asarray(x).tolist()}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class PoseBounds:
    """The sampled region of IMU poses in W.

    Attributes:
        lower: lower corner of the position box, (3,) [m].
        upper: upper corner of the position box, (3,) [m]; every component > ``lower``.
        R_ref: the reference orientation ``R_WI``, (3, 3).
        max_angle: largest rotation angle away from ``R_ref``, in (0, π] [rad].
    """

    lower: Array
    upper: Array
    R_ref: Array = field(default_factory=lambda: np.eye(3))
    max_angle: float = float(np.pi)

    def __post_init__(self) -> None:
        lower = _vec3(self.lower, "bounds.lower")
        upper = _vec3(self.upper, "bounds.upper")
        if np.any(upper <= lower):
            axis = int(np.argmax(upper <= lower))
            raise PlanningError(
                f"bounds are empty or inverted on axis {'xyz'[axis]}: lower {lower[axis]:.6g} m "
                f"must be < upper {upper[axis]:.6g} m"
            )
        R_ref = np.array(self.R_ref, dtype=np.float64)
        so3.check_rotation(R_ref, "bounds.R_ref")
        R_ref.setflags(write=False)
        if not (np.isfinite(self.max_angle) and 0 < self.max_angle <= np.pi + 1e-12):
            raise ConfigError(f"bounds.max_angle must be in (0, π] rad, got {self.max_angle}")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "R_ref", R_ref)
        object.__setattr__(self, "max_angle", float(min(self.max_angle, np.pi)))

    def contains(self, p: ArrayLike, R: ArrayLike | None = None, tol: float = 1e-9) -> NDArray:
        """Whether positions (n, 3) (and orientations (n, 3, 3)) lie inside the bounds, (n,)."""
        P = np.atleast_2d(np.asarray(p, dtype=np.float64))
        inside = np.all((self.lower - tol <= P) & (self.upper + tol >= P), axis=1)
        if R is not None:
            inside &= rotation_angle(self.R_ref, R) <= self.max_angle + tol
        return inside

    def sample(self, rng: np.random.Generator, n: int) -> tuple[Array, Array]:
        """``n`` poses: uniform in the box, Haar-uniform in the orientation ball (a pose sampler)."""
        p = rng.uniform(self.lower, self.upper, size=(n, 3))
        return p, self.R_ref @ so3.random_rotations(rng, n, self.max_angle)


def rotation_angle(R_a: ArrayLike, R_b: ArrayLike) -> Array:
    """Geodesic angle ``|log(R_aᵀ R_b)|`` [rad], broadcast over leading dims, via the trace."""
    Ra = np.asarray(R_a, dtype=np.float64)
    Rb = np.asarray(R_b, dtype=np.float64)
    cos = 0.5 * (np.einsum("...ij,...ij->...", Ra, Rb) - 1.0)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def mixture_sampler(
    uniform: PoseSampler, roadmap: PoseSampler | None, roadmap_probability: float
) -> PoseSampler:
    """A pose sampler that draws from ``roadmap`` with ``roadmap_probability``, else ``uniform``.

    Raises:
        ConfigError: when the probability is outside [0, 1], or > 0 without a roadmap.
    """
    if not (0.0 <= roadmap_probability <= 1.0):
        raise ConfigError(f"roadmap_probability must be in [0, 1], got {roadmap_probability}")
    if roadmap is None:
        if roadmap_probability > 0:
            raise ConfigError(
                f"roadmap_probability is {roadmap_probability} but no roadmap sampler was given"
            )
        return uniform

    def sample(rng: np.random.Generator, n: int) -> tuple[Array, Array]:
        from_map = rng.uniform(size=n) < roadmap_probability
        p, R = uniform(rng, n)
        m = int(from_map.sum())
        if m:
            p = p.copy()
            R = R.copy()
            p[from_map], R[from_map] = roadmap(rng, m)
        return p, R

    return sample


def pose_distance(
    p: Array, R: Array, p_all: Array, R_all: Array, orientation_weight: float
) -> Array:
    """Weighted 6-D distance ``sqrt(|Δp|² + (w·angle)²)`` from one pose, or each of m poses, to
    every one of n poses: (n,) or (m, n) [m].

    Args:
        p: query position (3,) or positions (m, 3) [m]; R: orientation(s) (3, 3) or (m, 3, 3).
        p_all: positions (n, 3) [m]; R_all: orientations (n, 3, 3).
        orientation_weight: ``w`` [m/rad], how many metres one radian counts for.
    """
    single = np.ndim(p) == 1
    P = np.ascontiguousarray(np.reshape(p, (-1, 3)), dtype=np.float64)
    R_q = np.ascontiguousarray(np.reshape(R, (-1, 3, 3)), dtype=np.float64)
    d_p = np.empty((P.shape[0], len(p_all)))
    trace = np.empty_like(d_p) if orientation_weight else np.empty((0, 0))
    _pair_terms(
        P,
        R_q,
        np.ascontiguousarray(p_all, dtype=np.float64),
        np.ascontiguousarray(R_all, dtype=np.float64),
        d_p,
        trace,
    )
    out = _weighted(d_p, trace if orientation_weight else None, orientation_weight)
    return out[0] if single else out


@njit(cache=True, nogil=True)
def _pair_terms(P: Array, R: Array, p_all: Array, R_all: Array, d_p: Array, trace: Array) -> None:
    """``d_p[q, i] = |p_i - P_q|²`` and (unless ``trace`` is empty) ``trace[q, i] = tr(R_qᵀ R_i)``
    = Σ R_q ⊙ R_i, in one pass without temporaries. Compiled rather than a BLAS product: above
    m·n·k ≈ 262 000 (32 queries of a 1000-node tree) OpenBLAS splits the product over threads
    whose spinning takes the core the planner leaves to the ROS executor."""
    with_trace = trace.shape[0] > 0
    A = R_all.reshape(-1, 9)
    for q in range(P.shape[0]):
        x, y, z = P[q, 0], P[q, 1], P[q, 2]
        r = R[q].reshape(9)
        for i in range(p_all.shape[0]):
            d0 = p_all[i, 0] - x
            d1 = p_all[i, 1] - y
            d2 = p_all[i, 2] - z
            d_p[q, i] = d0 * d0 + d1 * d1 + d2 * d2
        if with_trace:
            for i in range(A.shape[0]):
                trace[q, i] = (
                    r[0] * A[i, 0]
                    + r[1] * A[i, 1]
                    + r[2] * A[i, 2]
                    + r[3] * A[i, 3]
                    + r[4] * A[i, 4]
                    + r[5] * A[i, 5]
                    + r[6] * A[i, 6]
                    + r[7] * A[i, 7]
                    + r[8] * A[i, 8]
                )


def _weighted(d_p: Array, trace: Array | None, orientation_weight: float) -> Array:
    """``sqrt(|Δp|² + (w·angle)²)`` from squared position distances ``d_p`` and the traces
    ``tr(R_aᵀ R_b)`` of the relative rotations (``None`` when ``w`` is 0)."""
    if trace is None:
        return np.sqrt(d_p)
    angle = np.arccos(np.clip(0.5 * (trace - 1.0), -1.0, 1.0))
    return np.sqrt(d_p + (orientation_weight * angle) ** 2)


def steer(
    p_from: Array,
    R_from: Array,
    p_to: Array,
    R_to: Array,
    max_step: float,
    orientation_weight: float,
) -> tuple[Array, Array]:
    """Move from one pose toward another by at most ``max_step`` in the weighted 6-D metric.

    Position is interpolated linearly and orientation along the geodesic with the same fraction
    ``s = max_step / d``, so the result stays inside any position box that holds both poses.
    Batched: ``p_to`` (n, 3) and ``R_to`` (n, 3, 3) give (n, 3) and (n, 3, 3), from one pose
    ``p_from`` (3,), ``R_from`` (3, 3) or from one per target, (n, 3) and (n, 3, 3); a single
    target (3,), (3, 3) gives a single pose.
    """
    single = np.ndim(p_to) == 1
    P_to = np.atleast_2d(np.asarray(p_to, dtype=np.float64))
    Rt = np.asarray(R_to, dtype=np.float64).reshape(-1, 3, 3)
    P_from = np.broadcast_to(p_from, P_to.shape)
    R_fr = np.broadcast_to(R_from, Rt.shape)
    trace = np.einsum("nij,nij->n", R_fr, Rt) if orientation_weight else None
    d = _weighted(np.sum((P_to - P_from) ** 2, axis=1), trace, orientation_weight)
    s = np.minimum(1.0, max_step / np.maximum(d, 1e-300))
    far = s < 1.0
    p_out, R_out = P_to.copy(), Rt.copy()
    if far.any():
        phi = so3.log(np.swapaxes(R_fr[far], 1, 2) @ Rt[far])
        p_out[far] = P_from[far] + s[far, None] * (P_to[far] - P_from[far])
        R_out[far] = so3.normalize_rotation(R_fr[far] @ so3.exp(s[far, None] * phi))
    return (p_out[0], R_out[0]) if single else (p_out, R_out)
