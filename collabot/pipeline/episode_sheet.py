"""One image per episode that a person can scan in seconds: the scene, the numbered candidates,
the chosen grasps and the planned object path (top view), and the verdict."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from collabot.grasping import Candidate
from collabot.planning.footprint import outline
from collabot.scene import ROOM_HALF_M, Scene


def draw_episode_sheet(scene: Scene, overview: np.ndarray, numbered: np.ndarray | None,
                       candidates: Sequence[Candidate], chosen: Sequence[int], object_poses: np.ndarray | None,
                       verdict: str) -> np.ndarray:
    """(H, W, 3) uint8 sheet with four panels.

    Args:
        overview: (h, w, 3) the initial scene from the room's overview camera.
        numbered: the numbered candidate image the selector saw (None: no camera image).
        candidates: every candidate; ``chosen`` their labels the plan used.
        object_poses: (K, 4, 4) the planned object path (None: planning did not get that far).
        verdict: the episode's outcome in a line.
    """
    figure = Figure(figsize=(12, 9), dpi=80)
    axes = figure.subplots(2, 2)
    for ax, image, title in ((axes[0, 0], overview, "initial scene"),
                             (axes[0, 1], numbered, "numbered candidates (what the selector saw)")):
        ax.set_title(title)
        ax.axis("off")
        if image is not None:
            ax.imshow(image)
        else:
            ax.text(0.5, 0.5, "no camera image", ha="center", va="center")
    _draw_grasps(axes[1, 0], scene, candidates, chosen)
    _draw_path(axes[1, 1], scene, object_poses)
    figure.suptitle(f"{scene.task} · seed {scene.seed} · {scene.object.id} · {verdict}")
    figure.tight_layout()
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def _object_outline(scene: Scene, T_w_o: np.ndarray) -> np.ndarray:
    shape = outline(scene.object.parts)
    return shape @ T_w_o[:2, :2].T + T_w_o[:2, 3]


def _draw_boxes(ax, scene: Scene) -> None:
    for box in scene.obstacles:
        (x, y), (hx, hy) = box.center[:2], box.half_size[:2]
        ax.add_patch(Rectangle((x - hx, y - hy), 2 * hx, 2 * hy, color="0.55"))


def _draw_grasps(ax, scene: Scene, candidates: Sequence[Candidate], chosen: Sequence[int]) -> None:
    """Top view at p_init: the object outline, every candidate (grey), the chosen ones (red,
    with their approach), the robots' start poses."""
    ax.set_title("chosen grasps (red) among the candidates, robots at their start")
    ring = _object_outline(scene, scene.T_w_init)
    ax.fill(*ring.T, color="#c9d7ea", zorder=0)
    _draw_boxes(ax, scene)
    for c in candidates:
        T = scene.T_w_init @ c.grasp.T_o_g
        picked = c.label in chosen
        colour = "crimson" if picked else "0.4"
        ax.plot(T[0, 3], T[1, 3], "o", color=colour, ms=7 if picked else 4)
        ax.annotate(str(c.label), T[:2, 3], textcoords="offset points", xytext=(4, 4), color=colour, fontsize=9)
        if picked:
            approach = scene.T_w_init[:3, :3] @ c.grasp.approach
            ax.arrow(*(T[:2, 3] - 0.25 * approach[:2]), *(0.2 * approach[:2]), color=colour, width=0.01)
    for i, (x, y, yaw) in enumerate(scene.base_poses):
        ax.plot(x, y, "s", color="tab:green")
        ax.arrow(x, y, 0.25 * np.cos(yaw), 0.25 * np.sin(yaw), color="tab:green", width=0.01)
        ax.annotate(f"R{i}", (x, y), textcoords="offset points", xytext=(5, -10), color="tab:green")
    _frame(ax, scene)


def _frame(ax, scene: Scene, margin: float = 0.6) -> None:
    """Square view round the start, the goal, the robots and the boxes (inside the room)."""
    points = [_object_outline(scene, scene.T_w_init), _object_outline(scene, scene.T_w_end), scene.base_poses[:, :2]]
    points += [box.center[:2] + np.array([sx, sy]) * box.half_size[:2] for box in scene.obstacles
               for sx in (-1, 1) for sy in (-1, 1)]
    stacked = np.vstack([np.reshape(p, (-1, 2)) for p in points])
    low, high = stacked.min(axis=0) - margin, stacked.max(axis=0) + margin
    centre, half = (low + high) / 2, max(float(np.max(high - low)) / 2, 1.0)
    ax.set_aspect("equal")
    ax.set_xlim(max(centre[0] - half, -ROOM_HALF_M), min(centre[0] + half, ROOM_HALF_M))
    ax.set_ylim(max(centre[1] - half, -ROOM_HALF_M), min(centre[1] + half, ROOM_HALF_M))


def _draw_path(ax, scene: Scene, object_poses: np.ndarray | None) -> None:
    """Top view: start (blue) and goal (green) outlines, the planned object path, the boxes."""
    ax.set_title("planned object path (start blue, goal green)")
    _draw_boxes(ax, scene)
    ax.fill(*_object_outline(scene, scene.T_w_init).T, color="tab:blue", alpha=0.35)
    ax.fill(*_object_outline(scene, scene.T_w_end).T, color="tab:green", alpha=0.35)
    if object_poses is not None:
        every = max(len(object_poses) // 8, 1)
        for T in object_poses[::every]:
            ax.plot(*np.vstack([_object_outline(scene, T), _object_outline(scene, T)[:1]]).T, color="0.5", lw=0.6)
        ax.plot(object_poses[:, 0, 3], object_poses[:, 1, 3], "-", color="k", lw=1.5)
    else:
        ax.text(0.5, 0.5, "no plan", transform=ax.transAxes, ha="center")
    _frame(ax, scene)
