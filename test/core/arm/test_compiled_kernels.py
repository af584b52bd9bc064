"""The validator's compiled kernels give bit for bit what the NumPy formulas they replace give
(``quintic_hermite``, ``np.gradient``, ``wrap_angle`` on arrays), so no verdict depends on which
one ran; and the spline they evaluate is the quintic through the samples."""

from __future__ import annotations

import numpy as np

from imu_ipp_ros.core.arm.joint_rates import _gradient_kernel
from imu_ipp_ros.core.arm.spline_kernels import collision_checkpoints, quintic_at, spline_limits
from imu_ipp_ros.core.arm.ur_ik import _wrap_valid, wrap_angle
from imu_ipp_ros.core.trajectories.hermite import quintic_hermite


def test_quintic_at_is_quintic_hermite_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    x0, v0, a0, x1, v1, a1 = rng.normal(size=(6, 5000)) * rng.uniform(0.1, 10.0, (6, 1))
    h = rng.uniform(1e-3, 2.0, 5000)
    tau = rng.uniform(0.0, 1.0, 5000) * h
    expected = quintic_hermite(x0, v0, a0, x1, v1, a1, h, tau)
    got = np.array(
        [quintic_at(*args) for args in zip(x0, v0, a0, x1, v1, a1, h, tau, strict=True)]
    ).T
    for g, e in zip(got, expected, strict=True):
        assert np.array_equal(g, e)


def test_spline_points_reproduce_a_quintic_and_its_peak_rates() -> None:
    """Through exact (q, qdot, qddot) samples of a quintic, the spline points equal it; the peak
    ratios are the largest |qdot| / v_max and |qddot| / a_max over knots and points."""
    rng = np.random.default_rng(5)
    c = rng.normal(size=(6, 2))
    t = np.array([0.0, 0.3, 0.55, 1.0])

    def poly(x: np.ndarray, d: int) -> np.ndarray:
        return np.stack([np.polyval(np.polyder(c[:, j], d), x) for j in range(2)], axis=-1)

    S = 5
    starts, lengths = np.array([0]), np.array([len(t)])
    lim = np.full(2, np.inf)
    v_max, a_max = np.array([1.0, 2.0]), np.array([3.0, 4.0])
    xs, out, rv, ra = spline_limits(
        poly(t, 0), poly(t, 1), poly(t, 2), t, starts, lengths, S, -lim, lim, v_max, a_max
    )
    s = np.arange(1, S + 1) / (S + 1)
    times = t[:-1, None] + s[None, :] * np.diff(t)[:, None]
    np.testing.assert_allclose(xs, poly(times, 0), atol=1e-12)
    assert out[0] == len(t) - 1  # no interval leaves infinite limits
    every = np.concatenate([t, times.ravel()])
    np.testing.assert_allclose(rv[0], (np.abs(poly(every, 1)) / v_max).max(), rtol=1e-9)
    np.testing.assert_allclose(ra[0], (np.abs(poly(every, 2)) / a_max).max(), rtol=1e-9)
    # Limits that the polynomial crosses only between samples are caught in that interval.
    inside = np.abs(poly(t, 0)).max(axis=0)
    crossing = np.flatnonzero((np.abs(xs) > inside).any(axis=(1, 2)))
    _, out, _, _ = spline_limits(
        poly(t, 0), poly(t, 1), poly(t, 2), t, starts, lengths, S, -inside, inside, v_max, a_max
    )
    assert out[0] == (crossing[0] if len(crossing) else len(t) - 1)


def test_checkpoints_keep_every_sample_and_bound_the_joint_step() -> None:
    """Every sample is a checkpoint, in order, and consecutive checkpoints of an edge are at most
    about the step apart along the spline (here a straight, evenly timed joint motion)."""
    t = np.linspace(0.0, 1.0, 6)
    Q = np.outer(t, np.arange(1.0, 7.0))  # joint j moves j + 1 rad in all
    qd, qdd = np.tile(np.arange(1.0, 7.0), (6, 1)), np.zeros((6, 6))
    starts, lengths = np.array([0, 3]), np.array([3, 3])  # two edges of three samples
    lim = np.full(6, np.inf)
    xs, *_ = spline_limits(Q, qd, qdd, t, starts, lengths, 4, -lim, lim, lim, lim)
    points, index, first = collision_checkpoints(Q, qd, qdd, t, xs, starts, lengths, 0.25)
    assert first.tolist() == [0, len(points) // 2]
    for e in range(2):
        run = points[first[e] : (first[1] if e == 0 else len(points))]
        assert np.abs(np.diff(run, axis=0)).max() <= 0.25 + 1e-12
        samples = [np.flatnonzero((run == Q[starts[e] + i]).all(axis=1)) for i in range(3)]
        assert (
            all(len(s) == 1 for s in samples)
            and samples[0][0] == 0
            and samples[2][0] == len(run) - 1
        )
    # The most moving joint travels 6 * 0.2 = 1.2 rad per interval: ceil(1.2 / 0.25) - 1 = 4 inner.
    assert len(points) == 2 * (3 + 2 * 4)
    assert index[: 3 + 2 * 4].tolist() == [0] * 5 + [1] * 5 + [2]


def test_gradient_kernel_is_np_gradient_bit_for_bit() -> None:
    """Per edge, uniform (exactly: steps of 1/8 s) and uneven steps, two samples and one."""
    rng = np.random.default_rng(7)
    lengths = np.array([21, 2, 7, 1, 3, 12])
    ts, ws = [], []
    for e, n in enumerate(lengths):
        step = np.full(n, 0.125) if e % 2 == 0 else rng.uniform(0.01, 0.1, n)
        ts.append(10.0 * e + np.cumsum(step))
        assert n < 3 or (np.ptp(np.diff(ts[-1])) == 0.0) == (e % 2 == 0)
        ws.append(rng.normal(size=(n, 3)))
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    got = _gradient_kernel(np.concatenate(ws), np.concatenate(ts), starts, lengths)
    for a, n, t, w in zip(starts, lengths, ts, ws, strict=True):
        if n >= 3:
            expected = np.gradient(w, t, axis=0, edge_order=2)
        elif n == 2:
            expected = np.repeat((w[1:] - w[:1]) / (t[1] - t[0]), 2, axis=0)
        else:
            expected = np.zeros_like(w)
        assert np.array_equal(got[a : a + n], expected)


def test_wrapped_branches_are_wrap_angle_bit_for_bit() -> None:
    """The IK's one-pass wrap of its branches equals ``np.where(valid, wrap_angle(q), nan)``,
    including angles at multiples of pi and near zero."""
    rng = np.random.default_rng(0)
    q = rng.uniform(-20.0, 20.0, (3000, 8, 6))
    q[::7] = rng.uniform(-1e-12, 1e-12, q[::7].shape)
    q[1::11] = np.pi * rng.integers(-5, 5, q[1::11].shape)
    valid = rng.random((3000, 8)) > 0.2
    expected = np.where(valid[..., None], wrap_angle(q), np.nan)
    got = _wrap_valid(q.copy(), valid)
    assert np.array_equal(got, expected, equal_nan=True)
    assert np.array_equal(np.signbit(got), np.signbit(expected))
