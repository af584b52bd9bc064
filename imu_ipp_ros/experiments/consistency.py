"""Filter consistency of a study: NEES of the position and bias blocks, the χ² band, divergence.

The normalized estimation error squared of a block of ``d`` states, ``ε = eᵀ P⁻¹ e`` with ``e`` the
estimate minus the truth and ``P`` the filter's covariance of that block, is χ²(d)-distributed when
the filter is consistent (Bar-Shalom et al. 2001, §5.4). Over ``N`` independent runs the mean NEES
at one time, times ``N``, is χ²(N d): :func:`nees_band` gives the two-sided band a consistent filter's
run-average stays inside. A run is flagged as *diverged* (:func:`diverged`) when its NEES averaged
over the planned part exceeds the 99.9 % quantile of a *single* χ²(d) sample: averaging can only
narrow the spread, so a consistent filter is flagged rarely (with probability 0.1 % if its samples
were fully correlated in time, far less when they are not), while a filter whose covariance of that
block is too small by a factor of 5.4 (position, 3 states: limit 16.3) or 3.7 (biases, 6 states:
limit 22.5) or more is flagged. A step whose covariance is no longer positive definite has NEES
``+inf`` (:func:`step_nees`), so its run is flagged too.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats

from ..core.checks import Array
from ..core.errors import ExperimentError

__all__ = [
    "BAND_PROBABILITY",
    "DIVERGED_QUANTILE",
    "diverged",
    "divergence_limit",
    "nees",
    "nees_band",
    "plannable_covariance",
    "step_nees",
]

BAND_PROBABILITY = 0.95
"""Two-sided probability of the χ² band of a run-averaged NEES."""

DIVERGED_QUANTILE = 0.999
"""Quantile of a single χ²(d) sample above which a run's time-averaged NEES counts as diverged."""


def nees(error: ArrayLike, covariance: ArrayLike) -> Array:
    """``eᵀ P⁻¹ e`` of each (error, covariance) pair, batched.

    Args:
        error: estimate minus truth, (..., d).
        covariance: the filter's covariance of the same block, (..., d, d), positive definite.

    Returns:
        the NEES, shape ``error.shape[:-1]``.

    Raises:
        ExperimentError: for mismatched shapes, or a covariance that is not positive definite.
    """
    e = np.asarray(error, dtype=np.float64)
    P = np.asarray(covariance, dtype=np.float64)
    if e.ndim < 1 or P.shape != (*e.shape, e.shape[-1]):
        raise ExperimentError(
            f"covariance must have shape error.shape + (d,) = {(*e.shape, e.shape[-1])}, "
            f"got {P.shape}"
        )
    try:
        L = np.linalg.cholesky(P)
    except np.linalg.LinAlgError as err:
        raise ExperimentError(f"a covariance of the NEES is not positive definite: {err}") from err
    # ‖L⁻¹ e‖² = eᵀ (L Lᵀ)⁻¹ e, without forming the inverse.
    w = np.linalg.solve(L, e[..., None])[..., 0]
    return np.asarray(np.sum(w * w, axis=-1))


def step_nees(error: ArrayLike, covariance: ArrayLike) -> float:
    """The NEES of one filter step; ``+inf`` when the filter's covariance of that block is no
    longer positive definite (numerically): that filter has diverged, and a run must record it as
    such instead of stopping (:func:`diverged` flags the run)."""
    try:
        return float(nees(error, covariance))
    except ExperimentError:
        return float("inf")


def plannable_covariance(covariance: ArrayLike) -> tuple[Array, bool]:
    """A covariance a planner can start from, and whether it had to be repaired.

    A diverged filter's covariance can lose positive definiteness numerically; a planner refuses
    such a start (rightly). The run must still fly to its end, so it plans from the nearest
    symmetric matrix whose eigenvalues are at least ``1e-12`` of the largest (eigenvalues clipped;
    Higham 1988), and the run counts the repair (it is flagged as diverged, see
    :func:`.diagnostics.method_diagnostics`). A positive definite covariance is returned unchanged.
    """
    P = np.asarray(covariance, dtype=np.float64)
    try:
        np.linalg.cholesky(P)
        return P, False
    except np.linalg.LinAlgError:
        pass
    w, V = np.linalg.eigh(0.5 * (P + P.T))
    floor = max(float(np.abs(w).max()) * 1e-12, np.finfo(float).tiny)
    repaired = (V * np.maximum(w, floor)) @ V.T
    return 0.5 * (repaired + repaired.T), True


def nees_band(dof: int, runs: int, probability: float = BAND_PROBABILITY) -> tuple[float, float]:
    """The band a consistent filter's NEES averaged over ``runs`` runs stays in at one time.

    ``runs · mean NEES ~ χ²(runs · dof)``, so the band is its ``(1 ∓ probability)/2`` quantiles
    divided by ``runs``.

    Raises:
        ExperimentError: for ``dof`` or ``runs`` < 1 or a probability outside (0, 1).
    """
    if dof < 1 or runs < 1:
        raise ExperimentError(f"dof and runs must be >= 1, got dof={dof}, runs={runs}")
    if not 0.0 < probability < 1.0:
        raise ExperimentError(f"probability must be in (0, 1), got {probability}")
    tail = (1.0 - probability) / 2.0
    n = dof * runs
    return float(stats.chi2.ppf(tail, n) / runs), float(stats.chi2.ppf(1.0 - tail, n) / runs)


def divergence_limit(dof: int) -> float:
    """The time-averaged NEES above which a run of a ``dof``-state block counts as diverged."""
    if dof < 1:
        raise ExperimentError(f"dof must be >= 1, got {dof}")
    return float(stats.chi2.ppf(DIVERGED_QUANTILE, dof))


def diverged(series: Sequence[float] | ArrayLike, dof: int) -> bool:
    """Whether a run's NEES series (over the part it is judged on) says its filter diverged.

    Raises:
        ExperimentError: for an empty series or one holding NaN.
    """
    values = np.asarray(series, dtype=np.float64).reshape(-1)
    if values.size == 0 or np.isnan(values).any() or (values < 0).any():
        raise ExperimentError(
            f"a NEES series must be non-empty, without NaN and >= 0 (+inf: a covariance that is no "
            f"longer positive definite), got {values.size} values"
        )
    return bool(values.mean() > divergence_limit(dof))
