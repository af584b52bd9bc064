"""A full 6-DoF pose measurement of the exteroceptive sensor frame, as an ESKF :class:`Sensor`.

An external system (motion capture, a visual odometry front end, ``PoseWithCovarianceStamped``)
measures the sensor frame's pose ``(p_m, R_m)`` in W with covariance ``C`` (6×6, position [m] then
rotation [rad], the rotation error being a right perturbation in the sensor frame,
``R_true = R_m Exp(ε)``). The model is ``p_S = r + R c`` and ``R_WS = R R_IS`` (``R = R_WI``).

To fit the filter's ``y = z - h(x)`` update with diagonal noise, the residual is whitened by the
Cholesky factor ``C = L Lᵀ``: the prediction is ``h(x) = L⁻¹ e(x)`` with
``e = (p_S - p_m, Log(R_mᵀ R_WS))`` and the measurement ``z = 0`` with unit noise, so
``yᵀ y`` is the Mahalanobis distance and the update equals the textbook one with covariance ``C``.
Jacobians w.r.t. the 21-dim error state (right perturbations ``R = R̂ Exp(δθ)``,
``R_IS = R̂_IS Exp(δz)``)::

    ∂p_S/∂δr = I,   ∂p_S/∂δθ = -R [c]×,   ∂p_S/∂δc = R
    ∂e_rot/∂δθ = J_r⁻¹(e_rot) R_ISᵀ,      ∂e_rot/∂δz = J_r⁻¹(e_rot)

(``R Exp(δθ) R_IS Exp(δz) = R R_IS Exp(R_ISᵀ δθ) Exp(δz)``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .. import so3
from ..checks import Array
from ..errors import CovarianceError, NonFiniteError, SensorError
from .sensors import Measurement
from .state import (
    ATTITUDE,
    EXTRINSIC_POSITION,
    EXTRINSIC_ROTATION,
    POSITION,
    STATE_DIM,
    indices,
)

IntArray = NDArray[np.int64]

__all__ = ["PoseSensor"]


@dataclass(frozen=True)
class PoseSensor:
    """One measured pose of the sensor frame (see the module docstring).

    Attributes:
        p_m: Measured sensor position in W, (3,) [m].
        R_m: Measured sensor orientation ``R_WS``, (3, 3).
        cov: Measurement covariance of (position, rotation), (6, 6), positive definite.
    """

    p_m: Array
    R_m: Array
    cov: Array
    dim: int = field(default=6, init=False)
    state_columns: tuple[int, ...] = field(
        default=indices(POSITION, ATTITUDE, EXTRINSIC_POSITION, EXTRINSIC_ROTATION), init=False
    )
    _L: Array = field(init=False, repr=False)  # lower Cholesky factor of cov

    def __post_init__(self) -> None:
        p = np.array(self.p_m, dtype=np.float64)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise NonFiniteError(f"pose position must be 3 finite numbers, got {p.tolist()}")
        R = so3.check_rotation(np.array(self.R_m, dtype=np.float64), "pose R_m").copy()
        C = np.array(self.cov, dtype=np.float64)
        if C.shape != (6, 6) or not np.all(np.isfinite(C)):
            raise CovarianceError(f"pose covariance must be a finite (6, 6) matrix, got {C.shape}")
        try:
            L = np.linalg.cholesky(0.5 * (C + C.T))
        except np.linalg.LinAlgError:
            raise CovarianceError("pose covariance is not positive definite") from None
        for name, value in (("p_m", p), ("R_m", R), ("cov", C), ("_L", L)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def ids(self) -> IntArray:
        """The single pseudo-landmark id 0."""
        return np.zeros(1, dtype=np.int64)

    @property
    def noise_var(self) -> Array:
        """Unit variances of the whitened residual, (6,)."""
        return np.ones(6)

    @property
    def measurement(self) -> Measurement:
        """The measurement to pass to ``ESKF.update`` with this sensor (``z = 0``)."""
        return Measurement(self.ids, np.zeros((1, 6)))

    def select(self, ids: IntArray) -> IntArray:
        """Row indices of ``ids`` (only id 0 exists)."""
        ids = np.asarray(ids, dtype=np.int64).reshape(-1)
        if np.any(ids != 0):
            raise SensorError(f"a pose sensor has only id 0, got {ids.tolist()}")
        return np.zeros(ids.size, dtype=np.int64)

    def model(
        self, r: ArrayLike, R: ArrayLike, c: ArrayLike, R_IS: ArrayLike
    ) -> tuple[Array, Array, Array]:
        """Whitened prediction ``h (B, 1, 6)``, Jacobian ``H (B, 1, 6, 21)``, visibility ``(B, 1)``.

        Args:
            r: IMU positions in W, (B, 3) [m].
            R: orientations ``R_WI``, (B, 3, 3).
            c: sensor position in I, (3,) [m].
            R_IS: sensor rotation, (3, 3).
        """
        r = np.asarray(r, dtype=np.float64)
        R = np.asarray(R, dtype=np.float64)
        c = np.asarray(c, dtype=np.float64)
        R_IS = np.asarray(R_IS, dtype=np.float64)
        if r.shape[-1:] != (3,) or R.shape != (*r.shape[:-1], 3, 3):
            raise SensorError(f"poses need r (B, 3) and R (B, 3, 3), got {r.shape} and {R.shape}")
        e_p = r + R @ c - self.p_m
        e_rot = so3.log(self.R_m.T @ R @ R_IS)
        Jinv = so3.right_jacobian_inv(e_rot)
        J = np.zeros((*r.shape[:-1], 6, STATE_DIM))  # rows: position residual, then rotation
        J[..., 0:3, POSITION] = np.eye(3)
        J[..., 0:3, ATTITUDE] = -R @ so3.skew(c)
        J[..., 0:3, EXTRINSIC_POSITION] = R
        J[..., 3:6, ATTITUDE] = Jinv @ R_IS.T
        J[..., 3:6, EXTRINSIC_ROTATION] = Jinv
        e = np.concatenate([e_p, e_rot], axis=-1)
        h = scipy.linalg.solve_triangular(self._L, e.reshape(-1, 6).T, lower=True).T
        Lj = J.reshape(-1, 6, STATE_DIM)
        H = np.stack([scipy.linalg.solve_triangular(self._L, Hb, lower=True) for Hb in Lj])
        batch = r.shape[:-1]
        return (
            h.reshape(*batch, 1, 6),
            H.reshape(*batch, 1, 6, STATE_DIM),
            np.ones((*batch, 1), dtype=bool),
        )

    def linearize(
        self, r: ArrayLike, R: ArrayLike, c: ArrayLike, R_IS: ArrayLike
    ) -> tuple[Array, Array, NDArray[np.bool_]]:
        """Batched ``H (B, 6, 21)``, ``noise_var (6,)`` and ``visible (B, 6)`` for the forecast."""
        _, H, visible = self.model(r, R, c, R_IS)
        return H[..., 0, :, :], self.noise_var, np.repeat(visible, 6, axis=-1)

    def measure(
        self, r: ArrayLike, R: ArrayLike, c: ArrayLike, R_IS: ArrayLike, rng: np.random.Generator
    ) -> Measurement:
        """A whitened noisy measurement at the pose ``r (3,)``, ``R (3, 3)``: ``h + N(0, I)``."""
        h, _, _ = self.model(np.asarray(r)[None], np.asarray(R)[None], c, R_IS)
        return Measurement(self.ids, h[0] + rng.standard_normal((1, 6)))
