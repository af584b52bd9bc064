"""The shared sampled trajectory type (core.trajectories.trajectory): validation, interpolation, joining."""

from __future__ import annotations

import copy
import dataclasses
import pickle

import numpy as np
import pytest

from imu_ipp_ros.core import so3
from imu_ipp_ros.core.errors import NonFiniteError, RotationError, TimestampError, TrajectoryError
from imu_ipp_ros.core.trajectories.batch import ragged, stacked
from imu_ipp_ros.core.trajectories.trajectory import GRAVITY_W, KinematicState, Trajectory


def _quintic(rng: np.random.Generator) -> np.ndarray:
    """Random quintic coefficients per axis, shape (6, 3): p(t) = Σ c_k t^k."""
    return rng.normal(0, 1, (6, 3))


def _poly(c: np.ndarray, t: np.ndarray, order: int) -> np.ndarray:
    k = np.arange(c.shape[0])
    fall = np.array([np.prod(np.arange(q - order + 1, q + 1)) if q >= order else 0.0 for q in k])
    return (fall * t[:, None] ** np.clip(k - order, 0, None)) @ c


def _constant_rate(t: np.ndarray, omega: np.ndarray, R0: np.ndarray) -> np.ndarray:
    return R0 @ so3.exp(t[:, None] * omega)


def _sampled(t: np.ndarray, c: np.ndarray, omega: np.ndarray, R0: np.ndarray) -> Trajectory:
    return Trajectory(
        t,
        _poly(c, t, 0),
        _poly(c, t, 1),
        _poly(c, t, 2),
        _constant_rate(t, omega, R0),
        np.tile(omega, (t.size, 1)),
    )


def test_interpolation_is_exact_on_quintic_polynomials() -> None:
    """Quintic Hermite evaluation reproduces p, v, a of any quintic between irregular samples."""
    rng = np.random.default_rng(0)
    c = _quintic(rng)
    t = np.sort(rng.uniform(0, 2, 9))
    traj = _sampled(t, c, np.zeros(3), np.eye(3))
    tq = np.sort(rng.uniform(t[0], t[-1], 50))
    out = traj.evaluate(tq)
    for order, name in enumerate(("p", "v", "a")):
        np.testing.assert_allclose(getattr(out, name), _poly(c, tq, order), atol=1e-9)


def test_orientation_interpolation_is_exact_for_a_constant_body_rate() -> None:
    """R(t) = R0 Exp(ω t) with constant ω is reproduced exactly, with ω, between samples."""
    rng = np.random.default_rng(1)
    omega, R0 = np.array([0.4, -0.9, 1.3]), so3.exp(rng.normal(0, 1, 3))
    t = np.linspace(0, 1.5, 7)
    traj = _sampled(t, _quintic(rng), omega, R0)
    tq = np.sort(rng.uniform(0, 1.5, 40))
    out = traj.evaluate(tq)
    np.testing.assert_allclose(out.R, _constant_rate(tq, omega, R0), atol=1e-12)
    np.testing.assert_allclose(out.omega, np.tile(omega, (40, 1)), atol=1e-12)


def test_evaluate_at_the_sample_times_returns_the_samples() -> None:
    """Evaluating at the sample times gives back every field (std linearly interpolated)."""
    rng = np.random.default_rng(2)
    t = np.linspace(0, 1, 5)
    base = _sampled(t, _quintic(rng), np.array([0.1, 0.2, 0.3]), np.eye(3))
    std = rng.uniform(0, 1, (5, 3))
    traj = Trajectory(base.t, base.p, base.v, base.a, base.R, base.omega, p_std=std)
    out = traj.evaluate(t)
    for name in ("p", "v", "a", "R", "omega", "p_std"):
        np.testing.assert_allclose(getattr(out, name), getattr(traj, name), atol=1e-12)
    assert out.v_std is None
    mid = traj.evaluate([0.125])
    assert mid.p_std is not None
    np.testing.assert_allclose(mid.p_std[0], 0.5 * (std[0] + std[1]), atol=1e-12)


