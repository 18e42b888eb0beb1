"""Mesh builders for scenes built in code (world frame: y up, metres): axis-aligned slabs and
walled rooms. Importable from every test directory (`tests/` is on the path through
tests/conftest.py)."""

from __future__ import annotations

import trimesh

WALL_HEIGHT = 2.5
WALL_THICKNESS = 0.1


def slab(x0, x1, z0, z1, y0, y1) -> trimesh.Trimesh:
    """Axis-aligned box spanning [x0, x1] x [y0, y1] x [z0, z1] (metres)."""
    box = trimesh.creation.box(extents=(x1 - x0, y1 - y0, z1 - z0))
    box.apply_translation(((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2))
    return box


def walled_room(x0, x1, z0, z1, ceiling: bool = True) -> list[trimesh.Trimesh]:
    """Floor slab (top at y = 0), four walls inside the rectangle, optional ceiling slab."""
    t, h = WALL_THICKNESS, WALL_HEIGHT
    parts = [slab(x0, x1, z0, z1, -0.05, 0.0),
             slab(x0, x1, z0, z0 + t, 0.0, h), slab(x0, x1, z1 - t, z1, 0.0, h),
             slab(x0, x0 + t, z0, z1, 0.0, h), slab(x1 - t, x1, z0, z1, 0.0, h)]
    if ceiling:
        parts.append(slab(x0, x1, z0, z1, h, h + 0.05))
    return parts
