"""Covariance forecast along planned trajectories (paper §Covariance Propagation, eqs. 15-16),
batched over many trajectories in one call: the planner's hot path.

For every trajectory the forecast runs the ESKF's covariance recursion without a mean update: the
simulated IMU is the noise-free reading of the planned motion (``f = R_WIᵀ (a - g)``, ``ω``): the
filter subtracts its own bias estimate from what it reads, so only this bias-corrected reading
enters ``F``; and the simulated exteroceptive measurements equal their predictions (zero
innovation, so the error injection and the reset are the identity). The linearisation points are
the filter's own nominal states: the trajectory's first state dead-reckoned with
:func:`imu.strapdown_step`. Hence the forecast equals the full :class:`eskf.ESKF` covariance on the
same trajectory and measurement schedule (tested to 1e-9 relative).

The recursion runs in one compiled call per batch (:mod:`.forecast_kernel`, launched by :mod:`.forecast_threads`: nominal states, the
structured ``F``, the whitened measurement rows and both updates fused per step, parallel over the
trajectories); this module checks the inputs, lays the trajectories out for it and returns a
:class:`ForecastResult`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import so3
from ..checks import Array, check_covariance
from ..errors import ConfigError, CovarianceError, EstimationError, InputError
from ..trajectories.batch import TrajectoryBatch
from ..trajectories.trajectory import GRAVITY_W, Trajectory
from .forecast_kernel import STATUS_BAD_PRIOR, STATUS_OK
from .forecast_threads import launch, resolve_threads
from .imu import ImuNoise
from .sensors import PinholeCamera, RangeSensor, Sensor
from .state import BIAS, POSITION, STATE_DIM
from .transition import noise_covariance

IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class ForecastResult:
    """Forecast covariances of a batch of trajectories.

    Attributes:
        P: error-state covariance at each trajectory's last sample, (B, 21, 21).
        variances: diagonal of the covariance at every sample, (B, N, 21), N = the longest
            trajectory's sample count; padded with the last value past a trajectory's end.
        lengths: samples per trajectory, (B,).
        steps: filter steps actually computed (sum of ``lengths - 1``).
    """

    P: Array
    variances: Array
    lengths: IntArray
    steps: int

    @property
    def bias_trace(self) -> Array:
        """``tr(P_b)`` over both biases at every sample, (B, N) [(m/s^2)^2 + (rad/s)^2]."""
        return self.variances[:, :, BIAS].sum(axis=-1)

    @property
    def position_trace(self) -> Array:
        """``tr(P_r)`` at every sample, (B, N) [m^2]."""
        return self.variances[:, :, POSITION].sum(axis=-1)


class Forecaster:
    """Batched covariance forecast (see the module docstring).

    Args:
        noise: IMU noise parameters (as used by the filter).
        sensors: exteroceptive sensors whose predicted measurements update the covariance:
            :class:`~.sensors.RangeSensor` and :class:`~.sensors.PinholeCamera` (their measurement
            rows are compiled into the kernel), any number of each.
        threads: threads the forecast runs on: 0 = every core, ``n > 0`` = ``n`` (at most the
            cores), ``n < 0`` = every core but ``|n|`` (at least one). The result does not depend
            on it.

    Raises:
        ConfigError: for a sensor of another type or a non-integer ``threads``.
    """

    def __init__(
        self, noise: ImuNoise, sensors: Sequence[Sensor] = (), *, threads: int = 0
    ) -> None:
        self.noise = noise
        self.sensors = tuple(sensors)
        self.threads = resolve_threads(threads)
        cols = sorted({c for s in self.sensors for c in s.state_columns})
        self._cols = np.array(cols, dtype=np.int64)
        local = {c: k for k, c in enumerate(cols)}
        ranges = [s for s in self.sensors if isinstance(s, RangeSensor)]
        cameras = [s for s in self.sensors if isinstance(s, PinholeCamera)]
        other = [s for s in self.sensors if not isinstance(s, RangeSensor | PinholeCamera)]
        if other:
            raise ConfigError(
                f"Forecaster sensors must be RangeSensor or PinholeCamera (their rows are "
                f"compiled), got {type(other[0]).__name__}"
            )
        beacons = [
            np.column_stack(
                [s.landmarks, np.full((len(s.landmarks), 2), [1 / s.noise_std, s.max_range])]
            )
            for s in ranges
        ]
        features = [
            np.column_stack(
                [
                    s.landmarks,
                    np.tile(
                        [
                            s.fx,
                            s.fy,
                            s.cx,
                            s.cy,
                            s.width,
                            s.height,
                            1 / s.noise_std,
                            s.min_depth,
                            s.max_depth,
                        ],
                        (len(s.landmarks), 1),
                    ),
                ]
            )
            for s in cameras
        ]
        self._sensors = (
            _stack(beacons, 5),
            np.array([local.get(c, 0) for c in RangeSensor.state_columns], dtype=np.int64),
            _stack(features, 12),
            np.array([local.get(c, 0) for c in PinholeCamera.state_columns], dtype=np.int64),
        )
        self._noise = np.ascontiguousarray(noise_covariance(noise, 1.0))

    def forecast(
        self,
        P0: ArrayLike,
        trajectories: Sequence[Trajectory],
        *,
        update_every: int = 1,
        extrinsics: tuple[ArrayLike, ArrayLike] | None = None,
    ) -> ForecastResult:
        """Propagate ``P0`` along every trajectory, one filter step per sample interval.

        Args:
            P0: initial covariance, (21, 21) shared or (B, 21, 21) one per trajectory.
            trajectories: B planned trajectories (lengths may differ).
            update_every: apply the sensor updates after every ``update_every``-th step.
            extrinsics: ``(c (3,), R_IS (3, 3))`` of the sensors (zero and identity if omitted).

        Raises:
            InputError: for an empty batch or a ``P0`` batch of the wrong size.
            CovarianceError: for a ``P0`` that is not symmetric positive definite.
            EstimationError: when an update meets a covariance that is not positive definite.
        """
        B = len(trajectories)
        if B == 0:
            raise InputError("forecast() needs at least one trajectory, got 0")
        if update_every < 1:
            raise ConfigError(f"update_every must be >= 1, got {update_every!r}")
        c, R_IS = (np.zeros(3), np.eye(3)) if extrinsics is None else extrinsics
        c = np.ascontiguousarray(c, dtype=np.float64)
        R_IS = np.ascontiguousarray(R_IS, dtype=np.float64)
        if c.shape != (3,) or R_IS.shape != (3, 3):
            raise InputError(
                f"extrinsics must be (c (3,), R_IS (3, 3)), got shapes {c.shape} and {R_IS.shape}"
            )
        P_init = np.asarray(P0, dtype=np.float64)
        if P_init.shape not in ((STATE_DIM, STATE_DIM), (B, STATE_DIM, STATE_DIM)):
            raise InputError(f"P0 must have shape (21, 21) or ({B}, 21, 21), got {np.shape(P0)}")
        P_start = P_init[None] if P_init.ndim == 2 else P_init  # checked by the kernel
        lengths, offsets, t, R, a, omega, p0, v0 = _end_to_end(trajectories)
        f = np.ascontiguousarray(np.einsum("nji,nj->ni", R, a - GRAVITY_W))  # specific force
        n_max = int(lengths.max())
        P_out = np.empty((B, STATE_DIM, STATE_DIM))
        variances = np.empty((B, n_max, STATE_DIM))
        status = np.zeros(B, dtype=np.int64)
        steps = int((lengths - 1).sum())
        launch(
            self.threads,
            steps,
            P_start,
            t,
            R,
            f,
            omega,
            p0,
            v0,
            offsets,
            lengths,
            np.argsort(-lengths, kind="stable").astype(np.int64),
            np.ascontiguousarray(GRAVITY_W, dtype=np.float64),
            float(so3._SMALL_ANGLE),  # the kernel's Exp / J_r series switch where so3's does
            self._noise,
            int(update_every),
            c,
            R_IS,
            *self._sensors,
            self._cols,
            P_out,
            variances,
            status,
        )
        if np.any(status == STATUS_BAD_PRIOR):
            _raise_bad_prior(P_start, status)
        bad = np.flatnonzero(status != STATUS_OK)
        if bad.size:
            raise EstimationError(
                f"forecast innovation covariance is not positive definite (trajectory {bad[0]})"
            )
        return ForecastResult(P_out, variances, lengths, steps)


def _end_to_end(
    trajectories: Sequence[Trajectory],
) -> tuple[IntArray, IntArray, Array, Array, Array, Array, Array, Array]:
    """``lengths, offsets, t, R, a, omega`` of the samples of all trajectories laid end to end, and
    each trajectory's first ``p``, ``v``: a :class:`~imu_ipp_ros.core.trajectories.batch.TrajectoryBatch`'s own
    arrays (a connector's output, most of the planner's calls), else concatenated."""
    if isinstance(trajectories, TrajectoryBatch):
        s, offsets = trajectories.samples, trajectories.offsets
        return (
            trajectories.lengths,
            offsets,
            s["t"],
            s["R"],
            s["a"],
            s["omega"],
            s["p"][offsets],
            s["v"][offsets],
        )
    lengths = np.array([len(tr) for tr in trajectories], dtype=np.int64)
    return (
        lengths,
        np.concatenate([[0], np.cumsum(lengths[:-1])]).astype(np.int64),
        np.concatenate([tr.t for tr in trajectories]),
        np.concatenate([tr.R for tr in trajectories]),
        np.concatenate([tr.a for tr in trajectories]),
        np.concatenate([tr.omega for tr in trajectories]),
        np.stack([tr.p[0] for tr in trajectories]),
        np.stack([tr.v[0] for tr in trajectories]),
    )


def _stack(blocks: list[Array], width: int) -> Array:
    """Rows of ``blocks`` stacked, (n, width) float64 (n = 0 without blocks)."""
    if not blocks:
        return np.zeros((0, width))
    return np.ascontiguousarray(np.concatenate(blocks), dtype=np.float64)


def _raise_bad_prior(P0: Array, status: IntArray) -> None:
    """Name the first ``P0`` (batch order) the kernel refused, with
    :func:`~imu_ipp_ros.core.checks.check_covariance`'s message.

    Raises:
        CovarianceError, NonFiniteError: always.
    """
    first = int(np.flatnonzero(status == STATUS_BAD_PRIOR)[0]) if P0.shape[0] > 1 else 0
    check_covariance(f"P0[{first}]", P0[first], STATE_DIM)
    # The kernel's Cholesky failed where LAPACK's did not: rounding at the edge of definiteness.
    raise CovarianceError(
        f"P0[{first}] is not numerically positive definite (its Cholesky factorization failed)"
    )
