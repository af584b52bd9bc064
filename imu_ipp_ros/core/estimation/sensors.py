"""Exteroceptive sensor models with Jacobians w.r.t. the 21-dim error state.

Both sensors sit at the extrinsics ``(c, R_IS)``: the sensor origin is ``r + R c`` in W and its axes
are ``R_WS = R R_IS`` (``R = R_WI``). Jacobians are taken w.r.t. the error state
``δr, δv, δθ, δb_f, δb_w, δc, δz`` (:mod:`.state`) with right perturbations
``R = R̂ Exp(δθ)``, ``R_IS = R̂_IS Exp(δz)`` and additive ``r = r̂ + δr``, ``c = ĉ + δc``.

* :class:`RangeSensor`: distance ``‖l - r - R c‖`` to landmarks with ids (the paper's simulation,
  0.02 m noise) up to a maximum range. Its rows touch only ``δr, δθ, δc``.
* :class:`PinholeCamera`: pixel ``(fx x/z + cx, fy y/z + cy)`` of landmarks in the sensor frame
  ``q = R_ISᵀ (Rᵀ (l - r) - c)`` (the D455 case with visual features), visible when in front of the
  camera and inside the image. Its rows touch ``δr, δθ, δc, δz``.

Every sensor offers ``model`` (prediction, Jacobian, visibility for all landmarks over a batch of
poses), ``linearize`` (the forecast's batched form, eq. 16's ``H``), ``measure`` (simulated noisy
measurements) and ``select`` (rows of a :class:`Measurement`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import so3
from ..checks import Array
from ..errors import NonFiniteError, SensorError
from .state import ATTITUDE, EXTRINSIC_POSITION, EXTRINSIC_ROTATION, POSITION, STATE_DIM, indices

IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class Measurement:
    """Measurements of some landmarks at one instant.

    Attributes:
        ids: landmark ids, (M,).
        z: measured values, (M, d) (ranges [m] with d = 1, pixels [px] with d = 2).
    """

    ids: IntArray
    z: Array

    def __post_init__(self) -> None:
        ids = np.array(self.ids, dtype=np.int64).reshape(-1)
        z = np.array(self.z, dtype=np.float64)
        if z.ndim == 1:
            z = z[:, None]
        if z.shape[0] != ids.size:
            raise SensorError(f"measurement has {ids.size} ids but {z.shape[0]} values")
        if not np.all(np.isfinite(z)):
            bad = int(np.flatnonzero(~np.isfinite(z).all(axis=1))[0])
            raise NonFiniteError(
                f"measurement value for landmark id {ids[bad]} is {z[bad].tolist()} "
                "(expected finite)"
            )
        ids.setflags(write=False)
        z.setflags(write=False)
        object.__setattr__(self, "ids", ids)
        object.__setattr__(self, "z", z)


class Sensor(Protocol):
    """What the filter and the forecast need from an exteroceptive sensor (``visible`` is a
    boolean mask; typed loosely so that float 0/1 masks of other sensors fit too)."""

    @property
    def dim(self) -> int: ...

    @property
    def state_columns(self) -> tuple[int, ...]: ...

    @property
    def ids(self) -> IntArray: ...

    def model(
        self, r: Array, R: Array, c: Array, R_IS: Array
    ) -> tuple[Array, Array, NDArray[Any]]: ...

    def linearize(
        self, r: Array, R: Array, c: Array, R_IS: Array
    ) -> tuple[Array, Array, NDArray[Any]]: ...

    def measure(
        self, r: Array, R: Array, c: Array, R_IS: Array, rng: np.random.Generator
    ) -> Measurement: ...

    def select(self, ids: IntArray) -> IntArray: ...

    @property
    def noise_var(self) -> Array: ...


@dataclass(frozen=True)
class LandmarkSensor:
    """Base of the landmark sensors: validated read-only landmarks and ids, id lookup, and the
    full/compact Jacobian forms built from a subclass's ``_compact`` model."""

    landmarks: Array
    ids: IntArray = field(default=None)  # type: ignore[arg-type]
    # argsort(ids) and ids sorted, for select: set by _init_landmarks.
    _id_order: tuple[IntArray, IntArray] = field(init=False, repr=False, compare=False)

    dim: ClassVar[int]  # measurement rows per landmark
    state_columns: ClassVar[tuple[int, ...]]  # error-state columns the Jacobian rows can touch

    @property
    def noise_var(self) -> Array:
        """Measurement noise variance per row, (L · dim,)."""
        raise NotImplementedError

    def _compact(
        self, r: Array, R: Array, c: Array, R_IS: Array
    ) -> tuple[Array, Array, NDArray[np.bool_]]:
        """``z (B, L, dim)``, ``Hc (B, L, dim, len(state_columns))``, ``visible (B, L)``."""
        raise NotImplementedError

    def model(
        self, r: ArrayLike, R: ArrayLike, c: ArrayLike, R_IS: ArrayLike
    ) -> tuple[Array, Array, NDArray[np.bool_]]:
        """Predictions, Jacobians and visibility of every landmark over a batch of poses.

        Args:
            r: positions in W, (B, 3) [m].
            R: orientations ``R_WI``, (B, 3, 3).
            c: sensor position in I, (3,) [m].
            R_IS: sensor rotation (sensor axes in I), (3, 3).

        Returns:
            ``z (B, L, dim)``, ``H (B, L, dim, 21)``, ``visible (B, L)`` (bool).
        """
        z, Hc, visible = self._compact(*_pose_args(r, R, c, R_IS))
        H = np.zeros((*Hc.shape[:-1], STATE_DIM))
        H[..., list(self.state_columns)] = Hc
        return z, H, visible

    def linearize(
        self, r: ArrayLike, R: ArrayLike, c: ArrayLike, R_IS: ArrayLike
    ) -> tuple[Array, Array, NDArray[np.bool_]]:
        """Batched ``H (B, M, 21)``, ``noise_var (M,)``, ``visible (B, M)``, ``M = L · dim`` rows."""
        _, H, visible = self.model(r, R, c, R_IS)
        B, L = visible.shape
        return H.reshape(B, L * self.dim, STATE_DIM), self.noise_var, _rows(visible, self.dim)

    def measure(
        self, r: ArrayLike, R: ArrayLike, c: ArrayLike, R_IS: ArrayLike, rng: np.random.Generator
    ) -> Measurement:
        """Noisy measurements of the landmarks visible from one pose ``r (3,)``, ``R (3, 3)``
        (in range, or in view): the predictions plus white noise of variance ``noise_var``."""
        z, _, visible = self.model(np.asarray(r)[None], np.asarray(R)[None], c, R_IS)
        idx = np.flatnonzero(visible[0])
        std = np.sqrt(self.noise_var.reshape(-1, self.dim)[idx])  # sqrt(σ²) == σ exactly
        noisy = z[0, idx] + rng.standard_normal((idx.size, self.dim)) * std
        return Measurement(self.ids[idx], noisy)

    def _init_landmarks(self) -> None:
        lm = np.array(self.landmarks, dtype=np.float64)
        if lm.size == 0:
            raise SensorError("landmarks is empty: a sensor needs at least one landmark")
        if lm.ndim != 2 or lm.shape[1] != 3:
            raise SensorError(f"landmarks must have shape (L, 3), got {lm.shape}")
        if not np.all(np.isfinite(lm)):
            bad = int(np.flatnonzero(~np.isfinite(lm).all(axis=1))[0])
            raise SensorError(f"landmark {bad} is {lm[bad].tolist()} (expected finite)")
        ids = (
            np.arange(lm.shape[0], dtype=np.int64)
            if self.ids is None
            else np.array(self.ids, dtype=np.int64).reshape(-1)
        )
        if ids.size != lm.shape[0]:
            raise SensorError(f"ids has {ids.size} entries for {lm.shape[0]} landmarks")
        if np.unique(ids).size != ids.size:
            raise SensorError(f"landmark ids must be unique, got {ids.tolist()}")
        lm.setflags(write=False)
        ids.setflags(write=False)
        object.__setattr__(self, "landmarks", lm)
        object.__setattr__(self, "ids", ids)
        order = np.argsort(ids)  # once: an update per range message selects its landmarks
        object.__setattr__(self, "_id_order", (order, ids[order]))

    def select(self, ids: IntArray) -> IntArray:
        """Indices into the landmark list of ``ids``.

        Raises:
            SensorError: for an id the sensor does not know.
        """
        order, sorted_ids = self._id_order
        ids = np.asarray(ids, dtype=np.int64)
        pos = np.clip(np.searchsorted(sorted_ids, ids), 0, sorted_ids.size - 1)
        unknown = sorted_ids[pos] != ids
        if np.any(unknown):
            raise SensorError(
                f"unknown landmark id {int(ids[unknown][0])} (known ids: {self.ids.tolist()})"
            )
        return np.asarray(order[pos], dtype=np.int64)


