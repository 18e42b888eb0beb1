"""Whether an episode can run on its scene: start and goals on the walkable surface, goals reachable.

A position [x, y, z] (metres) is on the walkable surface when the walkable cell under (x, z), or
with `max_snap` > 0 the nearest walkable cell within `max_snap` metres (as the simulator snaps
starts and goals), has its floor within `MAX_FLOOR_OFFSET` metres of y. The grid keeps one floor
per cell and ignores y when it snaps, so without this check a goal 50 m above the floor would be
scored as if it lay on it. A goal is reachable when its cell lies on the walkable island
(4-connected component) of the start's cell: fast marching spreads inside the goal's island only,
so the geodesic distance from anywhere else is inf.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from waypoint_vln.data.episodes import EpisodeFormatError, Split, scene_file, split_paths
from waypoint_vln.sim.geodesic import MAX_SNAP_DISTANCE
from waypoint_vln.sim.navmesh import SnapError, WalkableGrid
from waypoint_vln.sim.simulator import Simulator

if TYPE_CHECKING:
    from waypoint_vln.data.episodes import Episode
    from waypoint_vln.sim.simulator import SimConfig

MAX_FLOOR_OFFSET = 0.5
"""Metres a start or goal may lie above or below the walkable floor under it."""


def _on_surface(grid: WalkableGrid, position, max_snap: float) -> tuple[np.ndarray | None, str | None]:
    """(the walkable point `position` stands on, None) or (None, why it stands on none)."""
    point = np.asarray(position, dtype=np.float64)
    try:
        snapped = grid.snap_point(point, max_distance=max_snap)
    except SnapError:
        near = f"no walkable cell within {max_snap} m" if max_snap > 0 else "not on a walkable cell"
        return None, f"{list(position)} is off the walkable area ({near})"
    offset = float(point[1] - snapped[1])
    if not abs(offset) <= MAX_FLOOR_OFFSET:
        side = "above" if offset > 0 else "below"
        return None, (f"{list(position)} is {abs(offset):.2f} m {side} the walkable floor under it "
                      f"(y = {snapped[1]:.2f} m; at most {MAX_FLOOR_OFFSET} m allowed)")
    return snapped, None


def placement_problems(episode: Episode, grid: WalkableGrid, max_snap: float = 0.0) -> list[tuple[str, str]]:
    """(field, problem) for the start or a goal of `episode` off the walkable surface of `grid`
    (module docstring) and for each goal the start cannot reach; empty when the episode can run."""
    problems = []
    start, problem = _on_surface(grid, episode.start_position, max_snap)
    if problem is not None:
        problems.append(("start_position", problem))
    for i, goal in enumerate(episode.goals):
        snapped, problem = _on_surface(grid, goal.position, max_snap)
        if problem is not None:
            problems.append((f"goals[{i}].position", problem))
        elif start is not None and grid.island_of(snapped) != grid.island_of(start):
            unreachable = (f"{goal.position} is not reachable from start_position {list(episode.start_position)} "
                           "(another walkable island: infinite geodesic distance)")
            problems.append((f"goals[{i}].position", unreachable))
    return problems


class ScenePlacement:
    """`placement(episode)` -> `placement_problems` on the episode's scene below `scenes_dir`.

    Each scene's walkable grid is loaded once (`Simulator.from_scene_file` with `sim_config`,
    which caches it as `<scene>.navgrid.npz` beside the scene, inside the data directory).
    """

    def __init__(self, scenes_dir: str | Path, sim_config: SimConfig | None = None, max_snap: float = 0.0):
        self.scenes_dir, self.sim_config, self.max_snap = Path(scenes_dir), sim_config, max_snap
        self._grids: dict[str, WalkableGrid] = {}

    def grid(self, scene_id: str) -> WalkableGrid:
        if scene_id not in self._grids:
            path = scene_file(self.scenes_dir, scene_id)
            if not path.is_file():
                raise FileNotFoundError(f"scene file {path} not found")
            self._grids[scene_id] = Simulator.from_scene_file(path, self.sim_config).grid
        return self._grids[scene_id]

    def __call__(self, episode: Episode) -> list[tuple[str, str]]:
        return placement_problems(episode, self.grid(episode.scene_id), self.max_snap)


def unrunnable_episodes(split: Split, sim_config: SimConfig | None = None,
                        max_snap: float = MAX_SNAP_DISTANCE) -> list[EpisodeFormatError]:
    """One error per problem of an episode of `split` that cannot run on its scene (start or goal
    off the walkable surface beyond the simulator's snapping, goal unreachable, scene unloadable)."""
    file = split_paths(split.scenes_dir.parent, split.name)[0]
    placement = ScenePlacement(split.scenes_dir, sim_config, max_snap)
    errors, unloadable = [], {}
    for episode in split.episodes:
        try:
            found = [("scene_id", unloadable[episode.scene_id])] if episode.scene_id in unloadable else placement(episode)
        except (ValueError, OSError) as e:
            unloadable[episode.scene_id] = f"scene cannot be loaded ({e})"
            found = [("scene_id", unloadable[episode.scene_id])]
        errors.extend(EpisodeFormatError(file, episode.episode_id, name, problem) for name, problem in found)
    return errors

