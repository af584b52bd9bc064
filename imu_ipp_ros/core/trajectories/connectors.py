"""The planner's ``Connect``: a 6-DoF trajectory from a full kinematic state to a goal pose.

Both connectors (:class:`~imu_ipp_ros.core.trajectories.gp.GPConnector`, paper §GPs for Continuous
Trajectories, and :class:`~imu_ipp_ros.core.trajectories.minsnap.MinSnapConnector`, the baseline) share this
machinery and differ only in a linear map from boundary conditions to samples.

Segment parametrization (both connectors), over ``t ∈ [t0, t0 + T]`` with ``s = (t - t0) / T``:

* position: the displacement ``p(t) - p0`` per axis, constrained by ``p, v, a`` at both ends (the
  min-snap polynomial also by jerk = 0 at both ends: "higher derivatives constrained to zero");
  modelling the displacement instead of ``p`` makes the result independent of the world origin;
* orientation: the rotation vector relative to the start, ``R(t) = R0 Exp(φ(t))``, with
  ``φ(0) = 0``, ``φ'(0) = ω0``, ``φ(T) = Log(R0ᵀ R1)``, ``φ'(T) = J_r⁻¹(φ_T) ω_T``, and
  ``ω(t) = J_r(φ(t)) φ'(t)`` (body rate, as a gyro measures it).

In normalized time an order-``k`` boundary value is ``T^k`` times the physical one and an order-``o``
sample is ``T^o`` times the physical one. A connector supplies matrices ``W_o`` (n, n_obs) with
``sample_o = W_o @ boundary``; they depend on the segment only through ``T·rate`` (and, for a GP
with a fixed length scale, ``ℓ/T``), so they are computed once, cached, and every segment of a batch
is a matrix product (:meth:`BoundaryConnector.connect_many`).
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections import OrderedDict
from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import so3
from ..checks import Array, check_array
from ..config import check_fields, param_field
from ..errors import InputError, TrajectoryError
from .batch import TrajectoryBatch, ragged
from .connect_kernel import sample_segments
from .time_allocation import trapezoid_duration
from .trajectory import KinematicState, Trajectory

# A sample closer than this to the segment end [s] is merged with the end sample.
_END_MERGE_TOL = 1e-9
# Weight matrices of every connector in this process, by what they depend on (see
# BoundaryConnector._weights_identity): a study worker builds a connector per run, and one 390 s
# study run meets about 300 segment lengths. Least recently used first out.
_CACHE_SIZE = 1024
_WEIGHTS: OrderedDict[Hashable, BoundaryWeights] = OrderedDict()
_WEIGHTS_LOCK = threading.Lock()


@dataclass(frozen=True)
class ConnectorConfig:
    """Sampling and time allocation shared by every connector (``config/trajectory.yaml``);
    each field's description and range: its ``param_field``."""

    rate_hz: float = param_field(
        20.0, "Sample rate of the produced trajectories [Hz] (paper: 20 Hz)", low=1e-3, high=1e4
    )
    v_max: float = param_field(
        0.5, "Maximum linear speed for the time allocation [m/s]", low=1e-6, high=10.0
    )
    a_max: float = param_field(
        1.0, "Maximum linear acceleration for the time allocation [m/s^2]", low=1e-6, high=100.0
    )
    omega_max: float = param_field(
        1.0, "Maximum angular speed for the time allocation [rad/s]", low=1e-6, high=20.0
    )
    alpha_max: float = param_field(
        2.0,
        "Maximum angular acceleration for the time allocation [rad/s^2]",
        low=1e-6,
        high=200.0,
    )
    min_duration: float = param_field(0.5, "Shortest segment [s]", low=1e-6, high=3600.0)

    def __post_init__(self) -> None:
        check_fields(self, "connector")


@dataclass(frozen=True)
class BoundaryWeights:
    """Linear maps from normalized boundary conditions to normalized samples of one segment.

    Attributes:
        s: (n,) normalized sample times in [0, 1], first 0, last 1.
        position: (3, n, k_p) maps for displacement orders 0, 1, 2 (k_p boundary values).
        rotation: (2, n, k_r) maps for rotation-vector orders 0, 1.
        position_std: (3, n) normalized posterior standard deviations per order, or None.
    """

    s: Array
    position: Array
    rotation: Array
    position_std: Array | None = None


def _vectors(x: ArrayLike | None, shape: tuple[int, ...], name: str) -> Array:
    """``x`` checked to ``shape`` (:func:`check_array`), or zeros when ``None`` (at rest)."""
    return np.zeros(shape) if x is None else check_array(name, x, shape)


