"""so3.py's closed forms for compiled loops: one rotation vector at a time, written into
caller-owned 3×3 buffers (no allocation, no numpy call per sample).

The forecast kernel and the connectors' sample kernel both turn rotation vectors into ``Exp(φ)`` and
``J_r(φ)`` at every sample; numpy's batched versions cost a dozen temporaries per call, which at a
belief RRT*'s batch sizes (a few hundred samples) is mostly overhead.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .checks import Array

__all__ = ["FASTMATH", "exp_and_right_jacobian", "mat3"]

# Reassociation and contraction let LLVM vectorize the small products (sums in another order:
# rounding-level differences, far inside the 1e-9 the tests require); no "nnan"/"ninf", so the
# positive-definiteness test of the forecast's update still sees a NaN. Every kernel compiles with
# them.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def exp_and_right_jacobian(
    p0: float, p1: float, p2: float, small: float, Phi: Array, J: Array
) -> None:
    """``Phi = Exp(φ)`` and ``J = J_r(φ)`` of ``φ = (p0, p1, p2)`` (so3.exp, so3.right_jacobian),
    with the same Taylor series below the angle ``small`` (pass ``so3._SMALL_ANGLE``)."""
    theta2 = p0 * p0 + p1 * p1 + p2 * p2
    theta = np.sqrt(theta2)
    if theta < small:
        A = 1.0 - theta2 / 6.0
        B = 0.5 - theta2 / 24.0
        C = 1.0 / 6.0 - theta2 / 120.0
    else:
        s = np.sin(theta)
        A = s / theta
        B = (1.0 - np.cos(theta)) / (theta * theta)
        C = (theta - s) / (theta * theta * theta)
    _series(p0, p1, p2, 1.0 - B * theta2, A, B, Phi)
    _series(p0, p1, p2, 1.0 - C * theta2, -B, C, J)


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _series(p0: float, p1: float, p2: float, a: float, b: float, c: float, out: Array) -> None:
    """``out = a I + b [φ]× + c φφᵀ`` (so3._series)."""
    out[0, 0] = c * p0 * p0 + a
    out[0, 1] = c * p0 * p1 - b * p2
    out[0, 2] = c * p0 * p2 + b * p1
    out[1, 0] = c * p1 * p0 + b * p2
    out[1, 1] = c * p1 * p1 + a
    out[1, 2] = c * p1 * p2 - b * p0
    out[2, 0] = c * p2 * p0 - b * p1
    out[2, 1] = c * p2 * p1 + b * p0
    out[2, 2] = c * p2 * p2 + a


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def mat3(A: Array, B: Array, out: Array) -> None:
    """``out = A B`` for 3×3 matrices (explicit loops: no BLAS call, no allocation)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
