"""Procedural houses: `generate_house(seed) -> Scene`, fully determined by the seed.

One storey at floor height 0. A rectangular footprint (8-20 m per side) is split by recursive
binary space partition into 4-10 rooms, optionally with a hallway strip across the house; room
types get floor and wall colours of their own; doorways (0.8-1.2 m wide, 2.1 m high) follow a
spanning tree of the room adjacency graph plus a few extra doors; each room gets the furniture
its type suggests, built from boxes, cylinders and spheres and coloured from a palette of R2R
colour words. Furniture placement keeps every doorway reachable from every other for an agent of
radius 0.1 m (checked on a 10 cm occupancy grid per room). Walls are 2.5 m high; there is no
ceiling geometry (`Scene.ceiling_height` = 2.5 m is drawn by the renderer only).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import trimesh
from scipy import ndimage

from waypoint_vln.sim.scene import Door, Room, Scene, SceneObject

WALL_HEIGHT = 2.5  # metres
WALL_THICKNESS = 0.06  # metres; every room has its own inset walls, so a shared wall is 0.12 m
DOOR_HEIGHT = 2.1  # metres
DOOR_WIDTH_RANGE = (0.8, 1.2)  # metres
FOOTPRINT_RANGE = (8.0, 20.0)  # metres per side
ROOM_COUNT_RANGE = (4, 10)
MIN_ROOM_SIDE = 2.6  # metres
HALLWAY_WIDTH_RANGE = (1.4, 1.8)  # metres
AGENT_CLEARANCE = 0.15  # metres: agent radius 0.1 m plus a walkable-grid cell of slack
GRID_CELL = 0.1  # metres, the per-room occupancy grid of the placement check
ITEM_GAP = 0.35  # metres kept free between pieces of furniture
DOOR_ZONE_DEPTH = 0.9  # metres in front of a doorway kept free of furniture

# Colour words (all in the R2R instruction vocabulary) and their RGB.
PALETTE: dict[str, tuple[int, int, int]] = {
    "white": (236, 236, 232), "black": (35, 35, 38), "gray": (128, 128, 132),
    "silver": (192, 192, 200), "brown": (115, 75, 45), "wooden": (165, 115, 65),
    "beige": (214, 198, 165), "red": (175, 40, 40), "blue": (45, 85, 170),
    "green": (60, 135, 65), "yellow": (225, 200, 60), "orange": (220, 125, 40),
    "pink": (225, 150, 170), "purple": (115, 70, 140),
}

# Room type -> (floor RGB, floor pattern, wall RGB); every pair is distinct so the type shows.
ROOM_MATERIALS: dict[str, tuple[tuple[int, int, int], str, tuple[int, int, int]]] = {
    "bedroom": ((196, 178, 150), "carpet", (168, 188, 214)),
    "bathroom": ((222, 224, 226), "tiles", (158, 208, 204)),
    "kitchen": ((150, 150, 154), "tiles", (234, 222, 160)),
    "living room": ((166, 116, 70), "planks", (230, 214, 188)),
    "dining room": ((112, 72, 42), "planks", (208, 160, 150)),
    "office": ((108, 114, 126), "carpet", (184, 208, 174)),
    "hallway": ((196, 162, 112), "planks", (238, 238, 236)),
    "laundry room": ((140, 160, 182), "tiles", (200, 186, 216)),
}
ROOM_TYPES = tuple(ROOM_MATERIALS)
_SIZE_RANK = {"living room": 6, "dining room": 5, "bedroom": 4, "kitchen": 4, "office": 3,
              "laundry room": 1, "bathroom": 1}
_CORE_TYPES = ("living room", "kitchen", "bedroom", "bathroom")
_EXTRA_TYPES = ("bedroom", "dining room", "office", "bathroom", "laundry room", "bedroom")
_SMALL_PRIVATE = ("bathroom", "laundry room")


# -- geometry -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Rect:
    """Axis-aligned rectangle in world (x, z) metres."""

    x0: float
    z0: float
    x1: float
    z1: float

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def depth(self) -> float:
        return self.z1 - self.z0

    @property
    def area(self) -> float:
        return self.width * self.depth

    def shrink(self, d: float) -> Rect:
        return Rect(self.x0 + d, self.z0 + d, self.x1 - d, self.z1 - d)

    def intersects(self, other: Rect) -> bool:
        return (self.x0 < other.x1 and other.x0 < self.x1
                and self.z0 < other.z1 and other.z0 < self.z1)

    def contains(self, other: Rect) -> bool:
        return (self.x0 <= other.x0 and other.x1 <= self.x1
                and self.z0 <= other.z0 and other.z1 <= self.z1)

    def polygon(self) -> list[list[float]]:
        return [[self.x0, self.z0], [self.x1, self.z0], [self.x1, self.z1], [self.x0, self.z1]]


# A part of a furniture model: ("box", lo[3], hi[3], rgb), ("cyl", base_center[3], radius,
# height, rgb) or ("sphere", center[3], radius, rgb), in the model's local frame.
Part = tuple


def _box(x0, x1, y0, y1, z0, z1, rgb) -> Part:
    return ("box", np.array([x0, y0, z0], float), np.array([x1, y1, z1], float), rgb)


def _cyl(x, z, y0, y1, radius, rgb) -> Part:
    return ("cyl", np.array([x, y0, z], float), radius, y1 - y0, rgb)


def _sphere(x, y, z, radius, rgb) -> Part:
    return ("sphere", np.array([x, y, z], float), radius, rgb)


def _rotate_xz(p: np.ndarray, quarter_turns: int) -> np.ndarray:
    """Rotate point(s) [..., 3] about +y by quarter_turns * 90 deg (CCW seen from above)."""
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    for _ in range(quarter_turns % 4):
        x, z = z, -x
    return np.stack([x, y, z], axis=-1)


def _place_part(part: Part, quarter_turns: int, offset: np.ndarray) -> Part:
    """The part rotated about +y (local +z turns to +x, -z, -x for 1, 2, 3) then translated."""
    kind = part[0]
    if kind == "box":
        a, b = _rotate_xz(part[1], quarter_turns), _rotate_xz(part[2], quarter_turns)
        return ("box", np.minimum(a, b) + offset, np.maximum(a, b) + offset, part[3])
    return (kind, _rotate_xz(part[1], quarter_turns) + offset, *part[2:])


def _part_bounds(part: Part) -> tuple[np.ndarray, np.ndarray]:
    if part[0] == "box":
        return part[1], part[2]
    if part[0] == "cyl":
        r = part[2]
        return part[1] - [r, 0, r], part[1] + [r, part[3], r]
    return part[1] - part[2], part[1] + part[2]


class MeshBuilder:
    """Collects coloured triangles (world metres) into one mesh and its face colours."""

    _unit_box = np.asarray(trimesh.creation.box(extents=(1, 1, 1)).triangles) + 0.5
    _unit_cyl = np.asarray(trimesh.creation.cylinder(radius=1.0, height=1.0, sections=10).triangles)
    _unit_sphere = np.asarray(trimesh.creation.icosphere(subdivisions=1, radius=1.0).triangles)

    def __init__(self) -> None:
        self._triangles: list[np.ndarray] = []
        self._colors: list[np.ndarray] = []

    def add(self, triangles: np.ndarray, rgb) -> None:
        self._triangles.append(triangles)
        self._colors.append(np.tile(np.asarray(rgb, np.uint8), (len(triangles), 1)))

    def add_part(self, part: Part) -> None:
        kind = part[0]
        if kind == "box":
            lo, hi = part[1], part[2]
            self.add(self._unit_box * (hi - lo) + lo, part[3])
        elif kind == "cyl":
            base, r, h = part[1], part[2], part[3]
            # trimesh's cylinder runs along z from -0.5 to 0.5; swap to y and lift to the base.
            tris = self._unit_cyl[..., [0, 2, 1]] * [r, h, r] + base + [0, h / 2, 0]
            self.add(tris[:, ::-1], part[4])  # the axis swap mirrors; reverse the winding back
        else:
            self.add(self._unit_sphere * part[2] + part[1], part[3])

    def add_floor(self, rect: Rect, rgb, pattern: str) -> None:
        """Floor slab top at y = 0: plain, checker tiles (0.5 m) or planks (0.25 m strips)."""
        self.add_part(_box(rect.x0, rect.x1, -0.05, 0.0, rect.z0, rect.z1, _shade(rgb, 0.85)))
        base = np.asarray(rgb, float)
        if pattern == "carpet":
            self._add_quad(rect.x0, rect.x1, rect.z0, rect.z1, rgb)
        elif pattern == "tiles":
            xs = _cuts(rect.x0, rect.x1, 0.5)
            zs = _cuts(rect.z0, rect.z1, 0.5)
            for i in range(len(xs) - 1):
                for j in range(len(zs) - 1):
                    rgb_ij = base if (i + j) % 2 == 0 else base * 0.86
                    self._add_quad(xs[i], xs[i + 1], zs[j], zs[j + 1], rgb_ij)
        else:
            zs = _cuts(rect.z0, rect.z1, 0.25)
            for j in range(len(zs) - 1):
                self._add_quad(rect.x0, rect.x1, zs[j], zs[j + 1], base * (1.0 - 0.07 * (j % 3)))

    def _add_quad(self, x0, x1, z0, z1, rgb) -> None:
        """An upward-facing quad slightly above the slab top (y = 0.001 m)."""
        y = 0.001
        a, b, c, d = [x0, y, z0], [x1, y, z0], [x1, y, z1], [x0, y, z1]
        self.add(np.array([[a, d, c], [a, c, b]], float), np.clip(np.round(rgb), 0, 255))

    def build(self) -> tuple[trimesh.Trimesh, np.ndarray]:
        tris = np.concatenate(self._triangles)
        mesh = trimesh.Trimesh(vertices=tris.reshape(-1, 3),
                               faces=np.arange(len(tris) * 3).reshape(-1, 3), process=False)
        return mesh, np.concatenate(self._colors)


def _cuts(a: float, b: float, step: float) -> np.ndarray:
    n = max(1, int(round((b - a) / step)))
    return np.linspace(a, b, n + 1)


def _shade(rgb, factor: float) -> tuple[int, int, int]:
    return tuple(int(np.clip(round(c * factor), 0, 255)) for c in rgb)


# -- furniture models -----------------------------------------------------------------------------
# Each model is built in a local frame: footprint x in [-w/2, w/2], z in [-d/2, d/2], floor at
# y = 0, its back at +z (the side that goes against a wall). A model function returns
# (pieces, w, d) where pieces = [(category, colour word, parts)].

Model = tuple[list[tuple[str, str, list[Part]]], float, float]


def _pick(rng: np.random.Generator, words: tuple[str, ...]) -> str:
    return words[int(rng.integers(len(words)))]


def _legs(w, d, h, inset, size, rgb) -> list[Part]:
    xs, zs = (-w / 2 + inset, w / 2 - inset - size), (-d / 2 + inset, d / 2 - inset - size)
    return [_box(x, x + size, 0, h, z, z + size, rgb) for x in xs for z in zs]


def _table_parts(w, d, h, rgb) -> list[Part]:
    return [_box(-w / 2, w / 2, h - 0.05, h, -d / 2, d / 2, rgb), *_legs(w, d, h - 0.05, 0.04, 0.06, rgb)]


def _chair_parts(rgb) -> list[Part]:
    s = 0.22
    return [_box(-s, s, 0.42, 0.47, -s, s, rgb), _box(-s, s, 0.47, 0.92, s - 0.05, s, rgb),
            *_legs(2 * s, 2 * s, 0.42, 0.0, 0.05, rgb)]


def model_bed(rng) -> Model:
    w, d = (1.6, 2.1) if rng.random() < 0.7 else (1.0, 2.0)
    frame = PALETTE[_pick(rng, ("wooden", "brown", "white", "black"))]
    cover_word = _pick(rng, ("white", "blue", "red", "gray", "green", "beige", "yellow", "purple"))
    cover, white = PALETTE[cover_word], PALETTE["white"]
    parts = [_box(-w / 2, w / 2, 0, 0.32, -d / 2, d / 2, frame),
             _box(-w / 2 + 0.03, w / 2 - 0.03, 0.32, 0.52, -d / 2 + 0.03, d / 2 - 0.1, cover),
             _box(-w / 2, w / 2, 0, 1.1, d / 2 - 0.08, d / 2, frame)]
    n_pillows = 2 if w > 1.2 else 1
    for k in range(n_pillows):
        x0 = -w / 2 + 0.1 + k * (w - 0.2) / n_pillows
        parts.append(_box(x0, x0 + (w - 0.2) / n_pillows - 0.06, 0.52, 0.64, d / 2 - 0.5, d / 2 - 0.14, white))
    return [("bed", cover_word, parts)], w, d


def _seat_model(category: str, w: float, rng) -> Model:
    word = _pick(rng, ("gray", "blue", "brown", "green", "red", "black", "beige", "white"))
    rgb, d = PALETTE[word], 0.9
    dark = _shade(rgb, 0.8)
    parts = [_box(-w / 2, w / 2, 0.05, 0.44, -d / 2, d / 2, rgb),
             _box(-w / 2, w / 2, 0.0, 0.86, d / 2 - 0.22, d / 2, dark),
             _box(-w / 2, -w / 2 + 0.18, 0.0, 0.64, -d / 2, d / 2, dark),
             _box(w / 2 - 0.18, w / 2, 0.0, 0.64, -d / 2, d / 2, dark)]
    return [(category, word, parts)], w, d


def model_couch(rng) -> Model:
    return _seat_model("couch", float(rng.choice([1.8, 2.0, 2.2])), rng)


def model_armchair(rng) -> Model:
    return _seat_model("armchair", 0.9, rng)


def model_coffee_table(rng) -> Model:
    word = _pick(rng, ("wooden", "brown", "white", "black", "gray"))
    w, d = 1.1, 0.6
    return [("coffee table", word, _table_parts(w, d, 0.42, PALETTE[word]))], w, d


_CHAIR_HALF = 0.22  # metres, half the chair's side
_CHAIR_GAP = 0.05  # metres between a table's edge and its chairs
_CHAIR_REACH = _CHAIR_GAP + 2 * _CHAIR_HALF  # how far chairs stick out from a table's edge


def model_dining_set(rng, compact: bool = False) -> Model:
    """A table with two chairs per long side (and one at each end when long): table + chairs.
    `compact`: a 1.2 m table with one chair at each end only (for narrow rooms)."""
    word = _pick(rng, ("wooden", "brown", "white", "black"))
    chair_word = _pick(rng, (word, "black", "white", "red", "blue"))
    tw, td = (1.2, 0.9) if compact else (float(rng.choice([1.4, 1.6, 1.8])), 0.9)
    pieces = [("table", word, _table_parts(tw, td, 0.75, PALETTE[word]))]
    chair = _chair_parts(PALETTE[chair_word])
    off = _CHAIR_GAP + _CHAIR_HALF
    # (x, z, quarter turns): each chair faces the table, its back (+z local) pointing away
    spots = [] if compact else [(x, -td / 2 - off, 2) for x in (-tw / 4, tw / 4)]
    spots += [] if compact else [(x, td / 2 + off, 0) for x in (-tw / 4, tw / 4)]
    with_ends = compact or tw >= 1.8
    if with_ends:
        spots += [(-tw / 2 - off, 0.0, 3), (tw / 2 + off, 0.0, 1)]
    for x, z, turns in spots:
        pieces.append(("chair", chair_word, [_place_part(p, turns, np.array([x, 0.0, z])) for p in chair]))
    depth = td if compact else td + 2 * _CHAIR_REACH
    return pieces, tw + (2 * _CHAIR_REACH if with_ends else 0.0), depth


def model_desk_set(rng) -> Model:
    """A desk (back to the wall) with a computer screen, and a chair in front facing it."""
    word = _pick(rng, ("wooden", "brown", "white", "black"))
    chair_word = _pick(rng, ("black", "gray", "blue", "red"))
    w, d = 1.2, 0.6
    depth = d + _CHAIR_REACH
    desk_z = depth / 2 - d / 2
    black = PALETTE["black"]
    desk = _table_parts(w, d, 0.75, PALETTE[word])
    desk += [_box(-0.3, 0.3, 0.8, 1.15, d / 2 - 0.15, d / 2 - 0.1, black),
             _box(-0.04, 0.04, 0.75, 0.8, d / 2 - 0.18, d / 2 - 0.08, black)]
    desk = [_place_part(p, 0, np.array([0.0, 0.0, desk_z])) for p in desk]
    chair_z = depth / 2 - d - _CHAIR_GAP - _CHAIR_HALF
    chair = [_place_part(p, 2, np.array([0.0, 0.0, chair_z])) for p in _chair_parts(PALETTE[chair_word])]
    return [("desk", word, desk), ("chair", chair_word, chair)], w, depth


def _cabinet_parts(w, d, h, rgb, n_drawers: int) -> list[Part]:
    parts = [_box(-w / 2, w / 2, 0, h, -d / 2, d / 2, rgb)]
    handle = _shade(rgb, 0.6)
    for k in range(n_drawers):
        y = (k + 0.5) * h / n_drawers
        parts.append(_box(-0.12, 0.12, y - 0.02, y + 0.02, -d / 2 - 0.02, -d / 2, handle))
    return parts


def model_dresser(rng) -> Model:
    word = _pick(rng, ("wooden", "brown", "white", "black"))
    return [("dresser", word, _cabinet_parts(1.2, 0.5, 0.9, PALETTE[word], 3))], 1.2, 0.5


def model_nightstand(rng) -> Model:
    word = _pick(rng, ("wooden", "brown", "white"))
    return [("nightstand", word, _cabinet_parts(0.45, 0.4, 0.55, PALETTE[word], 2))], 0.45, 0.4


def model_cabinet(rng) -> Model:
    word = _pick(rng, ("wooden", "brown", "white", "black", "gray"))
    return [("cabinet", word, _cabinet_parts(1.0, 0.45, 0.9, PALETTE[word], 2))], 1.0, 0.45


def model_shelves(rng) -> Model:
    word = _pick(rng, ("wooden", "brown", "white", "black"))
    rgb, w, d, h = PALETTE[word], 0.9, 0.35, 1.8
    parts = [_box(-w / 2, -w / 2 + 0.03, 0, h, -d / 2, d / 2, rgb),
             _box(w / 2 - 0.03, w / 2, 0, h, -d / 2, d / 2, rgb),
             _box(-w / 2, w / 2, 0, h, d / 2 - 0.02, d / 2, _shade(rgb, 0.75))]
    parts += [_box(-w / 2, w / 2, y, y + 0.03, -d / 2, d / 2, rgb) for y in np.linspace(0.05, h - 0.03, 5)]
    for k, y in enumerate(np.linspace(0.08, 1.25, 4)):  # a few books
        book = PALETTE[("red", "blue", "green", "yellow")[k]]
        parts.append(_box(-0.3 + 0.1 * k, 0.05 + 0.08 * k, y, y + 0.25, -d / 2 + 0.06, d / 2 - 0.04, book))
    return [("shelves", word, parts)], w, d


def model_tv_set(rng) -> Model:
    word = _pick(rng, ("wooden", "brown", "black", "white"))
    w, d = 1.4, 0.45
    stand = _cabinet_parts(w, d, 0.5, PALETTE[word], 1)
    tv = [_box(-0.6, 0.6, 0.6, 1.3, d / 2 - 0.08, d / 2 - 0.02, PALETTE["black"]),
          _box(-0.08, 0.08, 0.5, 0.6, d / 2 - 0.12, d / 2 - 0.02, PALETTE["gray"])]
    return [("cabinet", word, stand), ("tv", "black", tv)], w, d


def model_toilet(rng) -> Model:
    white = PALETTE["white"]
    parts = [_cyl(0, -0.1, 0, 0.4, 0.2, white), _box(-0.2, 0.2, 0.0, 0.8, 0.12, 0.32, white),
             _box(-0.19, 0.19, 0.4, 0.43, -0.32, 0.1, _shade(white, 0.9))]
    return [("toilet", "white", parts)], 0.45, 0.7


def _sink_parts(w, rgb) -> list[Part]:
    d, white = 0.5, PALETTE["white"]
    return [_box(-w / 2, w / 2, 0, 0.82, -d / 2, d / 2, rgb),
            _box(-w / 2 + 0.08, w / 2 - 0.08, 0.82, 0.88, -d / 2 + 0.05, d / 2 - 0.1, white),
            _box(-0.03, 0.03, 0.88, 1.05, d / 2 - 0.1, d / 2 - 0.04, PALETTE["silver"])]


def model_sink(rng) -> Model:
    word = _pick(rng, ("white", "wooden", "gray"))
    return [("sink", "white", _sink_parts(0.7, PALETTE[word]))], 0.7, 0.5


def model_bathtub(rng) -> Model:
    white, w, d, h, t = PALETTE["white"], 1.7, 0.75, 0.55, 0.08
    parts = [_box(-w / 2, w / 2, 0, 0.15, -d / 2, d / 2, white),
             _box(-w / 2, w / 2, 0, h, -d / 2, -d / 2 + t, white),
             _box(-w / 2, w / 2, 0, h, d / 2 - t, d / 2, white),
             _box(-w / 2, -w / 2 + t, 0, h, -d / 2, d / 2, white),
             _box(w / 2 - t, w / 2, 0, h, -d / 2, d / 2, white)]
    return [("bathtub", "white", parts)], w, d


def model_fridge(rng) -> Model:
    word = _pick(rng, ("white", "silver", "gray", "black"))
    rgb, w, d = PALETTE[word], 0.75, 0.7
    parts = [_box(-w / 2, w / 2, 0, 1.8, -d / 2, d / 2, rgb),
             _box(-w / 2, w / 2, 1.18, 1.21, -d / 2 - 0.01, -d / 2, _shade(rgb, 0.6)),
             _box(w / 2 - 0.1, w / 2 - 0.07, 0.6, 1.1, -d / 2 - 0.04, -d / 2, PALETTE["gray"]),
             _box(w / 2 - 0.1, w / 2 - 0.07, 1.3, 1.6, -d / 2 - 0.04, -d / 2, PALETTE["gray"])]
    return [("fridge", word, parts)], w, d


def model_stove(rng) -> Model:
    word = _pick(rng, ("white", "black", "silver"))
    rgb, w, d, black = PALETTE[word], 0.75, 0.65, PALETTE["black"]
    parts = [_box(-w / 2, w / 2, 0, 0.88, -d / 2, d / 2, rgb),
             _box(-w / 2, w / 2, 0.88, 0.9, -d / 2, d / 2, black),
             _box(-0.3, 0.3, 0.2, 0.65, -d / 2 - 0.01, -d / 2, black)]
    parts += [_cyl(x, z, 0.9, 0.92, 0.09, PALETTE["gray"]) for x in (-0.18, 0.18) for z in (-0.14, 0.14)]
    return [("stove", word, parts)], w, d


def model_counter(rng) -> Model:
    word = _pick(rng, ("wooden", "white", "brown", "gray"))
    top = PALETTE[_pick(rng, ("gray", "black", "white", "beige"))]
    w, d = float(rng.choice([1.2, 1.6, 2.0])), 0.6
    parts = _cabinet_parts(w, d, 0.86, PALETTE[word], 2) + [_box(-w / 2, w / 2, 0.86, 0.9, -d / 2 - 0.02, d / 2, top)]
    return [("counter", word, parts)], w, d


def _appliance(category: str, panel) -> Model:
    white, w = PALETTE["white"], 0.6
    parts = [_box(-w / 2, w / 2, 0, 0.85, -w / 2, w / 2, white),
             _box(-0.18, 0.18, 0.25, 0.61, -w / 2 - 0.01, -w / 2, panel),
             _box(-w / 2, w / 2, 0.78, 0.85, -w / 2 - 0.01, -w / 2, PALETTE["gray"])]
    return [(category, "white", parts)], w, w


def model_washer(rng) -> Model:
    return _appliance("washer", PALETTE["black"])


def model_dryer(rng) -> Model:
    return _appliance("dryer", PALETTE["silver"])


def model_plant(rng) -> Model:
    pot_word = _pick(rng, ("brown", "orange", "white", "gray", "black"))
    r = float(rng.choice([0.28, 0.35]))
    parts = [_cyl(0, 0, 0, 0.35, 0.16, PALETTE[pot_word]), _cyl(0, 0, 0.35, 0.55, 0.03, PALETTE["brown"]),
             _sphere(0, 0.55 + r, 0, r, PALETTE["green"])]
    return [("plant", "green", parts)], 2 * r, 2 * r


def model_lamp(rng) -> Model:
    word = _pick(rng, ("white", "beige", "yellow", "orange", "red", "blue"))
    gray = PALETTE["gray"]
    parts = [_cyl(0, 0, 0, 0.04, 0.15, gray), _cyl(0, 0, 0.04, 1.3, 0.02, gray),
             _cyl(0, 0, 1.3, 1.6, 0.2, PALETTE[word])]
    return [("lamp", word, parts)], 0.4, 0.4


def model_rug(rng, room: Rect) -> Model:
    word = _pick(rng, ("red", "blue", "beige", "gray", "green", "brown", "white", "orange"))
    w = float(min(2.4, room.width - 1.6, max(0.8, rng.uniform(1.4, 2.4))))
    d = float(min(1.8, room.depth - 1.6, max(0.8, rng.uniform(1.0, 1.8))))
    w, d = max(w, 0.6), max(d, 0.6)
    return [("rug", word, [_box(-w / 2, w / 2, 0.0, 0.012, -d / 2, d / 2, PALETTE[word])])], w, d


# Room type -> [(model, placement, probability)], placed in this order. Placement: "wall" (back
# against a wall), "corner" (against a wall at one end), "center" (free standing), "floor" (flat,
# never blocks the way; drawn first).
MODELS: dict[str, Callable] = {
    "bed": model_bed, "couch": model_couch, "armchair": model_armchair,
    "coffee table": model_coffee_table, "dining set": model_dining_set, "desk set": model_desk_set,
    "dresser": model_dresser, "nightstand": model_nightstand, "cabinet": model_cabinet,
    "shelves": model_shelves, "tv set": model_tv_set, "toilet": model_toilet, "sink": model_sink,
    "bathtub": model_bathtub, "fridge": model_fridge, "stove": model_stove, "counter": model_counter,
    "washer": model_washer, "dryer": model_dryer, "plant": model_plant, "lamp": model_lamp,
}
# A smaller model tried when a required one finds no valid spot (same categories).
FALLBACK_MODELS = {"dining set": "small dining set"}
MODELS["small dining set"] = lambda rng: model_dining_set(rng, compact=True)
FURNISHING: dict[str, list[tuple[str, str, float]]] = {
    "bedroom": [("rug", "floor", 0.5), ("bed", "wall", 1.0), ("nightstand", "wall", 0.8),
                ("dresser", "wall", 0.7), ("lamp", "corner", 0.6), ("plant", "corner", 0.4),
                ("desk set", "wall", 0.3), ("shelves", "wall", 0.3)],
    "bathroom": [("rug", "floor", 0.4), ("toilet", "wall", 1.0), ("sink", "wall", 1.0),
                 ("bathtub", "corner", 0.85), ("plant", "corner", 0.3)],
    "kitchen": [("fridge", "corner", 1.0), ("stove", "wall", 1.0), ("counter", "wall", 1.0),
                ("sink", "wall", 0.8), ("dining set", "center", 0.5), ("plant", "corner", 0.3)],
    "living room": [("rug", "floor", 0.7), ("couch", "wall", 1.0), ("tv set", "wall", 1.0),
                    ("coffee table", "center", 0.8), ("armchair", "wall", 0.6),
                    ("lamp", "corner", 0.6), ("plant", "corner", 0.7), ("shelves", "wall", 0.5)],
    "dining room": [("rug", "floor", 0.3), ("dining set", "center", 1.0), ("cabinet", "wall", 0.6),
                    ("plant", "corner", 0.6), ("lamp", "corner", 0.4), ("shelves", "wall", 0.3)],
    "office": [("rug", "floor", 0.3), ("desk set", "wall", 1.0), ("shelves", "wall", 0.9),
               ("lamp", "corner", 0.6), ("plant", "corner", 0.6), ("armchair", "wall", 0.3)],
    "hallway": [("rug", "floor", 0.5), ("plant", "corner", 0.7), ("lamp", "corner", 0.4),
                ("plant", "corner", 0.3)],
    "laundry room": [("washer", "wall", 1.0), ("dryer", "wall", 1.0), ("shelves", "wall", 0.6),
                     ("sink", "wall", 0.4), ("plant", "corner", 0.2)],
}


def _categories(model: str) -> set[str]:
    return {category for category, _, _ in MODELS[model](np.random.default_rng(0))[0]}


# Room type -> the object categories every room of that type contains.
REQUIRED_CATEGORIES: dict[str, set[str]] = {
    t: set().union(*(_categories(m) for m, _, p in items if p >= 1.0 and m != "rug"))
    for t, items in FURNISHING.items()}


# -- layout -------------------------------------------------------------------------------------


@dataclass
class _Opening:
    """A doorway as seen from one room: on `side` (0 -z, 1 +x, 2 +z, 3 -x) from lo to hi metres."""

    side: int
    lo: float
    hi: float


@dataclass
class _RoomPlan:
    id: int
    rect: Rect
    type: str = ""
    openings: list[_Opening] = field(default_factory=list)
    blockers: list[Rect] = field(default_factory=list)


def _split_footprint(rng: np.random.Generator) -> tuple[list[Rect], set[int]]:
    """BSP of the footprint; returns the rooms and the indices of hallway strips."""
    lo, hi = FOOTPRINT_RANGE
    width, depth = (round(float(rng.uniform(lo, hi)), 1) for _ in range(2))
    root = Rect(-width / 2, -depth / 2, width / 2, depth / 2)
    n_target = int(np.clip(round(root.area / 20) + int(rng.integers(-1, 2)), *ROOM_COUNT_RANGE))
    pieces, hallways = [root], set()
    if n_target >= 6 and rng.random() < 0.8:
        hw = round(float(rng.uniform(*HALLWAY_WIDTH_RANGE)), 2)
        along_x = root.width >= root.depth  # the strip runs along the longer side
        span = root.depth if along_x else root.width
        start = round(float(rng.uniform(MIN_ROOM_SIDE, span - MIN_ROOM_SIDE - hw)), 2)
        if along_x:
            z = root.z0 + start
            pieces = [Rect(root.x0, root.z0, root.x1, z), Rect(root.x0, z, root.x1, z + hw),
                      Rect(root.x0, z + hw, root.x1, root.z1)]
        else:
            x = root.x0 + start
            pieces = [Rect(root.x0, root.z0, x, root.z1), Rect(x, root.z0, x + hw, root.z1),
                      Rect(x + hw, root.z0, root.x1, root.z1)]
        hallways = {1}
    while len(pieces) < n_target:
        candidates = [i for i, p in enumerate(pieces)
                      if i not in hallways and max(p.width, p.depth) >= 2 * MIN_ROOM_SIDE]
        if not candidates:
            break
        i = max(candidates, key=lambda k: pieces[k].area)
        p = pieces[i]
        along_x = p.width >= p.depth
        length = p.width if along_x else p.depth
        cut = float(np.clip(rng.uniform(0.35, 0.65) * length, MIN_ROOM_SIDE, length - MIN_ROOM_SIDE))
        cut = round(cut, 2)
        if along_x:
            a, b = Rect(p.x0, p.z0, p.x0 + cut, p.z1), Rect(p.x0 + cut, p.z0, p.x1, p.z1)
        else:
            a, b = Rect(p.x0, p.z0, p.x1, p.z0 + cut), Rect(p.x0, p.z0 + cut, p.x1, p.z1)
        pieces[i] = a
        pieces.insert(i + 1, b)
        hallways = {h + 1 if h > i else h for h in hallways}
    return pieces, hallways


def _assign_types(rects: list[Rect], hallways: set[int], rng: np.random.Generator) -> list[str]:
    others = [i for i in range(len(rects)) if i not in hallways]
    extras = list(rng.permutation(_EXTRA_TYPES))
    wanted = list(_CORE_TYPES[: len(others)]) + extras[: max(0, len(others) - len(_CORE_TYPES))]
    wanted.sort(key=lambda t: -_SIZE_RANK[t])
    by_area = sorted(others, key=lambda i: -rects[i].area)
    types = ["hallway"] * len(rects)
    for i, t in zip(by_area, wanted, strict=True):
        types[i] = str(t)
    return types


def _shared_edge(a: Rect, b: Rect) -> tuple[int, float, float] | None:
    """(side of a facing b, lo, hi) of the segment a and b share, or None."""
    eps = 1e-6
    if abs(a.x1 - b.x0) < eps or abs(a.x0 - b.x1) < eps:
        lo, hi = max(a.z0, b.z0), min(a.z1, b.z1)
        return (1 if abs(a.x1 - b.x0) < eps else 3, lo, hi) if hi > lo else None
    if abs(a.z1 - b.z0) < eps or abs(a.z0 - b.z1) < eps:
        lo, hi = max(a.x0, b.x0), min(a.x1, b.x1)
        return (2 if abs(a.z1 - b.z0) < eps else 0, lo, hi) if hi > lo else None
    return None


def _find(parent: list[int], i: int) -> int:
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


def _place_doors(plans: list[_RoomPlan], rng: np.random.Generator) -> list[Door]:
    """Spanning tree of the adjacency graph (bathrooms and laundry rooms tend to be leaves,
    hallways hubs) plus a few extra doors between larger rooms."""
    min_overlap = DOOR_WIDTH_RANGE[0] + 0.3
    edges = []
    for i, a in enumerate(plans):
        for j in range(i + 1, len(plans)):
            shared = _shared_edge(a.rect, plans[j].rect)
            if shared is None or shared[2] - shared[1] < min_overlap:
                continue
            types = (a.type, plans[j].type)
            weight = float(rng.random()) + 1.0 * sum(t in _SMALL_PRIVATE for t in types) \
                - 0.5 * ("hallway" in types)
            edges.append((weight, i, j, shared))
    edges.sort(key=lambda e: e[0])
    parent = list(range(len(plans)))
    chosen = []
    for _weight, i, j, shared in edges:
        ri, rj = _find(parent, i), _find(parent, j)
        if ri != rj:
            parent[ri] = rj
            chosen.append((i, j, shared))
        elif (shared[2] - shared[1] >= 1.6 and rng.random() < 0.25
              and not {plans[i].type, plans[j].type} & set(_SMALL_PRIVATE)):
            chosen.append((i, j, shared))
    if len({_find(parent, i) for i in range(len(plans))}) != 1:
        raise RuntimeError("procgen: room adjacency graph is disconnected (a layout bug)")
    doors = []
    for i, j, (side, lo, hi) in chosen:
        width = float(rng.uniform(DOOR_WIDTH_RANGE[0], min(DOOR_WIDTH_RANGE[1], hi - lo - 0.3)))
        width = float(np.clip(round(width, 2), *DOOR_WIDTH_RANGE))
        centre = float(rng.uniform(lo + 0.15 + width / 2, hi - 0.15 - width / 2))
        opening = _Opening(side, centre - width / 2, centre + width / 2)
        plans[i].openings.append(opening)
        plans[j].openings.append(_Opening((side + 2) % 4, opening.lo, opening.hi))
        r = plans[i].rect
        line = {0: r.z0, 1: r.x1, 2: r.z1, 3: r.x0}[side]
        normal = {0: (0.0, -1.0), 1: (1.0, 0.0), 2: (0.0, 1.0), 3: (-1.0, 0.0)}[side]
        center = [line, 0.0, centre] if side in (1, 3) else [centre, 0.0, line]
        doors.append(Door(id=len(doors), room_ids=(plans[i].id, plans[j].id), center=center,
                          width=width, normal=normal))
    return doors


def _build_room_shell(builder: MeshBuilder, plan: _RoomPlan, jitter: np.ndarray) -> None:
    floor_rgb, pattern, wall_rgb = ROOM_MATERIALS[plan.type]
    builder.add_floor(plan.rect, np.clip(np.asarray(floor_rgb) + jitter, 0, 255), pattern)
    wall = tuple(np.clip(np.asarray(wall_rgb) + jitter, 0, 255).astype(int))
    r, t = plan.rect, WALL_THICKNESS
    for side in range(4):
        along_x = side in (0, 2)
        a, b = (r.x0, r.x1) if along_x else (r.z0, r.z1)
        cuts = sorted((o.lo, o.hi) for o in plan.openings if o.side == side)
        spans, start = [], a
        for lo, hi in cuts:
            spans.append((start, lo, 0.0, WALL_HEIGHT))
            spans.append((lo, hi, DOOR_HEIGHT, WALL_HEIGHT))  # lintel over the doorway
            start = hi
        spans.append((start, b, 0.0, WALL_HEIGHT))
        for s0, s1, y0, y1 in spans:
            if s1 - s0 < 1e-6:
                continue
            if side == 0:
                part = _box(s0, s1, y0, y1, r.z0, r.z0 + t, wall)
            elif side == 2:
                part = _box(s0, s1, y0, y1, r.z1 - t, r.z1, wall)
            elif side == 3:
                part = _box(r.x0, r.x0 + t, y0, y1, s0, s1, wall)
            else:
                part = _box(r.x1 - t, r.x1, y0, y1, s0, s1, wall)
            builder.add_part(part)


# -- furniture placement ------------------------------------------------------------------------


class _Occupancy:
    """A room's 10 cm grid for the placement check: are all doorways still mutually reachable?"""

    def __init__(self, plan: _RoomPlan) -> None:
        r = plan.rect
        self.xs = np.arange(r.x0 + GRID_CELL / 2, r.x1, GRID_CELL)
        self.zs = np.arange(r.z0 + GRID_CELL / 2, r.z1, GRID_CELL)
        self.gx, self.gz = np.meshgrid(self.xs, self.zs)
        margin = WALL_THICKNESS + AGENT_CLEARANCE
        free = ((self.gx > r.x0 + margin) & (self.gx < r.x1 - margin)
                & (self.gz > r.z0 + margin) & (self.gz < r.z1 - margin))
        self.probes = []
        for o in plan.openings:
            zone = _door_zone(plan.rect, o, depth=margin + GRID_CELL, widen=-AGENT_CLEARANCE)
            free |= self._mask(zone)
            mid = (o.lo + o.hi) / 2
            depth = margin + 0.2
            px, pz = {0: (mid, r.z0 + depth), 1: (r.x1 - depth, mid), 2: (mid, r.z1 - depth),
                      3: (r.x0 + depth, mid)}[o.side]
            self.probes.append((int(np.argmin(abs(self.zs - pz))), int(np.argmin(abs(self.xs - px)))))
        self.free = free

    def _mask(self, rect: Rect) -> np.ndarray:
        return (self.gx > rect.x0) & (self.gx < rect.x1) & (self.gz > rect.z0) & (self.gz < rect.z1)

    def allows(self, blockers: list[Rect]) -> bool:
        free = self.free.copy()
        for b in blockers:
            free &= ~self._mask(b.shrink(-AGENT_CLEARANCE))
        labels, _ = ndimage.label(free)
        ids = {int(labels[p]) for p in self.probes}
        if len(ids) != 1 or 0 in ids:
            return False
        return np.count_nonzero(labels == ids.pop()) >= 0.5 * np.count_nonzero(free)


