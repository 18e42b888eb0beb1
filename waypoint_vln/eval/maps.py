"""Per-episode top-down maps in the style of the paper's figures (matplotlib Agg, PNG).

Navigable area grey, reference path (dashed blue), agent path (orange) with the agent's pose and
heading after each translation (arrows, `sim.maps.draw_pose`) and the waypoint targets (x), start as
a blue square, goal as a red square with the 3 m success circle, the instruction as the title.
World x to the right and -z up, as `sim/maps.py` draws scenes (heading 0 points up the page).
"""

from __future__ import annotations

import io
import textwrap
from pathlib import Path

import numpy as np

from waypoint_vln.fileio import atomic_write_bytes
from waypoint_vln.sim.maps import draw_pose
from waypoint_vln.task import SUCCESS_DISTANCE

MAX_ARROWS = 40
"""At most this many pose arrows per map (low-level trajectories are subsampled)."""


def _pose_indices(positions: np.ndarray) -> np.ndarray:
    """Indices of the poses that end a translation (the position changed), subsampled."""
    moved = np.flatnonzero(np.any(positions[1:] != positions[:-1], axis=1)) + 1
    if len(moved) > MAX_ARROWS:
        moved = moved[np.linspace(0, len(moved) - 1, MAX_ARROWS).round().astype(int)]
    return moved


def draw_episode_map(grid, record: dict, reference_path, goal, out_path: str | Path,
                     success_distance: float = SUCCESS_DISTANCE) -> Path:
    """Write the map of one evaluated episode as a PNG (atomic) and return its path.

    grid: the scene's `WalkableGrid`; record: one `episodes.jsonl` record (positions, headings,
    waypoints, instruction, episode_id); reference_path: float[N, 3] world metres (ground-truth
    locations or the episode's reference path); goal: [x, y, z] or None (test split).
    """
    import matplotlib  # lazy: matplotlib costs ~0.4 s to import; only drawing needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    positions = np.asarray(record["positions"], dtype=np.float64).reshape(-1, 3)
    headings = np.asarray(record["headings"], dtype=np.float64)
    reference = np.asarray(reference_path, dtype=np.float64).reshape(-1, 3)
    fig, ax = plt.subplots(figsize=(6.4, 6.4), dpi=90)
    walkable = np.asarray(grid.walkable, dtype=bool)
    x0, z0 = np.asarray(grid.origin, dtype=float) - grid.cell / 2
    extent = (x0, x0 + walkable.shape[1] * grid.cell, z0, z0 + walkable.shape[0] * grid.cell)
    ax.imshow(np.where(walkable, 0.78, 1.0), cmap="gray", vmin=0, vmax=1, extent=extent, origin="lower",
              interpolation="nearest", zorder=0)
    if len(reference):
        ax.plot(reference[:, 0], reference[:, 2], "--", color="#1f5fbf", linewidth=2, label="reference path", zorder=2)
    ax.plot(positions[:, 0], positions[:, 2], "-", color="#ff7f0e", linewidth=2, label="agent path", zorder=3)
    for i in _pose_indices(positions):
        draw_pose(ax, positions[i], float(headings[i]), color="#d62728", length=0.5)
    targets = np.array([w["target"] for w in record.get("waypoints", [])], dtype=np.float64).reshape(-1, 3)
    if len(targets):
        ax.plot(targets[:, 0], targets[:, 2], "x", color="black", markersize=6, label="waypoints", zorder=4)
    ax.plot(positions[0, 0], positions[0, 2], "s", color="#1f3fff", markersize=11, label="start", zorder=7)
    points = [positions, reference]
    if goal is not None:
        goal = np.asarray(goal, dtype=np.float64)
        ax.add_patch(Circle((goal[0], goal[2]), success_distance, fill=False, edgecolor="#d62728",
                            linestyle="--", linewidth=1.5, zorder=5))
        ax.plot(goal[0], goal[2], "s", color="#d62728", markersize=11, label="goal", zorder=7)
        points.append(goal[None] + success_distance * np.array([[1, 0, 1], [-1, 0, -1]]))
    lo = np.min([p.min(0) for p in points if len(p)], axis=0) - 1.0
    hi = np.max([p.max(0) for p in points if len(p)], axis=0) + 1.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(hi[2], lo[2])  # -z up, as sim/maps.py
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="best", fontsize=7, framealpha=0.8)
    title = textwrap.fill(record.get("instruction", ""), width=70)
    ax.set_title(f"episode {record['episode_id']}\n{title}", fontsize=8, loc="left")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", bbox_inches="tight")
    plt.close(fig)
    return atomic_write_bytes(out_path, buffer.getvalue())
