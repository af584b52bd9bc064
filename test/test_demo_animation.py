"""The demo animation: inputs read back from a reference-written MCAP, a tiny GIF rendered."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.writer import Writer
from PIL import Image, ImageChops
from rosbags.typesys import Stores, get_typestore

from imu_ipp_ros.core.arm.config import JOINT_NAMES
from imu_ipp_ros.core.arm.frame_tree import FrameTree
from imu_ipp_ros.core.arm.ur5 import UR5
from imu_ipp_ros.core.errors import InputError
from imu_ipp_ros.demo_animation import (
    ARM_CHAIN,
    AnimationInputs,
    PlannerTree,
    animation_inputs,
    read_joint_states_at,
    read_tree_markers,
    render_gif,
)

STORE = get_typestore(Stores.ROS2_JAZZY)


def _msgdef(type_name: str) -> str:
    return str(STORE.generate_msgdef(type_name, ros_version=2)[0])


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """11 joint states at 0.0, 0.1, ..., 1.0 s (q_k = 0.01 k (1..6), joints listed in reverse),
    and two planner trees at 0.3 s and 0.8 s, written with the mcap_ros2 reference writer."""
    path = tmp_path_factory.mktemp("anim") / "rec.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        js = writer.register_msgdef(
            "sensor_msgs/msg/JointState", _msgdef("sensor_msgs/msg/JointState")
        )
        arr = writer.register_msgdef(
            "visualization_msgs/msg/MarkerArray", _msgdef("visualization_msgs/msg/MarkerArray")
        )
        for k in range(11):
            q = 0.01 * k * np.arange(1, 7)
            msg = {"name": list(JOINT_NAMES[::-1]), "position": q[::-1].tolist()}
            writer.write_message("/joint_states", js, msg, log_time=k * 100_000_000)
        for k, t in enumerate((0.3, 0.8)):
            pts = [{"x": float(k), "y": 0.0, "z": 0.0}, {"x": 1.0, "y": 2.0, "z": 3.0 + k}]
            markers = [
                {"ns": "tree", "id": 0, "type": 5, "points": pts},
                {"ns": "branch", "id": 1, "type": 4, "points": pts[:1]},
            ]
            writer.write_message("/planner/tree", arr, {"markers": markers}, log_time=int(t * 1e9))
        writer.finish()
    return path


def test_joint_states_are_the_last_at_or_before_each_time(recording: Path) -> None:
    """Before the first: the first; on a stamp: that one; between: the earlier; after the
    last: the last. Returned in UR joint order."""
    Q = read_joint_states_at(recording, np.array([-1.0, 0.05, 0.1, 0.55, 5.0]))
    np.testing.assert_allclose(Q, 0.01 * np.array([0, 0, 1, 5, 10])[:, None] * np.arange(1, 7))


def test_trees_are_read_with_their_edges_and_branch(recording: Path) -> None:
    """Each MarkerArray is one tree at its log time: LINE_LIST pairs as edges, the branch."""
    trees = read_tree_markers(recording)
    assert [t.t for t in trees] == pytest.approx([0.3, 0.8], abs=1e-9)
    np.testing.assert_array_equal(trees[1].edges, [[[1.0, 0, 0], [1.0, 2.0, 4.0]]])
    np.testing.assert_array_equal(trees[0].branch, [[0.0, 0, 0]])


def test_a_tiny_gif_has_every_frame_moving_and_stays_small(recording: Path, tmp_path: Path) -> None:
    """Inputs from the recording and a synthetic series (6 frames): the arm drawn at each frame is
    the FK of the recorded joints; the GIF has 6 frames of the asked size and timing, loops, the
    frames differ (the arm moves, the curves grow), and it is far below 5 MB."""
    tree = FrameTree(UR5())
    t = np.linspace(0.0, 1.0, 50)
    series = {
        "t_cov": t,
        "bias_trace": 0.03 * np.exp(-3 * t),
        "position_std": np.outer(np.exp(-t), [0.01, 0.012, 0.008]),
        "t_truth": t,
        "p_truth": np.c_[0.4 + 0.1 * t, 0.1 * np.sin(6 * t), 0.3 + 0.0 * t],
    }
    data = animation_inputs(recording, series, tree, frames=6)
    Q = read_joint_states_at(recording, data.t_frames)
    for k, q in enumerate(Q):
        np.testing.assert_allclose(data.links[k], tree.poses(q, ARM_CHAIN)[:, :3, 3])
    out = render_gif(data, tmp_path / "tiny.gif", fps=5.0, size_px=(240, 120))
    assert out.stat().st_size < 5e6
    with Image.open(out) as gif:
        assert (gif.n_frames, gif.size) == (6, (240, 120))
        assert gif.info["loop"] == 0 and gif.info["duration"] == 200
        frames = []
        for k in range(gif.n_frames):
            gif.seek(k)
            frames.append(gif.convert("RGB"))
    for a, b in itertools.pairwise(frames):
        assert ImageChops.difference(a, b).getbbox() is not None


def test_bad_animation_inputs_are_refused(tmp_path: Path) -> None:
    """Non-increasing frame times, mismatched shapes and a non-positive fps name the problem."""
    one = np.zeros((1, len(ARM_CHAIN), 3))
    kw = {
        "t_path": np.zeros(1),
        "p_path": np.zeros((1, 3)),
        "trees": (PlannerTree(0.0, np.zeros((0, 2, 3)), np.zeros((0, 3))),),
        "t_cov": np.zeros(2),
        "bias_trace": np.ones(2),
        "position_std": np.ones((2, 3)),
    }
    with pytest.raises(InputError, match="t_frames must be 2 >= 1 increasing times"):
        AnimationInputs(np.array([1.0, 1.0]), np.zeros((2, 9, 3)), **kw)  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"position_std must have shape \(2, 3\)"):
        AnimationInputs(np.zeros(1), one, **{**kw, "position_std": np.ones(2)})  # type: ignore[arg-type]
    data = AnimationInputs(np.zeros(1), one, **kw)  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"fps must be > 0, got 0\.0"):
        render_gif(data, tmp_path / "x.gif", fps=0.0)
