"""Tiny synthetic scenes built in code (no data files): box room, L-shaped corridor, two rooms."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
import trimesh
from meshes import WALL_HEIGHT, WALL_THICKNESS, slab, walled_room

from waypoint_vln.sim.navmesh import WalkableGrid


def build_box_room(size: float = 4.0, ceiling: bool = True) -> trimesh.Trimesh:
    """An empty square room `size` m wide, centred at the origin, walls 2.5 m, with a ceiling."""
    return trimesh.util.concatenate(walled_room(-size / 2, size / 2, -size / 2, size / 2, ceiling))


@pytest.fixture(scope="session")
def box_room() -> trimesh.Trimesh:
    return build_box_room()


@pytest.fixture(scope="session")
def l_corridor() -> trimesh.Trimesh:
    """An L-shaped corridor 1 m wide: along +x from (0, 0) to (5, 0), then along +z to (5, 5).

    Built as a 6 x 6 m walled room whose inside is filled except the L (floor-to-ceiling blocks).
    """
    parts = walled_room(-0.6, 5.6, -0.6, 5.6)
    parts.append(slab(-0.6, 4.5, 0.5, 5.6, 0.0, WALL_HEIGHT))   # fills everything but the L
    return trimesh.util.concatenate(parts)


@pytest.fixture(scope="session")
def two_rooms() -> trimesh.Trimesh:
    """Two closed 3 x 3 m rooms side by side with no doorway (x in [0, 3] and [4, 7])."""
    return trimesh.util.concatenate(walled_room(0, 3, 0, 3) + walled_room(4, 7, 0, 3))


@pytest.fixture(scope="session")
def furnished_room() -> trimesh.Trimesh:
    """A 6 x 6 m room with a table (top 0.75 m, 1 x 1 m), a low 0.1 m platform and a 0.5 m step box."""
    parts = walled_room(-3, 3, -3, 3)
    parts.append(slab(-2.0, -1.0, -2.0, -1.0, 0.72, 0.75))              # table top
    parts += [slab(x, x + 0.05, z, z + 0.05, 0.0, 0.72)
              for x in (-2.0, -1.05) for z in (-2.0, -1.05)]            # table legs
    parts.append(slab(1.0, 2.0, -2.0, -1.0, 0.0, 0.1))                 # low platform (climbable)
    parts.append(slab(1.0, 2.0, 1.0, 2.0, 0.0, 0.5))                   # box (too high to climb)
    return trimesh.util.concatenate(parts)


@pytest.fixture(scope="session")
def mesh_kit() -> SimpleNamespace:
    """The builders and constants above, for tests that assemble their own meshes."""
    return SimpleNamespace(slab=slab, walled_room=walled_room, build_box_room=build_box_room,
                           wall_thickness=WALL_THICKNESS, wall_height=WALL_HEIGHT)


@pytest.fixture(scope="session")
def room_grid(box_room) -> WalkableGrid:
    """The walkable grid of the box room (default agent and 5 cm cells)."""
    return WalkableGrid.from_mesh(box_room)


@pytest.fixture(scope="session")
def furnished_grid(furnished_room) -> WalkableGrid:
    """The walkable grid of the furnished room."""
    return WalkableGrid.from_mesh(furnished_room)
