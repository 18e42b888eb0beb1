"""The picture `env.render()` returns: a top-down map of the scene with the episode so far.

Drawn with matplotlib's Agg canvas (no pyplot, no global backend change) at `PICTURE_SIZE_PX`
pixels square: rooms, objects and doors of the scene, walls / non-walkable cells shaded, the path
walked (orange), the goal (green star, with the success radius) and the agent's pose (red arrow).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from waypoint_vln.sim.maps import draw_pose, draw_scene_map

PICTURE_SIZE_PX = 320
"""Side of the square map picture (pixels)."""
_DPI = 80


def top_down_picture(scene, grid, positions: Sequence[Sequence[float]], goal: np.ndarray | None,
                     heading: float, success_distance: float) -> np.ndarray:
    """uint8[PICTURE_SIZE_PX, PICTURE_SIZE_PX, 3]: the map of `scene` (with `grid`'s walkable
    area) and the agent's `positions` (world metres, the last one is its pose, facing `heading`
    radians), the `goal` [x, y, z] (None: not drawn) circled at `success_distance` metres."""
    fig = Figure(figsize=(PICTURE_SIZE_PX / _DPI, PICTURE_SIZE_PX / _DPI), dpi=_DPI)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    draw_scene_map(ax, scene, grid, labels=False)
    ax.set_axis_off()
    path = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    ax.plot(path[:, 0], path[:, 2], "-", color="#ff7f0e", linewidth=2, zorder=7)
    if goal is not None:
        ax.add_patch(Circle((goal[0], goal[2]), success_distance, fill=False, edgecolor="#2ca02c", linewidth=1, zorder=7))
        ax.plot([goal[0]], [goal[2]], "*", color="#2ca02c", markersize=12, zorder=8)
    draw_pose(ax, path[-1], heading)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
