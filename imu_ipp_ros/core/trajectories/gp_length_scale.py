"""The GP connector's length scale from the kernel: one acceleration sign change per segment.

With noise-free boundary constraints the posterior mean of a segment does not depend on the prior
variance σ², only on ℓ/T, which sets how the acceleration is spread over the segment (ℓ/T → ∞ gives
the quintic polynomial, small ℓ/T pulls the middle of the segment back toward the zero prior mean).
A rest-to-rest move accelerates, then brakes: its acceleration changes sign once. Under the SE
prior the acceleration ``ξ''`` is a stationary Gaussian process with covariance ``k''''(τ)``, and by
Rice's formula it crosses zero ``(1/π) sqrt(-k⁽⁶⁾(0) / k⁽⁴⁾(0)) = sqrt(5) / (π ℓ)`` times per unit
time (``k⁽⁴⁾(0) = 3σ²/ℓ⁴``, ``k⁽⁶⁾(0) = -15σ²/ℓ⁶``). The length scale whose prior expects exactly
the one sign change a segment needs is ``ℓ/T = sqrt(5)/π ≈ 0.712``: chosen from the kernel and the
kinematics of a move, not from any study's outcome.
"""

from __future__ import annotations

import math

from ..errors import ConfigError

__all__ = ["acceleration_sign_changes", "length_ratio_for_sign_changes"]


def acceleration_sign_changes(length_ratio: float) -> float:
    """Expected zero crossings of the SE prior's acceleration over one segment, ``sqrt(5) T/(π ℓ)``.

    Raises:
        ConfigError: when ``length_ratio`` (ℓ/T) is not a finite number > 0.
    """
    if not (math.isfinite(length_ratio) and length_ratio > 0):
        raise ConfigError(f"length_ratio (ℓ/T) must be a finite number > 0, got {length_ratio!r}")
    return math.sqrt(5.0) / (math.pi * length_ratio)


def length_ratio_for_sign_changes(changes: float = 1.0) -> float:
    """The ℓ/T at which the prior expects ``changes`` acceleration sign changes per segment.

    Raises:
        ConfigError: when ``changes`` is not a finite number > 0.
    """
    if not (math.isfinite(changes) and changes > 0):
        raise ConfigError(f"changes must be a finite number > 0, got {changes!r}")
    return math.sqrt(5.0) / (math.pi * changes)
