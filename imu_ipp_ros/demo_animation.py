"""``demo.gif``: the closed-loop demo as an animation, from its recording.

Each frame shows, at one simulated time, the UR5 as the polyline of its link origins from forward
kinematics of the recorded joint state, the IMU path so far, the planner's latest tree (faint, its
chosen branch in green), and beside it ``tr(P_b)`` and the position standard deviation up to that
time. Frames are rendered with matplotlib (Agg) onto reused artists and written with Pillow, each
frame mapped without dithering onto one palette (flat plot colours stay flat, so Pillow's frame
differencing keeps the file small). Axes and labels are drawn once; each frame redraws only what
moves (blitting), so a minute of demo renders in a few seconds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .core.arm.frame_tree import FrameTree
from .core.checks import Array
from .core.errors import InputError
from .ros import topics

__all__ = [
    "ARM_CHAIN",
    "AnimationInputs",
    "PlannerTree",
    "animation_inputs",
    "read_joint_states_at",
    "read_tree_markers",
    "render_gif",
    "write_demo_gif",
]

ARM_CHAIN = (
    "base_link",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
    "tool0",
    "imu",
)
"""Frames whose origins, joined in this order, draw the arm."""

# Two frames per simulated second played at 12 fps: the arm's 5-12 s stretches move smoothly
# enough and a minute of demo is a 10 s loop; capped so long runs still render in seconds.
DEMO_FRAMES_PER_S = 2.0
DEMO_MAX_FRAMES = 150
DEMO_FPS = 12.0
# GIF palette: the plots' flat colours and enough shades for their anti-aliased edges.
_COLOURS = 192


@dataclasses.dataclass(frozen=True)
class PlannerTree:
    """One published planning tree.

    Attributes:
        t: Publication time [s].
        edges: Segments ``(E, 2, 3)`` [m].
        branch: The chosen branch ``(B, 3)`` [m].
    """

    t: float
    edges: Array
    branch: Array


@dataclasses.dataclass(frozen=True)
class AnimationInputs:
    """What :func:`render_gif` draws.

    Attributes:
        t_frames: Simulated time of each frame (F,) [s], increasing.
        links: Origins of :data:`ARM_CHAIN` at each frame (F, L, 3) [m].
        t_path: IMU path times (M,) [s]; ``p_path`` (M, 3) positions [m].
        trees: Planner trees in publication order.
        t_cov: Covariance times (N,) [s]; ``bias_trace`` (N,) ``tr(P_b)``
            [(m/s^2)^2 + (rad/s)^2]; ``position_std`` (N, 3) [m].
    """

    t_frames: Array
    links: Array
    t_path: Array
    p_path: Array
    trees: tuple[PlannerTree, ...]
    t_cov: Array
    bias_trace: Array
    position_std: Array

    def __post_init__(self) -> None:
        F = self.t_frames.shape[0]
        if F < 1 or np.any(np.diff(self.t_frames) <= 0):
            raise InputError(f"t_frames must be {F} >= 1 increasing times, got {self.t_frames}")
        if self.links.ndim != 3 or self.links.shape[0] != F or self.links.shape[2] != 3:
            raise InputError(f"links must have shape ({F}, L, 3), got {self.links.shape}")
        n, m = self.t_cov.shape[0], self.t_path.shape[0]
        for name, value, shape in (
            ("p_path", self.p_path, (m, 3)),
            ("bias_trace", self.bias_trace, (n,)),
            ("position_std", self.position_std, (n, 3)),
        ):
            if value.shape != shape:
                raise InputError(f"{name} must have shape {shape}, got {value.shape}")


def read_tree_markers(mcap: Path) -> tuple[PlannerTree, ...]:
    """The planner's trees recorded on ``/planner/tree`` (markers ``tree`` and ``branch``)."""
    from .ros.bag import BagReader, decode

    out = []
    with BagReader(mcap) as bag:
        for m in bag.messages([topics.PLANNER_TREE]):
            markers = {mk.ns: mk for mk in decode(m).markers}
            pts = {
                ns: np.array([[p.x, p.y, p.z] for p in mk.points]).reshape(-1, 3)
                for ns, mk in markers.items()
            }
            edges = pts.get("tree", np.zeros((0, 3)))
            out.append(
                PlannerTree(
                    m.log_time_ns * 1e-9,
                    edges.reshape(-1, 2, 3),
                    pts.get("branch", np.zeros((0, 3))),
                )
            )
    return tuple(out)


