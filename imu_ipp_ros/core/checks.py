"""Input validation shared by every layer, and the package's one float array type.

Checks raise the package's own errors (:mod:`imu_ipp_ros.core.errors`) with the parameter's name,
the offending value and what was expected, so a user sees which input to fix.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["Array"]

Array = NDArray[np.float64]
"""A float64 NumPy array (shapes are given in each docstring)."""