def test_resample_gives_a_uniform_grid_and_keeps_the_end_sample() -> None:
    """resample(r) samples at t0 + k/r and appends t_end when it is off the grid."""
    rng = np.random.default_rng(3)
    c = _quintic(rng)
    traj = _sampled(np.array([0.0, 0.33, 1.03]), c, np.zeros(3), np.eye(3))
    out = traj.resample(10.0)
    np.testing.assert_allclose(out.t[:-1], np.arange(11) / 10.0, atol=1e-12)
    assert out.t[-1] == pytest.approx(1.03)
    np.testing.assert_allclose(out.p, _poly(c, out.t, 0), atol=1e-9)
    with pytest.raises(TrajectoryError, match="rate_hz must be > 0, got 0"):
        traj.resample(0)


def test_concatenate_keeps_each_joint_sample_once_and_rejects_gaps() -> None:
    """Joined segments share their joint sample; a segment that does not follow is an error."""
    rng = np.random.default_rng(4)
    c = _quintic(rng)
    a = _sampled(np.linspace(0, 1, 5), c, np.zeros(3), np.eye(3))
    b = _sampled(np.linspace(1, 2, 3), c, np.zeros(3), np.eye(3))
    whole = Trajectory.concatenate([a, b])
    np.testing.assert_allclose(whole.t, np.concatenate([a.t, b.t[1:]]))
    np.testing.assert_allclose(whole.p, _poly(c, whole.t, 0), atol=1e-12)
    late = b.shifted(0.5)
    with pytest.raises(TrajectoryError, match=r"starting at 1.5 s does not follow .* ends at 1 s"):
        Trajectory.concatenate([a, late])
    with pytest.raises(TrajectoryError, match="needs at least one trajectory"):
        Trajectory.concatenate([])