def _rows(visible: NDArray[np.bool_], dim: int) -> NDArray[np.bool_]:
    return visible if dim == 1 else np.repeat(visible, dim, axis=1)


def _pose_args(r: ArrayLike, R: ArrayLike, c: ArrayLike, R_IS: ArrayLike) -> tuple[Array, ...]:
    r = np.asarray(r, dtype=np.float64)
    R = np.asarray(R, dtype=np.float64)
    if r.shape[-1:] != (3,) or R.shape[-2:] != (3, 3) or r.shape[:-1] != R.shape[:-2]:
        raise SensorError(f"poses need r (B, 3) and R (B, 3, 3), got {r.shape} and {R.shape}")
    c = np.asarray(c, dtype=np.float64)
    R_IS = np.asarray(R_IS, dtype=np.float64)
    if c.shape != (3,) or R_IS.shape != (3, 3):
        raise SensorError(f"extrinsics need c (3,) and R_IS (3, 3), got {c.shape}, {R_IS.shape}")
    return r, R, c, R_IS


@dataclass(frozen=True)
class RangeSensor(LandmarkSensor):
    """Range to landmarks from the sensor origin ``r + R c`` (the paper's simulated sensor).

    Attributes:
        landmarks: landmark positions in W, (L, 3) [m].
        ids: landmark ids, (L,) (``0 .. L-1`` when omitted).
        noise_std: range noise std [m] (paper: 0.02).
        max_range: landmarks farther than this are not measured [m].
    """

    noise_std: float = 0.02
    max_range: float = 10.0
    dim: ClassVar[int] = 1
    state_columns: ClassVar[tuple[int, ...]] = indices(POSITION, ATTITUDE, EXTRINSIC_POSITION)

    def __post_init__(self) -> None:
        self._init_landmarks()
        if not (np.isfinite(self.noise_std) and self.noise_std > 0):
            raise SensorError(f"noise_std must be a finite number > 0 [m], got {self.noise_std!r}")
        if not self.max_range > 0:
            raise SensorError(f"max_range must be > 0 [m], got {self.max_range!r}")

    @property
    def noise_var(self) -> Array:
        """Measurement noise variance per landmark row, (L,) [m^2]."""
        return np.full(self.landmarks.shape[0], self.noise_std**2)

    def _compact(
        self, r: Array, R: Array, c: Array, R_IS: Array
    ) -> tuple[Array, Array, NDArray[np.bool_]]:
        """Ranges [m], their Jacobian over ``δr, δθ, δc`` and ``visible`` (within ``max_range``)."""
        Rc = (R.reshape(-1, 3) @ c).reshape(r.shape)  # one matrix-vector product for the batch
        d = (r + Rc)[..., None, :] - self.landmarks  # sensor origin minus landmark, (B, L, 3)
        rng_ = np.sqrt(np.einsum("...i,...i->...", d, d))
        visible = (rng_ <= self.max_range) & (rng_ > 1e-9)
        u = d / np.where(rng_ > 1e-9, rng_, 1.0)[..., None]
        uR = u @ R  # rows uᵀ R
        # dρ/dδr = uᵀ; d(R c)/dδθ = -R [c]×, so dρ/dδθ = -uᵀ R [c]×; dρ/dδc = uᵀ R.
        uRc = (uR.reshape(-1, 3) @ -so3.skew(c)).reshape(uR.shape)
        Hc = np.concatenate([u, uRc, uR], axis=-1)
        return rng_[..., None], Hc[..., None, :], visible


