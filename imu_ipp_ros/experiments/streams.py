"""Per-run random streams, shared by every method so that run i of each method is paired.

Each stream is a ``numpy.random.Generator`` seeded by ``SeedSequence(seed, spawn_key=(run, k))``
where ``k`` is the stream's index in :data:`STREAMS`: the key depends only on the study seed, the run
index and the stream name, never on the method, the process or the order in which runs finish.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ExperimentError

__all__ = ["STREAMS", "run_generator"]

STREAMS = ("truth", "imu_noise", "range_noise", "waypoints", "planner", "camera_noise", "map")
"""Stream names: true initial biases and their walk, IMU white noise, range noise, the waypoints of
the GP-vs-min-snap study, the planners' own sampling, and the arm study's pixel noise and
feature-map errors (appended: the earlier streams keep their keys)."""


def run_generator(seed: int, run_index: int, stream: str) -> np.random.Generator:
    """The generator of ``stream`` for run ``run_index`` of a study seeded with ``seed``.

    Raises:
        ExperimentError: on an unknown stream name or a negative seed or run index.
    """
    if stream not in STREAMS:
        raise ExperimentError(f"unknown random stream {stream!r}; valid streams: {list(STREAMS)}")
    if seed < 0 or run_index < 0:
        raise ExperimentError(
            f"seed and run index must be >= 0, got seed={seed}, run_index={run_index}"
        )
    sequence = np.random.SeedSequence(int(seed), spawn_key=(int(run_index), STREAMS.index(stream)))
    return np.random.default_rng(sequence)
