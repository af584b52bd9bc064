"""``imu-ipp bench plan`` progress: the RRT* reports its node count as the tree grows."""

from __future__ import annotations

import io
import itertools

from imu_ipp_ros.experiments.bench import NodeProgress, run_plan


def test_progress_sees_the_tree_grow_to_its_final_size() -> None:
    """The callback's counts start at the root, never decrease and end at the planned tree's
    node count; the bar on a stream shows the total reached."""
    counts: list[int] = []
    result = run_plan("rrt_star", 40, 0, progress=counts.append)
    assert counts[0] == 1 and counts[-1] == result.stats.nodes
    assert all(b >= a for a, b in itertools.pairwise(counts))
    assert len(counts) > 3  # one call per batch, so a 40-node tree gives several
    stream = io.StringIO()
    bar = NodeProgress(40, file=stream)
    for n in counts:
        bar(n)
    bar.close()
    assert f"{result.stats.nodes}/40" in stream.getvalue() and "RRT*" in stream.getvalue()