def _door_zone(room: Rect, o: _Opening, depth: float, widen: float) -> Rect:
    lo, hi = o.lo - widen, o.hi + widen
    return {0: Rect(lo, room.z0, hi, room.z0 + depth), 2: Rect(lo, room.z1 - depth, hi, room.z1),
            3: Rect(room.x0, lo, room.x0 + depth, hi), 1: Rect(room.x1 - depth, lo, room.x1, hi)}[o.side]


# wall side -> quarter turns that point the model's back (+z local) at that wall
_TURNS_TO_SIDE = {0: 2, 1: 1, 2: 0, 3: 3}


def _candidate(rng, inner: Rect, placement: str, w: float, d: float) -> tuple[int, float, float] | None:
    """(quarter turns, centre x, centre z) of a random placement, or None if it cannot fit."""
    if placement in ("center", "floor"):
        turns = int(rng.integers(2)) if placement == "center" else 0
        fw, fd = (d, w) if turns % 2 else (w, d)
        if fw > inner.width or fd > inner.depth:
            return None
        jitter = 0.0 if placement == "floor" else 0.3
        cx = (inner.x0 + inner.x1) / 2 + rng.uniform(-jitter, jitter)
        cz = (inner.z0 + inner.z1) / 2 + rng.uniform(-jitter, jitter)
        cx = float(np.clip(cx, inner.x0 + fw / 2, inner.x1 - fw / 2))
        cz = float(np.clip(cz, inner.z0 + fd / 2, inner.z1 - fd / 2))
        return turns, cx, cz
    side = int(rng.integers(4))
    turns = _TURNS_TO_SIDE[side]
    fw, fd = (d, w) if turns % 2 else (w, d)
    along_lo, along_hi, half = ((inner.x0, inner.x1, fw / 2) if side in (0, 2)
                                else (inner.z0, inner.z1, fd / 2))
    across, room_across = (fd, inner.depth) if side in (0, 2) else (fw, inner.width)
    if along_hi - along_lo < 2 * half or across > room_across:
        return None
    if placement == "corner":
        along = along_lo + half if rng.random() < 0.5 else along_hi - half
    else:
        along = float(rng.uniform(along_lo + half, along_hi - half))
    if side == 0:
        return turns, along, inner.z0 + fd / 2
    if side == 2:
        return turns, along, inner.z1 - fd / 2
    if side == 3:
        return turns, inner.x0 + fw / 2, along
    return turns, inner.x1 - fw / 2, along


