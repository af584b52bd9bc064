"""The package's error tree. Every error the package raises on purpose derives from ``ImuIppError``.

Callers (ROS callbacks, the CLI) catch ``ImuIppError``, report it with its message and keep going;
``core`` never swallows a bare ``Exception``. Messages name the parameter or input, the bad value and
what was expected.
"""

from __future__ import annotations


class ImuIppError(Exception):
    """Root of every error raised on purpose by imu_ipp_ros."""


class ConfigError(ImuIppError, ValueError):
    """A configuration parameter is missing, unknown, or out of its allowed range."""


class InputError(ImuIppError, ValueError):
    """An input array or message is malformed (shape, NaN/inf, ...)."""


class NonFiniteError(InputError):
    """An input holds NaN or inf where finite numbers are required."""


class TimestampError(InputError):
    """Timestamps go backwards, repeat, or leave a gap longer than allowed."""


class CovarianceError(InputError):
    """A covariance matrix is not symmetric positive (semi-)definite."""


class RotationError(InputError):
    """A matrix that should be a rotation is not orthonormal with determinant +1."""


class EstimationError(ImuIppError):
    """The filter cannot proceed (e.g. an update produced a non-finite state)."""


class AlignmentError(EstimationError):
    """The estimator's frame cannot be aligned with the world frame now (the arm moves, the
    estimate is not steady, the frames disagree); the message says why."""


class SensorError(ImuIppError, ValueError):
    """A sensor model is misconfigured (empty landmark map, bad intrinsics, ...)."""


class TrajectoryError(ImuIppError, ValueError):
    """A trajectory cannot be built (non-increasing times, zero duration, ill-posed fit, ...)."""


class PlanningError(ImuIppError):
    """The planner cannot plan (bad start belief, empty bounds, everything rejected, ...)."""


class KinematicsError(ImuIppError):
    """The arm cannot reach a pose, or a joint trajectory would violate the arm's limits."""


class BagError(ImuIppError):
    """A bag cannot be read: missing, corrupt, truncated, or of an unsupported layout."""


class ExperimentError(ImuIppError):
    """An experiment is misconfigured or cannot run."""
