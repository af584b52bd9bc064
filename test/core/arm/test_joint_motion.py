"""The critical times of a joint motion: every real root of each quintic's derivatives inside its
segment, as ``np.roots`` finds them one polynomial at a time, including degenerate polynomials."""

from __future__ import annotations

import numpy as np
import pytest

from imu_ipp_ros.core.arm.joint_motion import JointMotion, critical_times
from imu_ipp_ros.core.trajectories.hermite import quintic_coefficients


def _one_by_one(m: JointMotion) -> np.ndarray:
    """The reference: ``np.roots`` of each joint's, segment's and derivative's polynomial."""
    T = np.diff(m.t)
    c = quintic_coefficients(
        m.q[:-1], m.qd[:-1], m.qdd[:-1], m.q[1:], m.qd[1:], m.qdd[1:], T[:, None]
    )
    derivatives = (
        [c[1], 2 * c[2], 3 * c[3], 4 * c[4], 5 * c[5]],
        [2 * c[2], 6 * c[3], 12 * c[4], 20 * c[5]],
        [6 * c[3], 24 * c[4], 60 * c[5]],
    )
    out = []
    for k in range(T.size):
        for poly in derivatives:
            for j in range(m.q.shape[1]):
                r = np.roots([p[k, j] for p in poly[::-1]])
                real = r.real[(np.abs(r.imag) <= 1e-9 * (1.0 + np.abs(r.real))) & (r.real > 0)]
                out.extend(m.t[k] + real[real < T[k]])
    return np.sort(out)


@pytest.mark.parametrize("seed", range(40))
def test_critical_times_are_the_roots_np_roots_finds_one_polynomial_at_a_time(seed: int) -> None:
    rng = np.random.default_rng(seed)
    K = int(rng.integers(1, 10))
    t = np.cumsum(rng.uniform(0.1, 2.0, K + 1))
    q, qd, qdd = (rng.normal(size=(K + 1, 6)) for _ in range(3))
    if seed % 4 == 0:  # rests, repeated waypoints: leading and trailing zero coefficients
        qd[int(rng.integers(0, K + 1))] = 0.0
        qdd[:] = 0.0
        q[1] = q[0]
    times = np.sort(critical_times(JointMotion(t, q, qd, qdd)))
    reference = _one_by_one(JointMotion(t, q, qd, qdd))
    assert times.size == reference.size and times.size > 0
    np.testing.assert_array_equal(times, reference)
