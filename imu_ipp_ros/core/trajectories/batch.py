"""Many trajectories at once: built from stacked or end-to-end samples with one validation.

The connectors produce a batch of segments per call (several lengths in one batch); checking
each segment's arrays and rotations on its own dominated a belief RRT*'s connect step.
:func:`ragged` checks every sample of the batch at once (the :class:`~.trajectory.Trajectory`
constructor's checks, vectorized) and hands each segment read-only views; :func:`stacked` is the
equal-length case.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .. import so3
from ..checks import Array
from ..errors import NonFiniteError, TimestampError, TrajectoryError
from .trajectory import Trajectory

__all__ = ["ragged", "stacked"]

_STD_FIELDS = ("p_std", "v_std", "a_std")  # optional: None unless given


def stacked(
    t: ArrayLike,
    p: ArrayLike,
    v: ArrayLike,
    a: ArrayLike,
    R: ArrayLike,
    omega: ArrayLike,
    p_std: ArrayLike | None = None,
    v_std: ArrayLike | None = None,
    a_std: ArrayLike | None = None,
) -> list[Trajectory]:
    """B trajectories of N samples each from stacked arrays: :func:`ragged` with equal lengths.

    Args:
        t: (B, N) times [s]; p, v, a, omega: (B, N, 3); R: (B, N, 3, 3);
            p_std, v_std, a_std: (B, N, 3) or None.

    Raises:
        TrajectoryError, NonFiniteError, TimestampError, RotationError: naming the segment.
    """
    tt = np.asarray(t, dtype=np.float64)
    if tt.ndim != 2 or tt.shape[1] < 1:
        raise TrajectoryError(f"t must have shape (B, N >= 1), got {tt.shape}")
    B, n = tt.shape
    flat: dict[str, Array | None] = {}
    values: dict[str, ArrayLike | None] = {"p": p, "v": v, "a": a, "omega": omega, "R": R}
    values |= {"p_std": p_std, "v_std": v_std, "a_std": a_std}
    for name, value in values.items():
        if value is None:
            flat[name] = None
            continue
        tail = (3, 3) if name == "R" else (3,)
        arr = np.asarray(value, dtype=np.float64)
        if arr.shape != (B, n, *tail):
            raise TrajectoryError(f"{name} must have shape {(B, n, *tail)}, got {arr.shape}")
        flat[name] = arr.reshape(B * n, *tail)
    return ragged(np.full(B, n), tt.reshape(-1), **flat)  # type: ignore[arg-type]


def ragged(
    lengths: ArrayLike,
    t: ArrayLike,
    p: ArrayLike,
    v: ArrayLike,
    a: ArrayLike,
    R: ArrayLike,
    omega: ArrayLike,
    p_std: ArrayLike | None = None,
    v_std: ArrayLike | None = None,
    a_std: ArrayLike | None = None,
) -> list[Trajectory]:
    """Trajectories of different lengths from their samples laid end to end, validated once.

    Segment ``b`` holds samples ``offset_b : offset_b + lengths[b]`` of the flat arrays. The
    constructor's checks (strictly increasing finite times within each segment, shapes,
    finiteness, rotations) run vectorized over all samples at once, so building many short
    segments of several lengths (the connectors' batches) costs one validation instead of one
    per segment; each trajectory holds read-only views of the validated arrays.

    Args:
        lengths: (B,) samples per segment, each ≥ 1.
        t: (N,) times [s], N = sum(lengths); p, v, a, omega: (N, 3); R: (N, 3, 3);
            p_std, v_std, a_std: (N, 3) or None.

    Raises:
        TrajectoryError, NonFiniteError, TimestampError, RotationError: naming the segment.
    """
    sizes = np.asarray(lengths).astype(np.int64, casting="safe").reshape(-1)
    if np.any(sizes < 1):
        raise TrajectoryError(f"every segment needs at least one sample, got lengths {sizes}")
    ends = np.cumsum(sizes)
    starts = ends - sizes
    n = int(ends[-1]) if sizes.size else 0
    owner = np.repeat(np.arange(sizes.size), sizes)

    def where(sample: int) -> str:
        return f"segment {owner[sample]}, sample {sample - starts[owner[sample]]}"

    tt = np.array(t, dtype=np.float64, copy=True).reshape(-1)
    if tt.shape != (n,):
        raise TrajectoryError(f"t must hold sum(lengths) = {n} times, got {tt.shape}")
    if not np.all(np.isfinite(tt)):
        raise NonFiniteError(
            f"trajectory times contain NaN or inf at {where(int(np.argmin(np.isfinite(tt))))}"
        )
    inside = np.ones(max(n - 1, 0), dtype=bool)
    inside[ends[:-1] - 1] = False  # no order across a segment boundary
    bad = inside & (np.diff(tt) <= 0)
    if np.any(bad):
        k = int(np.argmax(bad))
        b, j = owner[k], k - starts[owner[k]]
        raise TimestampError(
            f"trajectory times must be strictly increasing: segment {b} has t[{j}] = "
            f"{tt[k]:.9g} s, t[{j + 1}] = {tt[k + 1]:.9g} s"
        )
    tt.setflags(write=False)
    fields: dict[str, Array] = {"t": tt}
    values: dict[str, ArrayLike | None] = {"p": p, "v": v, "a": a, "omega": omega, "R": R}
    values |= {"p_std": p_std, "v_std": v_std, "a_std": a_std}
    for name, value in values.items():
        if value is None:
            continue
        arr = np.array(value, dtype=np.float64, copy=True)
        tail = (3, 3) if name == "R" else (3,)
        if arr.shape != (n, *tail):
            raise TrajectoryError(f"{name} must have shape {(n, *tail)}, got {arr.shape}")
        if not np.isfinite(arr).all():
            finite = np.isfinite(arr.reshape(n, -1)).all(axis=1)
            raise NonFiniteError(f"{name} has a NaN or inf at {where(int(np.argmin(finite)))}")
        arr.setflags(write=False)
        fields[name] = arr
    so3.check_rotation(fields["R"], "R", tol=1e-6)
    out = []
    absent = dict.fromkeys(_STD_FIELDS)
    for lo, hi in zip(starts.tolist(), ends.tolist(), strict=True):
        # The frozen dataclass's fields set at once through its __dict__ (checked above; one call
        # instead of nine object.__setattr__, the largest cost of a connect batch).
        traj = object.__new__(Trajectory)
        traj.__dict__.update(absent)
        traj.__dict__.update({name: arr[lo:hi] for name, arr in fields.items()})
        out.append(traj)
    return out
