"""The scene side of the report: one base map per scene and floor, and the 12 frames the agent saw
at each waypoint, rendered from the scene at the recorded pose.

Base maps (`draw_floor_maps`): `sim.maps.draw_scene_map` (rooms filled by type and labelled,
objects in their colour, doors in white, cells that are not walkable shaded) of one storey, drawn
edge to edge over `extent` = [x0, z0, width, height] world metres (x to the right, z down the image,
i.e. -z up as every map of the project), `PIXELS_PER_METRE` pixels per metre, so the episode page
overlays paths in world coordinates (an SVG whose viewBox is the extent).

Both write plain files: they go into the report's staging folder, swapped in when complete.

Frame strips (`FrameRenderer.strip`): one JPEG per waypoint, the 12 RGB frames in a row above
the 12 depth frames (grey = depth / depth_max, white at `SimConfig.depth_max` metres or beyond),
columns in `PANORAMA_ORDER`: the frame behind the agent at the left edge, the frame ahead in the
middle, frames to the left of the agent on the left (frame i looks along heading + i * 30 deg,
counter-clockwise seen from above).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from waypoint_vln.geometry import NUM_FRAMES

PIXELS_PER_METRE = 40
MAX_MAP_PIXELS = 1600
"""Longest side of a base map (pixels); larger scenes get fewer pixels per metre."""
MAP_MARGIN_M = 0.5
PANORAMA_ORDER = tuple((NUM_FRAMES // 2 - i) % NUM_FRAMES for i in range(NUM_FRAMES))
"""Frame index shown in each strip column, left to right (6, 5, ..., 1, 0, 11, ..., 7)."""
FRAME_JPEG_QUALITY = 85


def scene_levels(scene, grid=None) -> list[tuple[int, float]]:
    """[(level, floor height m)] of the scene's storeys, lowest first; a scene without room
    annotations: the levels of its walkable `grid` (`WalkableGrid.level_heights`) when it has
    several, else [(0, lowest floor)]."""
    floors: dict[int, float] = {}
    for room in scene.rooms:
        floors[room.level] = min(floors.get(room.level, room.floor_y), room.floor_y)
    if not floors and getattr(grid, "levels", 1) > 1:
        return [(k, float(y)) for k, y in enumerate(grid.level_heights)]
    if not floors:
        return [(0, float(scene.bounds[0][1]))]
    return sorted(floors.items(), key=lambda item: item[1])


def point_levels(levels: list[tuple[int, float]], points) -> list[int]:
    """Index into `levels` of each world point [x, y, z]: the highest storey whose floor is at
    most 0.5 m above the point (the rule of `Scene.room_at`)."""
    floors = np.array([y for _, y in levels])
    ys = np.asarray(points, dtype=np.float64).reshape(-1, 3)[:, 1]
    return [int(max(np.count_nonzero(floors <= y + 0.5) - 1, 0)) for y in ys]


def map_extent(scene) -> list[float]:
    """[x0, z0, width, height] world metres every base map of `scene` covers."""
    lo, hi = scene.bounds
    x0, z0 = lo[0] - MAP_MARGIN_M, lo[2] - MAP_MARGIN_M
    return [round(float(x0), 3), round(float(z0), 3), round(float(hi[0] - lo[0] + 2 * MAP_MARGIN_M), 3),
            round(float(hi[2] - lo[2] + 2 * MAP_MARGIN_M), 3)]


def draw_floor_maps(scene, grid, out_dir: str | Path, stem: str) -> list[dict]:
    """Write `out_dir/<stem>_L<level>.png` per storey; returns [{level, floor_y, image (file name),
    extent}] lowest floor first."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from waypoint_vln.sim.maps import draw_scene_map

    extent = map_extent(scene)
    x0, z0, width, height = extent
    ppm = min(PIXELS_PER_METRE, MAX_MAP_PIXELS / max(width, height))
    levels = scene_levels(scene, grid)
    per_level_grid = len(levels) == 1 or getattr(grid, "levels", 1) == len(levels)
    out = []
    for level, floor_y in levels:
        dpi = 100
        fig = plt.figure(figsize=(width * ppm / dpi, height * ppm / dpi), dpi=dpi)
        ax = fig.add_axes((0, 0, 1, 1))
        draw_scene_map(ax, scene, grid if per_level_grid else None,
                       level=level if scene.rooms or getattr(grid, "levels", 1) > 1 else None)
        ax.set_xlim(x0, x0 + width)
        ax.set_ylim(z0 + height, z0)   # -z up: the image's top row is the smallest z
        ax.set_aspect("auto")
        ax.set_axis_off()
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=dpi)
        plt.close(fig)
        name = f"{stem}_L{level}.png"
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        (Path(out_dir) / name).write_bytes(buffer.getvalue())
        out.append({"level": int(level), "floor_y": round(float(floor_y), 3), "image": name, "extent": extent})
    return out


class FrameRenderer:
    """Renders frame strips of one scene with the project's renderer (`Simulator.renderer`, the
    camera the agent had) at `frame_size` pixels per side."""

    def __init__(self, sim, frame_size: int):
        from waypoint_vln.sim.render import PanoramaRenderer

        c = sim.config
        self.frame_size = int(frame_size)
        self.depth_max = c.depth_max
        self.renderer = PanoramaRenderer(sim.scene, rgb_size=self.frame_size, depth_size=self.frame_size, hfov_deg=c.hfov_deg,
                                         camera_height=c.camera_height, depth_max=c.depth_max, threads=c.render_threads)

    def strip(self, position, heading: float, out_path: str | Path) -> Path:
        """Write the JPEG strip (module docstring) of the panorama at the pose and return its path."""
        from PIL import Image

        frames = self.renderer.render(position, heading)
        order = list(PANORAMA_ORDER)
        rgb = np.concatenate(frames["rgb"][order], axis=1)
        depth = np.concatenate(frames["depth"][order, :, :, 0], axis=1)
        grey = np.repeat(np.round(255 * depth).astype(np.uint8)[..., None], 3, axis=2)
        buffer = io.BytesIO()
        Image.fromarray(np.concatenate([rgb, grey], axis=0)).save(buffer, format="JPEG", quality=FRAME_JPEG_QUALITY)
        out_path = Path(out_path)   # a file of the report's staging folder: no fsync per frame
        out_path.parent.mkdir(parents=True, exist_ok=True)
        out_path.write_bytes(buffer.getvalue())
        return out_path

    def close(self) -> None:
        self.renderer.close()
