"""The error-state and process-noise layouts: the one place that says which index is which.

Error state ``δx`` (21-dim; right perturbations ``R = R̂ Exp(δθ)``, ``R_IS = R̂_IS Exp(δz)``,
additive ``r = r̂ + δr``, ``c = ĉ + δc``, see :mod:`.eskf`)::

    index   0:3    3:6    6:9    9:12   12:15   15:18   18:21
    name    δr     δv     δθ     δb_f   δb_ω    δc      δz
    unit    m      m/s    rad    m/s^2  rad/s   m       rad
    slice   POSITION  VELOCITY  ATTITUDE  ACCEL_BIAS  GYRO_BIAS  EXTRINSIC_POSITION  EXTRINSIC_ROTATION

``BIAS`` is the 6-dim block ``[δb_f, δb_ω]`` (the planner's ``P_b``). The prediction changes only the
rows ``KINEMATICS = [δr, δv, δθ]`` of the identity, over the columns ``IMU_STATE = [δr .. δb_ω]``
(the extrinsics are constant).

Process noise ``ε`` (12-dim, the columns of ``G``)::

    index   0:3          3:6          6:9              9:12
    name    η_f          η_ω          Δb_f             Δb_ω
    slice   ACCEL_NOISE  GYRO_NOISE   ACCEL_BIAS_WALK  GYRO_BIAS_WALK

``WHITE_NOISE = [η_f, η_ω]`` enters through the same columns of ``F`` as the biases;
``BIAS_WALK = [Δb_f, Δb_ω]`` drives the bias block directly.

The same order is used on the wire (``/estimator/covariance``) and in every config prior.
"""

from __future__ import annotations

STATE_DIM = 21

POSITION = slice(0, 3)
"""``δr``: IMU position in W [m]."""
VELOCITY = slice(3, 6)
"""``δv``: IMU velocity in W [m/s]."""
ATTITUDE = slice(6, 9)
"""``δθ``: right perturbation of ``R_WI`` [rad]."""
ACCEL_BIAS = slice(9, 12)
"""``δb_f``: accelerometer bias [m/s^2]."""
GYRO_BIAS = slice(12, 15)
"""``δb_ω``: gyroscope bias [rad/s]."""
EXTRINSIC_POSITION = slice(15, 18)
"""``δc``: sensor position in I [m]."""
EXTRINSIC_ROTATION = slice(18, 21)
"""``δz``: right perturbation of ``R_IS`` [rad]."""

BLOCKS = (
    POSITION,
    VELOCITY,
    ATTITUDE,
    ACCEL_BIAS,
    GYRO_BIAS,
    EXTRINSIC_POSITION,
    EXTRINSIC_ROTATION,
)
"""The seven 3-dim blocks in state order."""

BIAS = slice(ACCEL_BIAS.start, GYRO_BIAS.stop)
"""``[δb_f, δb_ω]``, the 6-dim bias block."""
KINEMATICS = slice(POSITION.start, ATTITUDE.stop)
"""``[δr, δv, δθ]``: the rows of ``F`` that differ from the identity."""
IMU_STATE = slice(POSITION.start, GYRO_BIAS.stop)
"""``[δr .. δb_ω]``: the columns those rows touch."""

NOISE_DIM = 12

ACCEL_NOISE = slice(0, 3)
"""``η_f``: accelerometer white noise averaged over a step [m/s^2]."""
GYRO_NOISE = slice(3, 6)
"""``η_ω``: gyroscope white noise averaged over a step [rad/s]."""
ACCEL_BIAS_WALK = slice(6, 9)
"""``Δb_f``: accelerometer bias random-walk increment over a step [m/s^2]."""
GYRO_BIAS_WALK = slice(9, 12)
"""``Δb_ω``: gyroscope bias random-walk increment over a step [rad/s]."""
WHITE_NOISE = slice(ACCEL_NOISE.start, GYRO_NOISE.stop)
"""``[η_f, η_ω]``."""
BIAS_WALK = slice(ACCEL_BIAS_WALK.start, GYRO_BIAS_WALK.stop)
"""``[Δb_f, Δb_ω]``."""


def indices(*blocks: slice) -> tuple[int, ...]:
    """The error-state indices of ``blocks``, in the order given (e.g. a sensor's columns)."""
    return tuple(i for block in blocks for i in range(block.start, block.stop))
