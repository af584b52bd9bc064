"""Many trajectories at once: built from stacked or end-to-end samples with one validation.

The connectors produce a batch of segments per call (several lengths in one batch); checking
each segment's arrays and rotations on its own dominated a belief RRT*'s connect step.
:func:`ragged` checks every sample of the batch at once (the :class:`~.trajectory.Trajectory`
constructor's checks, vectorized) and hands each segment read-only views; :func:`stacked` is the
equal-length case. Both return a :class:`TrajectoryBatch`, which keeps the validated samples laid
end to end, so that a consumer of the whole batch (the covariance forecast) reads them as they are
instead of concatenating the segments again.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import so3
from ..checks import Array
from ..errors import NonFiniteError, TimestampError, TrajectoryError
from .trajectory import Trajectory

__all__ = ["TrajectoryBatch", "ragged", "stacked"]

_STD_FIELDS = ("p_std", "v_std", "a_std")  # optional: None unless given
_FIELDS = ("t", "p", "v", "a", "R", "omega", *_STD_FIELDS)


class _View:
    """A :class:`_Segment` field: its rows of the batch's samples, sliced on first read and then
    kept in the instance (a non-data descriptor, so the instance's value shadows it)."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, segment: Any, owner: type | None = None) -> Any:
        if segment is None:
            return self
        state = segment.__dict__
        samples = state["_samples"]
        value = samples[self.name][state["_lo"] : state["_hi"]] if self.name in samples else None
        state[self.name] = value
        return value


class _Segment(Trajectory):
    """A segment built by :func:`ragged`: a :class:`~.trajectory.Trajectory` whose arrays are
    views of the batch's validated samples, each sliced on its first read. Slicing nine views per
    segment was most of a connect batch's cost, and most of a planner's candidate edges are scored
    from the batch's samples and never read one by one."""

    t = _View()
    p = _View()
    v = _View()
    a = _View()
    R = _View()
    omega = _View()
    p_std = _View()
    v_std = _View()
    a_std = _View()

    def __getstate__(self) -> dict[str, Any]:
        # A copy or pickle holds the segment's own arrays, not the whole batch.
        return {name: getattr(self, name) for name in _FIELDS}


class TrajectoryBatch(tuple[Trajectory, ...]):
    """Trajectories that view one set of samples laid end to end (built by :func:`ragged`).

    A tuple of the segments (immutable, so the samples always match them), plus:

    Attributes:
        samples: the read-only flat arrays ``t`` (N,), ``p``, ``v``, ``a``, ``omega`` (N, 3) and
            ``R`` (N, 3, 3) (and the stds when given); segment ``b`` holds rows
            ``offsets[b] : offsets[b] + lengths[b]``.
        lengths: (B,) samples per segment.
        offsets: (B,) first row of each segment.
    """

    samples: dict[str, Array]
    lengths: NDArray[np.int64]
    offsets: NDArray[np.int64]

    def __new__(
        cls,
        trajectories: list[Trajectory],
        samples: dict[str, Array],
        lengths: NDArray[np.int64],
        offsets: NDArray[np.int64],
    ) -> TrajectoryBatch:
        batch = super().__new__(cls, trajectories)
        batch.samples, batch.lengths, batch.offsets = samples, lengths, offsets
        return batch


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
) -> TrajectoryBatch:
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
) -> TrajectoryBatch:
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
    out: list[Trajectory] = []
    for lo, hi in zip(starts.tolist(), ends.tolist(), strict=True):
        segment = object.__new__(_Segment)  # checked above: no __init__
        segment.__dict__.update(_samples=fields, _lo=lo, _hi=hi)
        out.append(segment)
    sizes.setflags(write=False)
    starts.setflags(write=False)
    return TrajectoryBatch(out, fields, sizes, starts)
