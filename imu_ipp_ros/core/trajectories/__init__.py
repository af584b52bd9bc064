"""Trajectories: the sampled SE(3) trajectory type and the connectors that join two kinematic states.

Here live the trajectory and kinematic-state types (``trajectory``), many trajectories built with
one validation (``batch``), the connector interface with
its boundary weights and sampling (``connectors``), the one quintic Hermite segment shared with the
arm's joint splines (``hermite``), the Gaussian-process connector conditioned on
position, velocity and acceleration at both ends (``gp``), the minimum-snap polynomial connector
(``minsnap``) and the segment-time allocation (``time_allocation``). It may import NumPy, SciPy and
the foundation modules (``so3``, ``errors``, ``checks``, ``config``); never ``estimation``,
``planning``, ``arm``, ``experiments`` or ``ros``.
"""

from .batch import ragged, stacked
from .connectors import BoundaryConnector, BoundaryWeights, ConnectorConfig, sample_times
from .gp import DerivativeGP, GPConfig, GPConnector, GramJitterWarning, block_form_mean, se_kernel
from .hermite import quintic_coefficients, quintic_derivatives, quintic_hermite
from .minsnap import MinSnapConnector, PiecewisePolynomial, minimum_snap, polynomial_basis
from .time_allocation import allocate_times, trapezoid_duration
from .trajectory import GRAVITY_W, ContinuousTrajectory, KinematicState, Trajectory

__all__ = [
    "GRAVITY_W",
    "BoundaryConnector",
    "BoundaryWeights",
    "ConnectorConfig",
    "ContinuousTrajectory",
    "DerivativeGP",
    "GPConfig",
    "GPConnector",
    "GramJitterWarning",
    "KinematicState",
    "MinSnapConnector",
    "PiecewisePolynomial",
    "Trajectory",
    "allocate_times",
    "block_form_mean",
    "minimum_snap",
    "polynomial_basis",
    "quintic_coefficients",
    "quintic_derivatives",
    "quintic_hermite",
    "ragged",
    "sample_times",
    "se_kernel",
    "stacked",
    "trapezoid_duration",
]