def read_joint_states_at(mcap: Path, t: Array) -> Array:
    """The recorded joint angles (len(t), 6) [rad], UR joint order, at each time ``t`` [s].

    Each time gets the last joint state logged at or before it (the first one before the first);
    only those messages are decoded.
    """
    from .ros.bag import BagMessage, BagReader

    out = np.full((len(t), 6), np.nan)
    k, prev = 0, None
    with BagReader(mcap) as bag:
        for m in bag.messages([topics.JOINT_STATES]):
            while k < len(t) and m.log_time_ns * 1e-9 > t[k]:
                out[k] = _ur_joints(prev or m)
                k += 1
            if k == len(t):
                break
            prev = m
    last: BagMessage | None = prev
    if k < len(t) and last is not None:
        out[k:] = _ur_joints(last)
    if np.isnan(out).any():
        raise InputError(f"{mcap} has no {topics.JOINT_STATES} to animate")
    return out


def _ur_joints(m: Any) -> Array:
    from .core.arm.config import JOINT_NAMES
    from .ros.bag import decode

    msg = decode(m)
    names = list(msg.name)
    return np.asarray(msg.position, dtype=np.float64)[[names.index(n) for n in JOINT_NAMES]]


def animation_inputs(
    mcap: Path, series: dict[str, Array], tree: FrameTree, frames: int
) -> AnimationInputs:
    """Everything :func:`render_gif` needs, from the recording and its :func:`read_series`.

    Args:
        mcap: The demo recording.
        series: ``demo.read_series(mcap)``.
        tree: The arm's frame tree (FK of the recorded joint states).
        frames: Number of frames, evenly spaced over the covariance's time span.
    """
    t_cov = series["t_cov"]
    if frames < 1 or t_cov.size < 2:
        raise InputError(f"need frames >= 1 and two estimates, got {frames}, {t_cov.size}")
    t_frames = np.linspace(t_cov[0], t_cov[-1], frames)
    Q = read_joint_states_at(mcap, t_frames)
    links = np.array([tree.poses(q, ARM_CHAIN)[:, :3, 3] for q in Q])
    return AnimationInputs(
        t_frames,
        links,
        series["t_truth"],
        series["p_truth"],
        read_tree_markers(mcap),
        t_cov,
        series["bias_trace"],
        series["position_std"],
    )


def _limits(points: Sequence[Array]) -> tuple[Array, Array]:
    """A cube around all points, so the 3-D axes keep equal scales."""
    allp = np.concatenate([p.reshape(-1, 3) for p in points if p.size])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 * 1.05 + 1e-3
    return centre - half, centre + half


