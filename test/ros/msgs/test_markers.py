"""ros.msgs.markers: the planner's tree as RViz markers."""

from __future__ import annotations

import numpy as np
import pytest
from visualization_msgs.msg import Marker

from imu_ipp_ros.core.errors import InputError
from imu_ipp_ros.ros import msgs


def test_tree_markers_hold_one_segment_per_edge_and_the_branch_in_order() -> None:
    """A tree root -> 1 -> 2 plus root -> 3: the LINE_LIST holds the three (parent, child) pairs,
    the LINE_STRIP the branch's points in order, both stamped in the given frame."""
    p = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    parent = np.array([-1, 0, 1, 0])
    tree, branch = msgs.tree_to_markers(p, parent, p[[0, 1, 2]], "base_link", 2.5).markers
    assert (tree.ns, tree.id, tree.type) == ("tree", 0, Marker.LINE_LIST)
    assert (branch.ns, branch.id, branch.type) == ("branch", 1, Marker.LINE_STRIP)
    segments = np.array([[q.x, q.y, q.z] for q in tree.points]).reshape(-1, 2, 3)
    expected = {(tuple(p[parent[c]]), tuple(p[c])) for c in (1, 2, 3)}
    assert {(tuple(a), tuple(b)) for a, b in segments} == expected and len(segments) == 3
    np.testing.assert_array_equal([[q.x, q.y, q.z] for q in branch.points], p[[0, 1, 2]])
    for m in (tree, branch):
        assert m.header.frame_id == "base_link" and msgs.time_to_sec(m.header.stamp) == 2.5
        assert m.action == Marker.ADD and m.color.a == 1.0


def test_tree_markers_refuse_parents_out_of_range_and_flat_positions() -> None:
    """A parent index beyond the nodes, or positions that are not (n, 3), are named."""
    p = np.zeros((3, 3))
    with pytest.raises(InputError, match=r"tree parents must be 3 indices < 3"):
        msgs.tree_to_markers(p, [-1, 0, 3], p, "base_link")
    with pytest.raises(InputError, match=r"tree positions must have shape \(n, 3\)"):
        msgs.tree_to_markers(np.zeros(6), [-1, 0], p, "base_link")