@dataclass(frozen=True)
class PinholeCamera(LandmarkSensor):
    """Pinhole camera observing 3-D landmarks through the extrinsics ``(c, R_IS)``.

    Defaults approximate a RealSense D455 colour stream at 640×480.

    Attributes:
        landmarks: landmark positions in W, (L, 3) [m].
        ids: landmark ids, (L,).
        fx, fy: focal lengths [px].
        cx, cy: principal point [px].
        width, height: image size [px]; a landmark is visible when its pixel lies in
            ``[0, width) × [0, height)``, which sets the field of view.
        noise_std: pixel noise std [px].
        min_depth: landmarks closer than this along the optical axis are not seen [m].
        max_depth: landmarks farther than this along the optical axis are not seen [m].
    """

    fx: float = 380.0
    fy: float = 380.0
    cx: float = 320.0
    cy: float = 240.0
    width: int = 640
    height: int = 480
    noise_std: float = 1.0
    min_depth: float = 0.1
    max_depth: float = 20.0
    dim: ClassVar[int] = 2
    state_columns: ClassVar[tuple[int, ...]] = indices(
        POSITION, ATTITUDE, EXTRINSIC_POSITION, EXTRINSIC_ROTATION
    )

    def __post_init__(self) -> None:
        self._init_landmarks()
        for name in ("fx", "fy", "noise_std", "min_depth", "width", "height"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise SensorError(f"{name} must be a finite number > 0, got {value!r}")
        if not self.max_depth > self.min_depth:
            raise SensorError(
                f"max_depth must exceed min_depth = {self.min_depth} m, got {self.max_depth!r}"
            )

    @property
    def noise_var(self) -> Array:
        """Measurement noise variance per row (u and v of each landmark), (2L,) [px^2]."""
        return np.full(2 * self.landmarks.shape[0], self.noise_std**2)

    def _compact(
        self, r: Array, R: Array, c: Array, R_IS: Array
    ) -> tuple[Array, Array, NDArray[np.bool_]]:
        """Pixels [px], their Jacobian over ``δr, δθ, δc, δz`` and ``visible`` (in front, in image)."""
        Rt = np.swapaxes(R, -1, -2)
        w_I = np.einsum("...ij,...lj->...li", Rt, self.landmarks - r[..., None, :])  # Rᵀ(l - r)
        q = np.einsum("ji,...lj->...li", R_IS, w_I - c)  # landmark in the camera frame
        depth = q[..., 2]
        safe = np.where(np.abs(depth) > 1e-9, depth, 1e-9)
        u = self.fx * q[..., 0] / safe + self.cx
        v = self.fy * q[..., 1] / safe + self.cy
        visible = (
            (depth >= self.min_depth)
            & (depth <= self.max_depth)
            & (u >= 0)
            & (u < self.width)
            & (v >= 0)
            & (v < self.height)
        )
        # Projection Jacobian dπ/dq, (B, L, 2, 3).
        Jp = np.zeros((*depth.shape, 2, 3))
        Jp[..., 0, 0] = self.fx / safe
        Jp[..., 1, 1] = self.fy / safe
        Jp[..., 0, 2] = -self.fx * q[..., 0] / safe**2
        Jp[..., 1, 2] = -self.fy * q[..., 1] / safe**2
        JpRt = Jp @ R_IS.T  # dπ/dq · R_ISᵀ
        # Columns δr, δθ, δc, δz (the order of state_columns).
        Hc = np.concatenate(
            [-JpRt @ Rt[..., None, :, :], JpRt @ so3.skew(w_I), -JpRt, Jp @ so3.skew(q)], axis=-1
        )
        return np.stack([u, v], axis=-1), Hc, visible
