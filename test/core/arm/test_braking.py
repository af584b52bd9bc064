"""Braking to rest: the waypoints' quintics reproduce the jerk-limited profile exactly, stay
within the acceleration limits, and stop within one ramp of the bang-bang time."""

from __future__ import annotations

import numpy as np
import pytest

from imu_ipp_ros.core.arm.braking import braking_motion
from imu_ipp_ros.core.arm.joint_motion import check_motion
from imu_ipp_ros.core.errors import InputError

A_MAX = np.full(6, 5.0)
BIG = np.full(6, 100.0)


def _profile(v0: np.ndarray, a0: np.ndarray, ramp: float, tau2: float, a_c: np.ndarray):
    """The braking acceleration written out by phase (independent of the module's waypoints)."""

    def acc(t: np.ndarray) -> np.ndarray:
        t = t[:, None]
        up = a0 + (a_c - a0) * t / ramp
        down = a_c * (1 - (t - tau2) / ramp)
        return np.where(t < ramp, up, np.where(t < tau2, a_c, np.where(t < tau2 + ramp, down, 0.0)))

    return acc


@pytest.mark.parametrize("seed", range(5))
def test_braking_follows_the_three_phases_within_the_limits_and_ends_at_rest(seed: int) -> None:
    """Random joint states (speeds up to pi rad/s, accelerations within 80 % of the limit): the
    motion the driver interpolates has the phase-by-phase acceleration of the module docstring
    (integrated here numerically to position and velocity), passes the independent limit check
    and ends at rest; it lasts at most one ramp more than max |v0|/(η a_max)."""
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-1, 1, 6)
    v0 = rng.uniform(-np.pi, np.pi, 6)
    a0 = rng.uniform(-0.8, 0.8, 6) * A_MAX
    ramp, margin = 0.04, 0.98
    m = braking_motion(10.0, q0, v0, a0, A_MAX, ramp=ramp, margin=margin)
    assert m.t[0] == 10.0 and len(m) == 4
    duration = m.t[-1] - m.t[0]
    shortest = float(np.max(np.abs(v0 + a0 * ramp / 2) / (margin * A_MAX)))
    bang_bang = float(np.max(np.abs(v0) / (margin * A_MAX)))
    assert duration <= shortest + ramp + 1e-12
    assert duration <= bang_bang + 2 * ramp  # within a ramp (plus a0's share) of the bang-bang stop
    tau2 = m.t[2] - m.t[0]
    acc = _profile(v0, a0, ramp, tau2, m.qdd[1])
    ts = np.linspace(0.0, duration, 4001)
    a_ref = acc(ts)
    dt = ts[1] - ts[0]
    v_ref = v0 + np.concatenate([np.zeros((1, 6)), np.cumsum((a_ref[1:] + a_ref[:-1]) / 2 * dt, 0)])
    q_ref = q0 + np.concatenate([np.zeros((1, 6)), np.cumsum((v_ref[1:] + v_ref[:-1]) / 2 * dt, 0)])
    q, qd, qdd = m.evaluate(10.0 + ts)
    np.testing.assert_allclose(qdd, a_ref, atol=1e-9)
    np.testing.assert_allclose(qd, v_ref, atol=1e-6)
    np.testing.assert_allclose(q, q_ref, atol=1e-6)
    np.testing.assert_allclose(m.qd[-1], 0.0, atol=1e-12)
    assert check_motion(m, -BIG, BIG, BIG, A_MAX) is None


def test_at_rest_the_stop_holds_and_a_bad_state_is_refused() -> None:
    """A still arm gets a hold at its position; an acceleration beyond the limit is an error
    naming the joint."""
    q0 = np.linspace(0, 1, 6)
    m = braking_motion(3.0, q0, np.zeros(6), np.zeros(6), A_MAX)
    assert len(m) == 2 and np.all(m.q == q0) and not m.qd.any()
    with pytest.raises(InputError, match=r"joint 2 accelerates at 5\.5 rad/s\^2"):
        braking_motion(3.0, q0, np.ones(6), np.array([0, 0, 5.5, 0, 0, 0]), A_MAX)
