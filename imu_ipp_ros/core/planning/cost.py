"""Information utilities of the planner: A- and D-optimality of covariance blocks, the adaptive trace.

All functions are batched over ``B`` covariances of the 21-dim error state (order ``δr, δv, δθ,
δb_f, δb_w, δc, δz``; :mod:`~imu_ipp_ros.core.estimation.state`). The bias block ``P_b = [P_bf, P_bw]``
is the 6×6 block ``BIAS`` and the position block ``P_r`` the 3×3 block ``POSITION``.

The adaptive utility is the paper's eq. (utility_fxn), used as the edge cost of eq.
(planning_cost)::

    c(π_k:k+1) = u(P_b,k+1) − u(P_b,k)   if δ(P_k) ≥ λ
                 u(P_r,k+1) − u(P_r,k)   otherwise

with ``u = tr`` (A-optimality, the paper's choice) or ``u = log det`` (D-optimality, for comparison).
The bias uncertainty ``δ`` is evaluated on the covariance at the start of the segment (the paper's
case split is on ``k``); its definition is configurable (:class:`CostConfig`). A negative cost is an
information gain: the trace went down.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import Array
from ..config import check_fields, param_field
from ..errors import ConfigError, CovarianceError, InputError, NonFiniteError
from ..estimation.state import ACCEL_BIAS, BIAS, POSITION, STATE_DIM

Criterion = Literal["A", "D"]
Mode = Literal["adaptive", "position", "bias"]
Delta = Literal["max_std", "sqrt_trace", "max_accel_bias_std"]


@dataclass(frozen=True)
class CostConfig:
    """How an edge is scored (each field's description and range: its ``param_field``)."""

    mode: Mode = param_field(
        "adaptive",
        "Cost: adaptive (eq. utility_fxn: bias block while delta >= lambda, position block after), "
        "position (the paper's non-adaptive baseline: always the position block) or bias (always "
        "the bias block)",
    )
    criterion: Criterion = param_field(
        "A", "A (trace, the paper's A-optimality) or D (log-determinant via Cholesky, D-optimality)"
    )
    delta: Delta = param_field(
        "sqrt_trace",
        "Bias uncertainty delta: max_std the largest std of the six bias components (mixes "
        "[m/s^2] and [rad/s]), sqrt_trace sqrt(tr(P_b)), max_accel_bias_std the largest "
        "accelerometer-bias std [m/s^2]",
    )
    threshold: float = param_field(
        0.02,
        "lambda, the bias convergence threshold, in the unit of delta",
        low=1e-12,
        high=1e6,
    )

    def __post_init__(self) -> None:
        check_fields(self, "cost")


def _batch(P: ArrayLike, name: str = "P") -> Array:
    """``P`` as a (B, 21, 21) float64 array; a single (21, 21) matrix becomes B = 1."""
    arr = np.asarray(P, dtype=np.float64)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (STATE_DIM, STATE_DIM):
        raise InputError(
            f"{name} must have shape (21, 21) or (B, 21, 21), got {np.asarray(P).shape}"
        )
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr).reshape(arr.shape[0], -1).all(axis=1))[0])
        raise NonFiniteError(f"{name}[{bad}] holds NaN or inf")
    return arr


def block_trace(P: ArrayLike, block: slice) -> Array:
    """A-optimality ``tr(P[block, block])`` of each covariance, shape (B,)."""
    return _trace(_batch(P), block)


def _trace(arr: Array, block: slice) -> Array:
    """:func:`block_trace` of a checked batch (the public functions check once, then call these)."""
    return np.einsum("bii->b", arr[:, block, block])


def bias_trace(P: ArrayLike) -> Array:
    """``tr(P_b)`` of the 6×6 bias block ``[δb_f, δb_w]``, shape (B,) [mixed units²]."""
    return block_trace(P, BIAS)


def position_trace(P: ArrayLike) -> Array:
    """``tr(P_r)`` of the 3×3 position block, shape (B,) [m^2]."""
    return block_trace(P, POSITION)


def block_logdet(P: ArrayLike, block: slice) -> Array:
    """D-optimality ``log det(P[block, block])`` via Cholesky, shape (B,).

    Raises:
        CovarianceError: when a block is not positive definite (names the batch index).
    """
    return _logdet(_batch(P), block)