def test_trajectory_is_immutable_and_copies_its_inputs() -> None:
    """Fields cannot be reassigned or written, and later changes to the inputs do not leak in."""
    p = np.zeros((3, 3))
    traj = Trajectory.stationary([0.0, 1.0, 2.0], [1.0, 2.0, 3.0])
    traj2 = Trajectory(traj.t, p, p, p, traj.R, p)
    p[0, 0] = 5.0
    assert traj2.p[0, 0] == 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        traj.p = p  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        traj.p[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        traj.R[0, 0, 0] = 1.0


def test_invalid_trajectories_are_rejected_with_messages_naming_the_problem() -> None:
    """Non-increasing times, NaN, wrong shapes, non-rotations, out-of-range evaluation."""
    t = np.array([0.0, 0.5, 1.0])
    z, R = np.zeros((3, 3)), np.tile(np.eye(3), (3, 1, 1))
    with pytest.raises(
        TimestampError, match=r"strictly increasing: t\[1\] = 0.5 s, t\[2\] = 0.5 s"
    ):
        Trajectory([0.0, 0.5, 0.5], z, z, z, R, z)
    with pytest.raises(TrajectoryError, match="at least one sample"):
        Trajectory([], z[:0], z[:0], z[:0], R[:0], z[:0])
    with pytest.raises(NonFiniteError, match="trajectory times contain NaN"):
        Trajectory([0.0, np.nan, 1.0], z, z, z, R, z)
    bad = z.copy()
    bad[2, 1] = np.inf
    with pytest.raises(NonFiniteError, match="v has a NaN or inf at sample 2"):
        Trajectory(t, z, bad, z, R, z)
    with pytest.raises(TrajectoryError, match=r"omega must have shape \(3, 3\), got \(2, 3\)"):
        Trajectory(t, z, z, z, R, z[:2])
    with pytest.raises(RotationError, match=r"R\[1\] is not a rotation"):
        Trajectory(t, z, z, z, R * np.array([1, 2, 1])[:, None, None], z)
    traj = Trajectory(t, z, z, z, R, z)
    with pytest.raises(
        TrajectoryError, match=r"times \[0.5, 1.5\] s leave the trajectory's \[0, 1\] s"
    ):
        traj.evaluate([0.5, 1.5])
    with pytest.raises(NonFiniteError, match="evaluate\\(\\) times contain NaN"):
        traj.evaluate([np.nan])


def test_batch_equals_individual_construction_and_names_the_bad_segment() -> None:
    """stacked builds the same trajectories as the constructor; errors name the segment."""
    rng = np.random.default_rng(5)
    B, n = 4, 6
    t = np.cumsum(rng.uniform(0.1, 0.2, (B, n)), axis=1)
    p, v, a, w = (rng.normal(size=(B, n, 3)) for _ in range(4))
    R = so3.exp(rng.normal(size=(B, n, 3)))
    out = stacked(t, p, v, a, R, w, p_std=np.abs(p))
    for b in range(B):
        ref = Trajectory(t[b], p[b], v[b], a[b], R[b], w[b], p_std=np.abs(p[b]))
        for name in ("t", "p", "v", "a", "R", "omega", "p_std"):
            np.testing.assert_array_equal(getattr(out[b], name), getattr(ref, name))
        assert out[b].v_std is None
        assert not out[b].p.flags.writeable
    t_bad = t.copy()
    t_bad[2, 3] = t_bad[2, 2]
    with pytest.raises(TimestampError, match=r"segment 2 has t\[2\] = .* t\[3\] = "):
        stacked(t_bad, p, v, a, R, w)
    p_bad = p.copy()
    p_bad[3, 1, 0] = np.nan
    with pytest.raises(NonFiniteError, match="p has a NaN or inf at segment 3, sample 1"):
        stacked(t, p_bad, v, a, R, w)
    with pytest.raises(TrajectoryError, match=r"a must have shape \(4, 6, 3\)"):
        stacked(t, p, v, a[:, :2], R, w)


def test_ragged_equals_individual_construction_and_names_the_bad_segment() -> None:
    """ragged splits flat samples into segments of different lengths, each equal to the
    constructor's; times may go back across a segment boundary but not inside one."""
    rng = np.random.default_rng(6)
    lengths = [3, 1, 5]
    parts = [np.cumsum(rng.uniform(0.1, 0.2, n)) for n in lengths]  # each restarts near 0
    t = np.concatenate(parts)
    N = t.size
    p, v, a, w = (rng.normal(size=(N, 3)) for _ in range(4))
    R = so3.exp(rng.normal(size=(N, 3)))
    out = ragged(lengths, t, p, v, a, R, w, v_std=np.abs(v))
    lo = 0
    for traj, n in zip(out, lengths, strict=True):
        sl = slice(lo, lo + n)
        ref = Trajectory(t[sl], p[sl], v[sl], a[sl], R[sl], w[sl], v_std=np.abs(v[sl]))
        for name in ("t", "p", "v", "a", "R", "omega", "v_std"):
            np.testing.assert_array_equal(getattr(traj, name), getattr(ref, name))
        assert traj.p_std is None and not traj.R.flags.writeable
        lo += n
    t_bad = t.copy()
    t_bad[6] = t_bad[5]  # segment 2, samples 1 and 2
    with pytest.raises(TimestampError, match=r"segment 2 has t\[1\] = .* t\[2\] = "):
        ragged(lengths, t_bad, p, v, a, R, w)
    w_bad = w.copy()
    w_bad[3, 2] = np.inf
    with pytest.raises(NonFiniteError, match="omega has a NaN or inf at segment 1, sample 0"):
        ragged(lengths, t, p, v, a, R, w_bad)
    with pytest.raises(TrajectoryError, match=r"t must hold sum\(lengths\) = 8 times, got \(9,\)"):
        ragged([3, 1, 4], t, p, v, a, R, w)
    with pytest.raises(TrajectoryError, match="at least one sample"):
        ragged([3, 0, 6], t, p, v, a, R, w)


def test_a_ragged_segment_is_a_trajectory_of_its_own_samples_when_copied_or_shifted() -> None:
    """ragged's segments slice their views on first read: a pickle or copy of one holds only its
    own samples (not the batch's), shifting re-times it without touching the samples, and the
    batch keeps the flat samples with each segment's offset."""
    rng = np.random.default_rng(9)
    lengths = [4, 2, 6]
    t = np.concatenate([np.arange(n) * 0.05 for n in lengths])
    N = t.size
    p, v, a, w = (rng.normal(size=(N, 3)) for _ in range(4))
    R = so3.exp(rng.normal(size=(N, 3)))
    batch = ragged(lengths, t, p, v, a, R, w, a_std=np.abs(a))
    np.testing.assert_array_equal(batch.offsets, [0, 4, 6])
    np.testing.assert_array_equal(batch.samples["p"][batch.offsets[2] :], p[6:])
    segment = batch[2]
    for other in (pickle.loads(pickle.dumps(segment)), copy.copy(segment)):
        for name in ("t", "p", "v", "a", "R", "omega", "a_std"):
            np.testing.assert_array_equal(getattr(other, name), getattr(segment, name))
        assert other.p_std is None and len(other) == 6
    assert len(pickle.dumps(segment)) < len(pickle.dumps(batch[0])) + 8 * 19 * 4  # not the batch
    later = segment.shifted(2.0)
    np.testing.assert_array_equal(later.t, t[6:] + 2.0)
    assert later.R is segment.R and later.final_state.t == t[-1] + 2.0


def test_specific_force_of_a_still_imu_is_minus_gravity_in_the_imu_frame() -> None:
    """At rest the accelerometer reads R_WIᵀ (0 - g) = R_WIᵀ (0, 0, 9.81)."""
    R = so3.exp([0.3, -0.2, 1.0])
    traj = Trajectory.stationary([0.0, 1.0], [0.0, 0.0, 0.0], R)
    np.testing.assert_allclose(traj.specific_force(), np.tile(R.T @ -GRAVITY_W, (2, 1)), atol=1e-12)


def test_states_shift_and_kinematic_state_validation() -> None:
    """state_at / final_state return full states, shifted() moves time only, bad states fail."""
    rng = np.random.default_rng(6)
    traj = _sampled(np.linspace(0, 1, 4), _quintic(rng), np.array([0.0, 0.0, 0.5]), np.eye(3))
    last = traj.final_state
    assert last.t == 1.0
    np.testing.assert_array_equal(last.p, traj.p[-1])
    np.testing.assert_array_equal(last.omega, traj.omega[-1])
    moved = traj.shifted(2.0)
    np.testing.assert_allclose(moved.t, traj.t + 2.0)
    np.testing.assert_array_equal(moved.p, traj.p)
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(NonFiniteError, match="trajectory times contain NaN or inf"):
            traj.shifted(bad)
    with pytest.raises(TimestampError, match=r"strictly increasing: t\[0\] = 1e\+300 s"):
        traj.shifted(1e300)  # rounding merges every sample
    rest = KinematicState.at_rest([1.0, 2.0, 3.0], t=4.0)
    assert rest.t == 4.0 and np.all(rest.v == 0) and np.all(np.eye(3) == rest.R)
    with pytest.raises(TrajectoryError, match=r"p must have shape \(3,\), got \(2,\)"):
        KinematicState.at_rest([1.0, 2.0])
    with pytest.raises(RotationError, match="R is not a rotation"):
        KinematicState.at_rest([1.0, 2.0, 3.0], 2 * np.eye(3))
    with pytest.raises(NonFiniteError, match="t must be finite, got nan"):
        KinematicState.at_rest([1.0, 2.0, 3.0], t=np.nan)