def _batch_size(goal_p: ArrayLike) -> int:
    shape = np.shape(goal_p)
    if len(shape) != 2 or shape[1] != 3:
        raise InputError(f"goal_p must have shape (B, 3), got {shape}")
    return int(shape[0])


def _boundary(orders: tuple[int, ...], values: dict[int, Array], T: Array) -> Array:
    """Normalized boundary values (B, len(orders), 3): order-k value times T^k (0 if not given)."""
    B = T.shape[0]
    out = np.zeros((B, len(orders), 3))
    for i, k in enumerate(orders):
        if k in values:
            out[:, i] = values[k] * T[:, None] ** k
    return out


class BoundaryConnector(ABC):
    """Shared ``connect`` / ``connect_many`` / ``duration_for`` (see the module docstring).

    Subclasses give the boundary orders they constrain (``position_orders``, ``rotation_orders``,
    the same at both ends) and :meth:`_compute_weights`.
    """

    position_orders: tuple[int, ...]
    rotation_orders: tuple[int, ...]

    def __init__(self, config: ConnectorConfig | None = None) -> None:
        self.config = ConnectorConfig() if config is None else config

    @property
    def rate_hz(self) -> float:
        """Sample rate of the produced trajectories [Hz]."""
        return self.config.rate_hz

    # -- time allocation ----------------------------------------------------------------------
    def durations_for(self, start: KinematicState, goal_p: ArrayLike, goal_R: ArrayLike) -> Array:
        """Batched :meth:`duration_for`: ``goal_p`` (B, 3), ``goal_R`` (B, 3, 3) -> (B,) [s]."""
        gp = _vectors(goal_p, (_batch_size(goal_p), 3), "goal_p")
        gR = np.asarray(goal_R, dtype=np.float64).reshape(-1, 3, 3)
        if gR.shape[0] != gp.shape[0]:
            raise InputError(f"goal_R must hold {gp.shape[0]} rotations, got {gR.shape[0]}")
        so3.check_rotation(gR, "goal_R")
        one = np.ones((gp.shape[0], 1))
        return self._allocate(
            one * start.p, one * start.v, one[..., None] * start.R, one * start.omega, gp, gR
        )

    def _allocate(self, p0: Array, v0: Array, R0: Array, w0: Array, gp: Array, gR: Array) -> Array:
        cfg = self.config
        # Distance to go plus the braking distance of the start velocity (rest-to-rest bound).
        dist = np.linalg.norm(gp - p0, axis=1) + np.sum(v0 * v0, axis=1) / (2 * cfg.a_max)
        angle = np.linalg.norm(so3.log(np.swapaxes(R0, -1, -2) @ gR), axis=1)
        angle = angle + np.sum(w0 * w0, axis=1) / (2 * cfg.alpha_max)
        T = np.maximum.reduce(
            [
                trapezoid_duration(dist, cfg.v_max, cfg.a_max),
                trapezoid_duration(angle, cfg.omega_max, cfg.alpha_max),
                np.full(dist.shape, cfg.min_duration),
            ]
        )
        # Round up to the sample grid: every sample then lies on the uniform rate_hz grid, and all
        # segments of equal length share one cached weight matrix.
        return np.ceil(T * cfg.rate_hz - 1e-9) / cfg.rate_hz

    def duration_for(self, start: KinematicState, goal_p: ArrayLike, goal_R: ArrayLike) -> float:
        """Segment duration [s] from the trapezoid allocation (``time_allocation``) on the distance
        and on the rotation angle (plus the start's braking distances), at least ``min_duration``,
        rounded up to a multiple of ``1 / rate_hz``."""
        p = _vectors(goal_p, (3,), "goal_p")[None]
        return float(self.durations_for(start, p, np.asarray(goal_R, dtype=np.float64)[None])[0])

    # -- connection ---------------------------------------------------------------------------
    def connect(
        self,
        start: KinematicState,
        goal_p: ArrayLike,
        goal_R: ArrayLike,
        duration: float | None = None,
        *,
        goal_v: ArrayLike | None = None,
        goal_a: ArrayLike | None = None,
        goal_omega: ArrayLike | None = None,
    ) -> Trajectory:
        """One segment from ``start`` to the pose (``goal_p`` [m], ``goal_R`` = ``R_WI``).

        Args:
            start: full kinematic state at the segment start (its ``t`` is the first sample time).
            goal_p: (3,) goal position in W [m].
            goal_R: (3, 3) goal orientation ``R_WI``.
            duration: segment duration [s]; from :meth:`duration_for` when None.
            goal_v: (3,) goal velocity in W [m/s], zero when None.
            goal_a: (3,) goal acceleration in W [m/s^2], zero when None.
            goal_omega: (3,) goal angular velocity in I [rad/s], zero when None.

        Returns:
            the trajectory sampled at ``rate_hz`` from ``start.t``; its first sample is ``start``
            and its last the goal state (both within the constraint tolerance, < 1e-9).

        Raises:
            TrajectoryError: for a duration that is not finite and > 0.
            InputError: for a goal of the wrong shape or with NaN; RotationError for a bad goal_R.
        """
        p = _vectors(goal_p, (3,), "goal_p")[None]
        R = np.asarray(goal_R, dtype=np.float64)
        if R.shape != (3, 3):
            raise InputError(f"goal_R must have shape (3, 3), got {R.shape}")
        durations = None if duration is None else np.array([duration], dtype=np.float64)
        extra = {
            "goal_v": _vectors(goal_v, (3,), "goal_v")[None],
            "goal_a": _vectors(goal_a, (3,), "goal_a")[None],
            "goal_omega": _vectors(goal_omega, (3,), "goal_omega")[None],
        }
        return self.connect_many(start, p, R[None], durations, **extra)[0]

    def connect_many(
        self,
        start: KinematicState,
        goal_p: ArrayLike,
        goal_R: ArrayLike,
        durations: ArrayLike | None = None,
        *,
        goal_v: ArrayLike | None = None,
        goal_a: ArrayLike | None = None,
        goal_omega: ArrayLike | None = None,
    ) -> TrajectoryBatch:
        """Batched :meth:`connect` from one start to B goals; ``goal_p`` (B, 3), ``goal_R``
        (B, 3, 3), ``durations`` (B,) [s] or None, optional ``goal_v``/``goal_a``/``goal_omega``
        (B, 3) (zero when None).

        Segments with the same ``duration · rate_hz`` share one cached weight matrix; each group
        is a few batched matrix products (no loop over samples).
        """
        B = _batch_size(goal_p)
        one = np.ones((B, 1))
        starts = (
            one * start.p,
            one * start.v,
            one * start.a,
            one[..., None] * start.R,
            one * start.omega,
            np.full(B, start.t),
        )
        return self._connect(starts, goal_p, goal_R, durations, goal_v, goal_a, goal_omega)

    def connect_pairs(
        self,
        starts: Sequence[KinematicState],
        goal_p: ArrayLike,
        goal_R: ArrayLike,
        durations: ArrayLike | None = None,
        *,
        goal_v: ArrayLike | None = None,
        goal_a: ArrayLike | None = None,
        goal_omega: ArrayLike | None = None,
    ) -> TrajectoryBatch:
        """Batched :meth:`connect` of B different starts to B goals (segment i: ``starts[i]`` to
        goal i); arguments as in :meth:`connect_many`.

        ``connect`` is time-invariant: changing only ``start.t`` shifts the trajectory in time and
        changes nothing else (the weights depend on the duration alone).
        """
        B = _batch_size(goal_p)
        if len(starts) != B:
            raise InputError(f"starts must hold {B} states like goal_p, got {len(starts)}")
        arrays = (
            np.array([s.p for s in starts]).reshape(B, 3),
            np.array([s.v for s in starts]).reshape(B, 3),
            np.array([s.a for s in starts]).reshape(B, 3),
            np.array([s.R for s in starts]).reshape(B, 3, 3),
            np.array([s.omega for s in starts]).reshape(B, 3),
            np.array([s.t for s in starts], dtype=np.float64).reshape(B),
        )
        return self._connect(arrays, goal_p, goal_R, durations, goal_v, goal_a, goal_omega)

    def _connect(
        self,
        starts: tuple[Array, Array, Array, Array, Array, Array],
        goal_p: ArrayLike,
        goal_R: ArrayLike,
        durations: ArrayLike | None,
        goal_v: ArrayLike | None,
        goal_a: ArrayLike | None,
        goal_omega: ArrayLike | None,
    ) -> TrajectoryBatch:
        """The batched connection from stacked start arrays ``(p0, v0, a0, R0, ω0, t0)``."""
        p0, v0, a0, R0, w0, t0 = starts
        B = p0.shape[0]
        gp = _vectors(goal_p, (B, 3), "goal_p")
        gR = np.asarray(goal_R, dtype=np.float64)
        if gR.shape != (B, 3, 3):
            raise InputError(f"goal_R must have shape {(B, 3, 3)}, got {gR.shape}")
        so3.check_rotation(gR, "goal_R")
        gv = _vectors(goal_v, (B, 3), "goal_v")
        ga = _vectors(goal_a, (B, 3), "goal_a")
        gw = _vectors(goal_omega, (B, 3), "goal_omega")
        if durations is None:
            T = self._allocate(p0, v0, R0, w0, gp, gR)
        else:
            T = np.asarray(durations, dtype=np.float64).reshape(-1)
            if T.shape != (B,):
                raise InputError(f"durations must have shape {(B,)}, got {T.shape}")
            bad = ~(np.isfinite(T) & (T > 0))
            if np.any(bad):
                k = int(np.argmax(bad))
                raise TrajectoryError(
                    f"segment duration must be finite and > 0, got durations[{k}] = {T[k]}"
                )
        phi_T = so3.log(np.swapaxes(R0, -1, -2) @ gR)
        dphi_T = np.einsum("bij,bj->bi", so3.right_jacobian_inv(phi_T), gw)
        # Normalized boundary values of every segment (start block, then goal block).
        pos = np.concatenate(
            [
                _boundary(self.position_orders, {1: v0, 2: a0}, T),
                _boundary(self.position_orders, {0: gp - p0, 1: gv, 2: ga}, T),
            ],
            axis=1,
        )
        rot = np.concatenate(
            [
                _boundary(self.rotation_orders, {1: w0}, T),
                _boundary(self.rotation_orders, {0: phi_T, 1: dphi_T}, T),
            ],
            axis=1,
        )
        # Segments of equal length share one cached weight matrix; the compiled kernel evaluates
        # every sample of every segment, in the callers' order, from the lengths' weights laid end
        # to end.
        if B == 0:
            none = np.zeros((0, 3))
            return ragged(
                np.zeros(0, dtype=np.int64),
                np.zeros(0),
                none,
                none,
                none,
                np.zeros((0, 3, 3)),
                none,
            )
        _, example, length_index = np.unique(
            np.round(T * self.rate_hz, 9), return_index=True, return_inverse=True
        )
        weights = [self._weights(float(T[k])) for k in example]
        rows = np.array([W.s.size for W in weights])
        first = np.concatenate([[0], np.cumsum(rows)[:-1]])[length_index]
        lengths = rows[length_index]
        offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        n = int(lengths.sum())
        stds = [W.position_std for W in weights if W.position_std is not None]
        with_std = len(stds) == len(weights)
        std_weights = np.concatenate(stds, axis=1) if with_std else np.zeros((3, 0))
        # The kernel's outputs, handed to ragged as they are.
        t, p, v, a, R, omega = (
            np.empty(shape) for shape in (n, (n, 3), (n, 3), (n, 3), (n, 3, 3), (n, 3))
        )
        out_std = np.empty((3, n if with_std else 0, 3))
        sample_segments(
            np.concatenate([W.position for W in weights], axis=1),
            np.concatenate([W.rotation for W in weights], axis=1),
            std_weights,
            np.concatenate([W.s for W in weights]),
            first,
            offsets,
            lengths,
            pos,
            rot,
            np.ascontiguousarray(T),  # a caller's durations may be a strided view
            t0,
            p0,
            R0,
            so3._SMALL_ANGLE,
            t,
            p,
            v,
            a,
            R,
            omega,
            out_std,
        )
        return ragged(lengths, t, p, v, a, R, omega, *(out_std if with_std else ()))

    # -- weights --------------------------------------------------------------------------------
    def _weights(self, duration: float) -> BoundaryWeights:
        key = (self._weights_identity(), self._weights_key(duration))
        with _WEIGHTS_LOCK:
            hit = _WEIGHTS.get(key)
            if hit is not None:
                _WEIGHTS.move_to_end(key)
                return hit
        hit = self._compute_weights(sample_times(duration, self.rate_hz) / duration, duration)
        with _WEIGHTS_LOCK:
            _WEIGHTS[key] = hit
            if len(_WEIGHTS) > _CACHE_SIZE:
                _WEIGHTS.popitem(last=False)
        return hit

    def _weights_identity(self) -> Hashable:
        """Everything besides the duration the weight matrices depend on: the connector's kind and
        parameters (a subclass with parameters of its own adds them)."""
        return (type(self), self.config)

    def _weights_key(self, duration: float) -> Hashable:
        """What the weight matrices depend on of the duration; by default the segment length in
        samples."""
        return round(duration * self.rate_hz, 9)

    @abstractmethod
    def _compute_weights(self, s: Array, duration: float) -> BoundaryWeights:
        """Weight matrices for normalized sample times ``s`` (n,) of a segment of ``duration``."""


def sample_times(duration: float, rate_hz: float) -> Array:
    """Sample times ``k / rate_hz`` in ``[0, duration]`` plus the end ``duration`` itself [s]."""
    n = int(np.floor(duration * rate_hz + _END_MERGE_TOL))
    t = np.arange(n + 1) / rate_hz
    if duration - t[-1] > _END_MERGE_TOL:
        return np.append(t, duration)
    t[-1] = duration
    return t if t.size > 1 else np.array([0.0, duration])
