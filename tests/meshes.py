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


#: The two-storey house of `two_storey_house`: upper floor height, steps and where the stairs run.
STOREY_HEIGHT = 2.8
STEP_RISE = STOREY_HEIGHT / 16      # 0.175 m: climbable (max_climb 0.2 m)
STEP_RUN = 0.25
STEP_COUNT = 15                      # the 16th rise is from the top step onto the upper floor
STAIRS_X0 = 1.2                      # the stairs climb along +x from here ...
STAIRS_X1 = STAIRS_X0 + STEP_COUNT * STEP_RUN   # ... to here (4.95), where the upper floor starts
STAIRS_Z = (0.1, 1.1)                # between the south wall and a railing at z = 1.1-1.2


def two_storey_house() -> list[trimesh.Trimesh]:
    """An 8 x 4 m house (x in [0, 8], z in [0, 4]) of two storeys joined by a straight staircase.

    Ground floor top at y = 0; upper floor top at y = STOREY_HEIGHT (slab 0.1 m thick) with a
    stairwell over the stairs (x in [STAIRS_X0, STAIRS_X1], z in [0, 1.2]); STEP_COUNT solid
    steps of STEP_RISE x STEP_RUN climb along +x inside z in STAIRS_Z, the last rise leading
    onto the upper floor; a railing (1 m high, on the upper floor and along the stairs) keeps the
    agent out of the stairwell; outer walls rise through both storeys; a roof slab on top.
    """
    t, top = WALL_THICKNESS, 2 * STOREY_HEIGHT
    h = STOREY_HEIGHT
    parts = [slab(0, 8, 0, 4, -0.05, 0.0),                                   # ground floor
             slab(0, STAIRS_X0, 0, 4, h - 0.1, h), slab(STAIRS_X1, 8, 0, 4, h - 0.1, h),
             slab(STAIRS_X0, STAIRS_X1, 1.2, 4, h - 0.1, h),                 # upper floor around the stairwell
             slab(STAIRS_X0, STAIRS_X1, 1.1, 1.2, h, h + 1.0),               # railing on the upper floor
             slab(0, 8, 0, t, 0, top), slab(0, 8, 4 - t, 4, 0, top),
             slab(0, t, 0, 4, 0, top), slab(8 - t, 8, 0, 4, 0, top),         # outer walls
             slab(0, 8, 0, 4, top, top + 0.05)]                              # roof
    for i in range(1, STEP_COUNT + 1):
        x0 = STAIRS_X0 + (i - 1) * STEP_RUN
        # 1 mm above the floor: a face coplanar with the floor top would make ray hits ambiguous
        parts.append(slab(x0, x0 + STEP_RUN, STAIRS_Z[0], STAIRS_Z[1], 0.001, i * STEP_RISE))
    return parts
