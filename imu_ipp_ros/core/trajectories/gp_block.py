"""The paper's block-form GP (eq. ``gp_mat``) as a connector, flown as a body can fly it.

The block form inverts each observation type's block of the Gram matrix on its own
(:func:`~imu_ipp_ros.core.trajectories.gp.block_form_mean`). With position, velocity and
acceleration observed at both ends its positions pass through the ends of a rest-to-rest segment,
but its velocities and accelerations there are not the constrained ones (docs/gp_block_form.md):
chained as the paper chains segments (each conditioned on the state the previous one was *meant*
to end in), its velocity jumps and its acceleration jumps at every node.

A body that flies this path changes its velocity by the jump ``Δv`` within one IMU sample
interval; an accelerometer reporting the mean over its interval measures ``Δv / dt`` there.
:class:`BlockFormGPConnector` puts exactly that into a segment's samples, so the simulated IMU sees
the flown motion: the positions and the within-segment velocities and accelerations are the block
form's means; the acceleration of the first sample after the start carries the pulse that takes
the start velocity to the block form's, and the last sample the pulse that takes the block form's
end velocity to the goal velocity. When an end moves (the first segment after a prior trajectory)
the block form also misses the end positions; a correction linear in time, which leaves the
accelerations unchanged, removes those residuals. The rotation uses the exact GP: the
paper's excitation argument is about linear accelerations, and the block form of ``φ, φ'`` would
jump the attitude, which no gyro could follow either.

Everything is linear in the boundary values, so the pulses are part of the cached weight matrices.
"""

from __future__ import annotations

from collections.abc import Hashable

import numpy as np

from ..checks import Array
from .connectors import BoundaryWeights, ConnectorConfig
from .gp import GPConfig, GPConnector, block_form_mean


class BlockFormGPConnector(GPConnector):
    """The block-form GP ``Connect`` (module docstring); same interface as :class:`GPConnector`.

    Args:
        config: sampling and time allocation.
        gp: hyperparameters (the same as the exact GP's).
        node_pulses: whether the velocity jumps at the ends are flown as acceleration pulses;
            ``False`` gives the block form's own means, whose peak acceleration a time allocation
            matches (:meth:`timing_connector`).

    The trajectories carry no standard deviations: the block form is not a posterior.
    """

    def __init__(
        self,
        config: ConnectorConfig | None = None,
        gp: GPConfig | None = None,
        *,
        node_pulses: bool = True,
    ) -> None:
        super().__init__(config, gp)
        self.node_pulses = bool(node_pulses)
        self._timing = self if not self.node_pulses else None

    def _weights_identity(self) -> Hashable:
        return (super()._weights_identity(), self.node_pulses)

    def timing_connector(self) -> BlockFormGPConnector:
        """The connector whose accelerations a peak-acceleration time allocation matches: the
        block form without the node pulses (the pulses come on top, as the paper's spikes)."""
        if self._timing is None:
            self._timing = BlockFormGPConnector(self.config, self.gp, node_pulses=False)
        return self._timing

    def _block_position_weights(self, s: Array, duration: float) -> Array:
        """(3, n, 6) maps from the normalized boundary values to the flown p, v, a (module)."""
        k = len(self.position_orders)
        times = np.repeat([0.0, 1.0], k)
        orders = np.tile(self.position_orders, 2)
        noise = self.gp.constraint_noise * np.ones(2 * k)
        eye = np.eye(2 * k)  # the block form is linear in the values: values = I gives its map
        kw = {"length_scale": self._length_ratio(duration), "variance": 1.0}
        p, v, a = (block_form_mean(times, orders, eye, noise, s, o, **kw) for o in range(3))
        # Position residuals at the ends (zero unless an end moves) are removed by a correction
        # linear in s: the velocities shift by a constant, the accelerations do not change.
        miss_start, miss_goal = p[0] - eye[0], p[-1] - eye[k]
        p = p - (1.0 - s)[:, None] * miss_start - s[:, None] * miss_goal
        v = v + (miss_start - miss_goal)[None, :]
        if self.node_pulses:
            # Normalized Δv / Δs: the physical Δv / dt once scaled by 1 / T² like any acceleration.
            start_v, goal_v = eye[1], eye[k + 1]
            a = a.copy()
            a[1] += (v[0] - start_v) / (s[1] - s[0])
            a[-1] += (goal_v - v[-1]) / (s[-1] - s[-2])
        return np.stack([p, v, a])

    def _compute_weights(self, s: Array, duration: float) -> BoundaryWeights:
        exact = super()._compute_weights(s, duration)
        return BoundaryWeights(
            s=s, position=self._block_position_weights(s, duration), rotation=exact.rotation
        )
