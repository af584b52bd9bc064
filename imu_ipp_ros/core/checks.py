"""Input validation shared by every layer, and the package's one float array type.

Every check returns a float64 copy of what it accepted and raises the package's own errors
(:mod:`imu_ipp_ros.core.errors`) naming the parameter, the offending value and what was expected,
so a user sees which input to fix. This module imports only NumPy and :mod:`.errors`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ConfigError, CovarianceError, InputError, NonFiniteError

__all__ = ["Array", "check_array", "check_covariance", "check_positive", "check_vector"]

Array = NDArray[np.float64]
"""A float64 NumPy array (shapes are given in each docstring)."""


def check_array(name: str, x: ArrayLike, shape: tuple[int, ...] | None = None) -> Array:
    """``x`` as a finite float64 array, of ``shape`` when given.

    Raises:
        InputError: for the wrong shape or a value that is not a number.
        NonFiniteError: when an entry is NaN or inf (the message names the first one).
    """
    try:
        a = np.array(x, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InputError(f"{name} must be an array of numbers, got {x!r}") from err
    if shape is not None and a.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.isfinite(a).all():
        bad = np.argwhere(~np.isfinite(a))
        where = f"[{', '.join(str(int(i)) for i in bad[0])}]" if a.ndim else ""
        raise NonFiniteError(
            f"{name} contains NaN or inf ({len(bad)} entries): {name}{where} = "
            f"{a[tuple(bad[0])]} (expected finite)"
        )
    return a


def check_covariance(
    name: str, P: ArrayLike, n: int, *, definite: bool = True, rtol: float = 1e-9
) -> Array:
    """``P`` as a symmetrized (n, n) float64 covariance after checking it.

    Args:
        name: What ``P`` is, for the message.
        P: The matrix, shape (n, n).
        n: Its expected size.
        definite: Require positive definite (a Cholesky factor exists); otherwise positive
            semi-definite up to ``rtol`` (what a published message may carry: a zero block).
        rtol: Asymmetry and negative eigenvalues tolerated as rounding, relative to ``max |P|``.

    Raises:
        InputError, NonFiniteError: as :func:`check_array`.
        CovarianceError: when ``P`` is not symmetric or not positive (semi-)definite; the message
            gives the asymmetry or the smallest eigenvalue.
    """
    M = check_array(name, P, (n, n))
    scale = max(float(np.max(np.abs(M))), np.finfo(float).tiny)
    asym = float(np.max(np.abs(M - M.T)))
    if asym > rtol * scale:
        raise CovarianceError(
            f"{name} is not symmetric: max |P - P^T| = {asym:.3g} (expected <= {rtol:g} max |P|)"
        )
    M = 0.5 * (M + M.T)
    if definite:
        try:
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            lam = float(np.linalg.eigvalsh(M)[0])
            raise CovarianceError(
                f"{name} is not positive definite: smallest eigenvalue {lam:.3g} (expected > 0)"
            ) from None
    else:
        lam = float(np.linalg.eigvalsh(M)[0])
        if lam < -rtol * scale:
            raise CovarianceError(
                f"{name} is not positive semi-definite: smallest eigenvalue {lam:.3g} (expected >= 0)"
            )
    return M


def check_positive(name: str, value: Any, unit: str = "") -> float:
    """A configuration value as a finite float > 0.

    Raises:
        ConfigError: naming ``name``, the value and its unit.
    """
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise ConfigError(
            f"{name} must be a number > 0{unit and ' ' + unit}, got {value!r}"
        ) from err
    if not (np.isfinite(v) and v > 0.0):
        raise ConfigError(f"{name} must be a finite number > 0{unit and ' ' + unit}, got {value!r}")
    return v


def check_vector(name: str, value: Any, size: int = 3) -> Array:
    """A configuration vector as a read-only finite float64 array of ``size`` entries.

    Raises:
        ConfigError: naming ``name``, the value and the expected size.
    """
    try:
        v = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be {size} numbers, got {value!r}") from err
    if v.size != size or not np.all(np.isfinite(v)):
        raise ConfigError(f"{name} must be {size} finite numbers, got {value!r}")
    v.setflags(write=False)
    return v
