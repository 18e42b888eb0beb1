"""`waypoint-vln scene ...`: generate procedural houses and picture scenes (map + panorama)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer


def register(app: typer.Typer) -> None:
    """Attach this module's commands to the main app."""
    scene_app = typer.Typer(help="Scenes: procedural houses and top-down / panorama pictures.",
                            no_args_is_help=True)

    @scene_app.command("generate")
    def generate(
        seed: Annotated[int, typer.Option(min=0, help="House seed (>= 0); the same seed gives the same house.")],
        out: Annotated[Path, typer.Option(help="Directory for <name>.glb and its <name>.json sidecar.")],
    ) -> None:
        """Generate a procedural house and write DIR/<name>.glb + DIR/<name>.json."""
        from waypoint_vln.builtin.layout import generate_house

        scene = generate_house(seed)
        path = scene.save(out / f"{scene.name}.glb")
        typer.echo(f"{path}: {len(scene.rooms)} rooms, {len(scene.objects)} objects, "
                   f"{len(scene.doors)} doors, {len(scene.mesh.faces)} triangles")

    @scene_app.command("show")
    def show(
        scene_path: Annotated[Path, typer.Argument(help="Scene .glb (with or without a .json sidecar).")],
        out: Annotated[Path, typer.Option(help="Output picture (.png).")],
        x: float = typer.Option(None, help="Agent x (m); default: the navigable point nearest the scene centre."),
        z: float = typer.Option(None, help="Agent z (m); give x and z together."),
        heading: float = typer.Option(0.0, help="Agent heading in degrees (CCW from -z)."),
        size: int = typer.Option(128, min=1, help="Frame resolution in pixels (RGB and depth)."),
    ) -> None:
        """Draw the top-down map (rooms, objects, navigable area) beside the 12 RGB and 12 depth frames."""
        from waypoint_vln.sim.scene import Scene

        if (x is None) != (z is None):
            raise typer.BadParameter("give both --x and --z, or neither")
        for name, value in (("--x", x), ("--z", z), ("--heading", heading)):
            if value is not None and not math.isfinite(value):
                raise typer.BadParameter(f"{name} {value}: expected a finite number")
        scene = Scene.load(scene_path)
        picture = write_scene_picture(scene, out, None if x is None else (x, z), math.radians(heading), size)
        typer.echo(f"wrote {picture}")

    app.add_typer(scene_app, name="scene")


def write_scene_picture(scene, out: Path, xz: tuple[float, float] | None, heading: float,
                        size: int) -> Path:
    """Map + panorama picture of `scene` at (x, z) (snapped to the walkable area), or at the
    navigable point nearest the scene centre when `xz` is None. Returns the written path."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from waypoint_vln.fileio import atomic_write_bytes
    from waypoint_vln.geometry import FRAME_SPACING_DEG, NUM_FRAMES
    from waypoint_vln.sim.maps import draw_pose, draw_scene_map
    from waypoint_vln.sim.navmesh import WalkableGrid
    from waypoint_vln.sim.render import PanoramaRenderer

    grid = WalkableGrid.from_mesh(scene.mesh)
    if xz is None:
        lo, hi = scene.bounds
        target = (lo + hi) / 2
    else:
        target = np.array([xz[0], scene.bounds[0][1], xz[1]])
    position = _nearest_navigable(grid, target)
    renderer = PanoramaRenderer(scene, size, size)
    try:
        frames = renderer.render(position, heading)
    finally:
        renderer.close()

    fig = plt.figure(figsize=(18, 7))
    spec = fig.add_gridspec(4, 8, width_ratios=[1.6, 1.6] + [1] * 6)
    # One map per storey of the walkable grid, the highest on top; the pose on its own storey.
    pose_level = int(grid.level_of(grid.world_to_cell(position)[0]))
    span = 4 // min(grid.levels, 4)
    for level in range(min(grid.levels, 4)):
        top = (min(grid.levels, 4) - 1 - level) * span
        ax_map = fig.add_subplot(spec[top:top + span, :2])
        draw_scene_map(ax_map, scene, grid, level=level if grid.levels > 1 else None)
        storey = f"  floor {level} (y = {grid.level_heights[level]:.2f} m)" if grid.levels > 1 else ""
        if level == pose_level:
            draw_pose(ax_map, position, heading)
            storey += f"  pose x={position[0]:.2f} z={position[2]:.2f} heading={math.degrees(heading):.0f} deg"
        ax_map.set_title(f"{scene.name}{storey}", **({"fontsize": 8} if grid.levels > 1 else {}))
    for i in range(NUM_FRAMES):
        for block, (key, cmap) in enumerate((("rgb", None), ("depth", "gray"))):
            ax = fig.add_subplot(spec[2 * block + i // 6, 2 + i % 6])
            image = frames[key][i] if key == "rgb" else frames[key][i, ..., 0]
            ax.imshow(image, cmap=cmap, vmin=0.0 if cmap else None, vmax=1.0 if cmap else None)
            ax.set_title(f"{key} {i}: +{i * FRAME_SPACING_DEG:.0f} deg", fontsize=7)
            ax.axis("off")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    return atomic_write_bytes(out, buffer.getvalue())


def _nearest_navigable(grid, target):
    """The walkable cell centre (largest island) nearest to `target` [x, y, z]."""
    import numpy as np

    from waypoint_vln.sim.navmesh import SnapError

    rows, cols = np.nonzero(grid.islands == grid.largest_island)
    if rows.size == 0:
        raise SnapError("the scene has no walkable area to place the camera on")
    points = grid.cell_to_world(rows, cols)
    distance = np.hypot(points[:, 0] - target[0], points[:, 2] - target[2])
    return points[int(np.argmin(distance))]