def render_gif(
    data: AnimationInputs, path: Path, *, fps: float = 10.0, size_px: tuple[int, int] = (720, 360)
) -> Path:
    """Render the animation to ``path`` (a GIF looping forever); returns ``path``.

    Args:
        data: What to draw.
        path: The ``.gif`` to write.
        fps: Frames per second of the GIF.
        size_px: Width and height [px].
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Line3DCollection
    from PIL import Image

    if not (np.isfinite(fps) and fps > 0):
        raise InputError(f"fps must be > 0, got {fps!r}")
    dpi = 80
    fig = plt.figure(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi)
    ax3: Any = fig.add_axes((0.0, 0.0, 0.5, 1.0), projection="3d")  # an Axes3D
    ax_b = fig.add_axes((0.6, 0.57, 0.37, 0.36))
    ax_p = fig.add_axes((0.6, 0.12, 0.37, 0.36), sharex=ax_b)
    lo, hi = _limits([data.links, data.p_path, *(t.edges for t in data.trees)])
    ax3.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]))
    ax3.set_box_aspect((1, 1, 1))
    ax3.set_xlabel("x [m]", fontsize=7, labelpad=-8)
    ax3.set_ylabel("y [m]", fontsize=7, labelpad=-8)
    ax3.set_zlabel("z [m]", fontsize=7, labelpad=-8)
    ax3.tick_params(labelsize=6, pad=-3)
    ax3.view_init(elev=25, azim=-60)
    tree_lines = Line3DCollection([], colors="0.55", linewidths=0.5, alpha=0.35)
    ax3.add_collection3d(tree_lines, autolim=False)
    (branch,) = ax3.plot([], [], [], color="tab:green", lw=1.0, alpha=0.7)
    (imu_path,) = ax3.plot([], [], [], color="tab:blue", lw=1.2)
    (arm,) = ax3.plot([], [], [], "o-", color="0.2", lw=3.0, ms=3.5, mfc="tab:orange")
    # The time is shown by the plots' cursor: redrawing a text every frame costs more than the rest.
    fig.text(0.02, 0.95, "UR5 closed loop (base_link)", fontsize=9)

    t_end = float(max(data.t_frames[-1], data.t_cov[-1] if data.t_cov.size else 0.0))
    t0 = float(min(data.t_frames[0], data.t_cov[0] if data.t_cov.size else data.t_frames[0]))
    ax_b.set_yscale("log")
    positive = data.bias_trace[data.bias_trace > 0]
    if positive.size:
        ax_b.set_ylim(positive.min() / 2, positive.max() * 2)
    ax_b.set_xlim(t0, t_end)
    (bias_line,) = ax_b.plot([], [], color="tab:red", lw=1.2)
    ax_b.set_title("bias uncertainty tr(P_b)", fontsize=8)
    std_mm = data.position_std * 1e3
    ax_p.set_ylim(0, max(float(std_mm.max()) * 1.1, 1e-3) if std_mm.size else 1.0)
    std_lines = [ax_p.plot([], [], lw=1.0, label=f"σ_{a}")[0] for a in "xyz"]
    ax_p.set_title("position std [mm]", fontsize=8)
    ax_p.set_xlabel("simulated time [s]", fontsize=7)
    ax_p.legend(fontsize=6, loc="upper right", ncol=3)
    for ax in (ax_b, ax_p):
        ax.tick_params(labelsize=6)
        ax.grid(alpha=0.3)
    cursors = [ax.axvline(t0, color="0.5", lw=0.8) for ax in (ax_b, ax_p)]
    moving = [tree_lines, branch, imu_path, arm, bias_line, *std_lines, *cursors]
    # Blitting: axes, ticks and labels (most of the drawing time) are drawn once; each frame
    # restores that background and draws only what moves. The 3-D view never changes, so the
    # projection computed by the full draw stays valid for every frame.
    for artist in moving:
        artist.set_animated(True)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)  # type: ignore[attr-defined]

    images = []
    tree_t = np.array([t.t for t in data.trees])
    shown_tree = -1
    for k, t in enumerate(data.t_frames):
        arm.set_data_3d(*data.links[k].T)
        upto = data.t_path <= t
        imu_path.set_data_3d(*data.p_path[upto].T)
        current = int(np.searchsorted(tree_t, t, side="right")) - 1
        if current != shown_tree and current >= 0:
            tree_lines.set_segments(list(data.trees[current].edges))
            branch.set_data_3d(*data.trees[current].branch.T)
            shown_tree = current
        c = data.t_cov <= t
        bias_line.set_data(data.t_cov[c], data.bias_trace[c])
        for axis, line in enumerate(std_lines):
            line.set_data(data.t_cov[c], std_mm[c, axis])
        for cursor in cursors:
            cursor.set_xdata([t, t])
        fig.canvas.restore_region(background)  # type: ignore[attr-defined]
        tree_lines.do_3d_projection()
        for artist in moving:
            fig.draw_artist(artist)
        rgba = np.asarray(fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
        images.append(Image.fromarray(rgba[..., :3].copy()))
    plt.close(fig)
    # One palette for all frames, from the last (everything it shows is drawn by then): mapping
    # onto a given palette is ~10x cheaper than choosing one per frame.
    palette = images[-1].quantize(colors=_COLOURS, dither=Image.Dither.NONE)
    images = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(
        path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0
    )
    return path


def write_demo_gif(mcap: Path, series: dict[str, Array], arm: Any, path: Path) -> Path:
    """``demo.gif`` of a demo recording: :data:`DEMO_FRAMES_PER_S` frames per simulated second
    (at most :data:`DEMO_MAX_FRAMES`) at :data:`DEMO_FPS`; ``arm`` is the recorded UR5."""
    span = float(series["t_cov"][-1] - series["t_cov"][0]) if series["t_cov"].size else 0.0
    frames = int(min(DEMO_MAX_FRAMES, max(2, round(span * DEMO_FRAMES_PER_S))))
    data = animation_inputs(mcap, series, FrameTree(arm), frames)
    return render_gif(data, path, fps=DEMO_FPS)