def _logdet(arr: Array, block: slice) -> Array:
    """:func:`block_logdet` of a checked batch."""
    sub = arr[:, block, block]
    try:
        L = np.linalg.cholesky(sub)
    except np.linalg.LinAlgError:
        bad = [
            i
            for i in range(sub.shape[0])
            if np.any(np.linalg.eigvalsh(0.5 * (sub[i] + sub[i].T)) <= 0)
        ]
        raise CovarianceError(
            f"covariance block {block.start}:{block.stop} is not positive definite "
            f"at batch indices {bad[:5]}"
        ) from None
    return 2.0 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(axis=1)


def bias_uncertainty(P: ArrayLike, definition: Delta = "sqrt_trace") -> Array:
    """The bias uncertainty ``δ`` of eq. (utility_fxn) for each covariance, shape (B,).

    Args:
        P: Covariances, shape (21, 21) or (B, 21, 21).
        definition: See :attr:`CostConfig.delta`.
    """
    return _bias_uncertainty(_batch(P), definition)


def _bias_uncertainty(arr: Array, definition: Delta) -> Array:
    """:func:`bias_uncertainty` of a checked batch."""
    diag = np.clip(np.diagonal(arr, axis1=1, axis2=2), 0.0, None)
    if definition == "sqrt_trace":
        return np.sqrt(diag[:, BIAS].sum(axis=1))
    if definition == "max_std":
        return np.sqrt(diag[:, BIAS].max(axis=1))
    if definition == "max_accel_bias_std":
        return np.sqrt(diag[:, ACCEL_BIAS].max(axis=1))
    raise ConfigError(
        f"delta definition must be 'max_std', 'sqrt_trace' or 'max_accel_bias_std', got {definition!r}"
    )


def utility(P: ArrayLike, block: slice, criterion: Criterion = "A") -> Array:
    """``tr`` (A) or ``log det`` (D) of a block of each covariance, shape (B,)."""
    return _utility(_batch(P), block, criterion)


def _utility(arr: Array, block: slice, criterion: Criterion) -> Array:
    """:func:`utility` of a checked batch."""
    return _trace(arr, block) if criterion == "A" else _logdet(arr, block)


def bias_phase(P_start: ArrayLike, config: CostConfig) -> NDArray[np.bool_]:
    """Whether each segment starting at ``P_start`` is scored on the bias block, shape (B,)."""
    return _bias_phase(_batch(P_start, "P_start"), config)


def _bias_phase(arr: Array, config: CostConfig) -> NDArray[np.bool_]:
    """:func:`bias_phase` of a checked batch."""
    if config.mode == "bias":
        return np.ones(arr.shape[0], dtype=bool)
    if config.mode == "position":
        return np.zeros(arr.shape[0], dtype=bool)
    return _bias_uncertainty(arr, config.delta) >= config.threshold


def edge_cost(P_start: ArrayLike, P_end: ArrayLike, config: CostConfig) -> Array:
    """The edge cost ``c(π_k:k+1)`` of eqs. (utility_fxn)/(planning_cost), batched, shape (B,).

    Args:
        P_start: Covariance at the segment start ``P_k``, (21, 21) (shared) or (B, 21, 21).
        P_end: Covariance at the segment end ``P_k+1``, (B, 21, 21).
        config: Mode, criterion, ``δ`` and ``λ``.

    Returns:
        ``u(P_k+1) − u(P_k)`` of the block selected by ``δ(P_k) ≥ λ`` (adaptive mode).
    """
    end = _batch(P_end, "P_end")
    start = _batch(P_start, "P_start")
    if start.shape[0] == 1 and end.shape[0] > 1:
        start = np.broadcast_to(start, end.shape)
    if start.shape != end.shape:
        raise InputError(
            f"P_start {start.shape} and P_end {end.shape} must hold the same number of matrices"
        )
    use_bias = _bias_phase(start, config)
    if config.criterion == "A":
        # Traces are cheap: both for every edge, then the phase picks (no copies of selections).
        return np.where(
            use_bias,
            _trace(end, BIAS) - _trace(start, BIAS),
            _trace(end, POSITION) - _trace(start, POSITION),
        )
    out = np.empty(end.shape[0])
    for flag, block in ((True, BIAS), (False, POSITION)):
        sel = use_bias == flag
        if sel.any():
            out[sel] = _utility(end[sel], block, config.criterion) - _utility(
                start[sel], block, config.criterion
            )
    return out