def _furnish(plan: _RoomPlan, builder: MeshBuilder, objects: list[SceneObject],
             rng: np.random.Generator) -> None:
    occupancy = _Occupancy(plan)
    for name, placement, probability in FURNISHING[plan.type]:
        if rng.random() >= probability:
            continue
        required = probability >= 1.0
        placed = _place_model(plan, name, placement, 200 if required else 30, occupancy,
                              builder, objects, rng)
        if not placed and required and name in FALLBACK_MODELS:
            _place_model(plan, FALLBACK_MODELS[name], placement, 200, occupancy, builder, objects, rng)


def _place_model(plan: _RoomPlan, name: str, placement: str, attempts: int, occupancy: _Occupancy,
                 builder: MeshBuilder, objects: list[SceneObject], rng: np.random.Generator) -> bool:
    """Try `attempts` random spots for model `name`; add it (mesh + objects) at the first valid
    one. Returns whether it was placed."""
    inner = plan.rect.shrink(WALL_THICKNESS + 0.02)
    pieces, w, d = model_rug(rng, inner) if name == "rug" else MODELS[name](rng)
    door_zones = [_door_zone(plan.rect, o, DOOR_ZONE_DEPTH, 0.15) for o in plan.openings]
    for _ in range(attempts):
        spot = _candidate(rng, inner, placement, w, d)
        if spot is None:
            return False
        turns, cx, cz = spot
        fw, fd = (d, w) if turns % 2 else (w, d)
        foot = Rect(cx - fw / 2, cz - fd / 2, cx + fw / 2, cz + fd / 2)
        if placement != "floor":
            if any(foot.intersects(z) for z in door_zones):
                continue
            if any(foot.shrink(-ITEM_GAP).intersects(b) for b in plan.blockers):
                continue
            if not occupancy.allows([*plan.blockers, foot]):
                continue
            plan.blockers.append(foot)
        offset = np.array([cx, 0.0, cz])
        for category, color, parts in pieces:
            placed = [_place_part(p, turns, offset) for p in parts]
            for p in placed:
                builder.add_part(p)
            lows, highs = zip(*(_part_bounds(p) for p in placed), strict=True)
            objects.append(SceneObject(id=len(objects), category=category, color=color,
                                       room_id=plan.id, bbox_min=np.min(lows, axis=0),
                                       bbox_max=np.max(highs, axis=0)))
        return True
    return False


def generate_house(seed: int) -> Scene:
    """A house fully determined by `seed` (a non-negative int); name `house_<seed>`."""
    if int(seed) < 0:
        raise ValueError(f"generate_house: seed must be >= 0, got {seed}")
    rng = np.random.default_rng(int(seed))
    rects, hallways = _split_footprint(rng)
    types = _assign_types(rects, hallways, rng)
    plans = [_RoomPlan(id=i, rect=r, type=t) for i, (r, t) in enumerate(zip(rects, types, strict=True))]
    doors = _place_doors(plans, rng)
    builder = MeshBuilder()
    objects: list[SceneObject] = []
    for plan in plans:
        _build_room_shell(builder, plan, rng.integers(-8, 9, size=3))
    for plan in plans:
        _furnish(plan, builder, objects, rng)
    mesh, colors = builder.build()
    rooms = [Room(id=p.id, type=p.type, polygon=p.rect.polygon(), floor_y=0.0, level=0) for p in plans]
    return Scene(name=f"house_{int(seed):04d}", mesh=mesh, face_colors=colors, rooms=rooms,
                 objects=objects, doors=doors, ceiling_height=WALL_HEIGHT)
