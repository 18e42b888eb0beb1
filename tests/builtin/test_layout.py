"""Procedural houses: determinism, layout sizes, room types and furniture, doors, reachability."""

from __future__ import annotations

import numpy as np
import pytest

from waypoint_vln.builtin.furniture import REQUIRED_CATEGORIES
from waypoint_vln.builtin.layout import (
    DOOR_WIDTH_RANGE,
    FOOTPRINT_RANGE,
    ROOM_COUNT_RANGE,
    ROOM_TYPES,
    WALL_HEIGHT,
    generate_house,
)
from waypoint_vln.data.vocab import r2r_vocab
from waypoint_vln.sim.colors import PALETTE
from waypoint_vln.sim.navmesh import WalkableGrid
from waypoint_vln.sim.scene import Scene

SEEDS = range(12)


@pytest.fixture(scope="module")
def houses() -> dict[int, Scene]:
    return {seed: generate_house(seed) for seed in SEEDS}


def _annotations(scene: Scene) -> list:
    return [[r.to_json() for r in scene.rooms], [o.to_json() for o in scene.objects],
            [d.to_json() for d in scene.doors]]


def test_same_seed_same_house(houses):
    again = generate_house(3)
    np.testing.assert_array_equal(again.mesh.triangles, houses[3].mesh.triangles)
    np.testing.assert_array_equal(again.face_colors, houses[3].face_colors)
    assert _annotations(again) == _annotations(houses[3])
    assert again.name == houses[3].name == "house_0003"


def test_different_seeds_differ(houses):
    layouts = {tuple(np.round(h.bounds.ravel(), 3)) for h in houses.values()}
    assert len(layouts) == len(houses)
    assert _annotations(houses[0]) != _annotations(houses[1])


def test_footprint_room_count_and_tiling(houses):
    for seed, house in houses.items():
        extent = house.bounds[1] - house.bounds[0]
        assert FOOTPRINT_RANGE[0] - 1e-6 <= extent[0] <= FOOTPRINT_RANGE[1] + 1e-6, seed
        assert FOOTPRINT_RANGE[0] - 1e-6 <= extent[2] <= FOOTPRINT_RANGE[1] + 1e-6, seed
        assert ROOM_COUNT_RANGE[0] <= len(house.rooms) <= ROOM_COUNT_RANGE[1], seed
        assert sum(r.area for r in house.rooms) == pytest.approx(extent[0] * extent[2], rel=1e-6)
        assert house.bounds[1, 1] == pytest.approx(WALL_HEIGHT)
        assert house.ceiling_height == WALL_HEIGHT
        assert 1_000 <= len(house.mesh.faces) <= 30_000, seed
    counts = [len(h.rooms) for h in houses.values()]
    assert min(counts) < max(counts)  # sizes vary with the seed


def test_room_types_and_required_furniture(houses):
    seen_types = set()
    for seed, house in houses.items():
        types = [r.type for r in house.rooms]
        seen_types.update(types)
        assert set(types) <= set(ROOM_TYPES), seed
        for core in ("bedroom", "bathroom", "kitchen", "living room"):
            assert core in types, (seed, core)
        for room in house.rooms:
            categories = {o.category for o in house.objects_in(room.id)}
            missing = REQUIRED_CATEGORIES[room.type] - categories
            assert not missing, (seed, room.type, missing)
    assert "hallway" in seen_types and len(seen_types) >= 7


def test_names_are_r2r_words(houses):
    vocab = r2r_vocab()
    words = {w for h in houses.values() for r in h.rooms for w in r.type.split()}
    words |= {w for h in houses.values() for o in h.objects for w in (*o.category.split(), o.color)}
    words |= set(PALETTE)
    assert not vocab.unknown_words(" ".join(sorted(words)))


def test_objects_stand_in_their_rooms(houses):
    for house in houses.values():
        for obj in house.objects:
            room = house.room(obj.room_id)
            lo, hi = room.polygon.min(axis=0), room.polygon.max(axis=0)
            assert np.all(obj.bbox_min[[0, 2]] >= lo - 1e-6) and np.all(obj.bbox_max[[0, 2]] <= hi + 1e-6)
            assert obj.bbox_min[1] >= -1e-9 and obj.bbox_max[1] <= WALL_HEIGHT
            assert obj.color in PALETTE


def _root(parent: dict[int, int], i: int) -> int:
    while parent[i] != i:
        i = parent[i]
    return i


def test_doors_connect_every_room(houses):
    for seed, house in houses.items():
        parent = {r.id: r.id for r in house.rooms}
        for door in house.doors:
            assert DOOR_WIDTH_RANGE[0] - 1e-9 <= door.width <= DOOR_WIDTH_RANGE[1] + 1e-9
            a, b = door.room_ids
            # the door lies on the boundary between its two rooms
            step = np.array([door.normal[0], 0.0, door.normal[1]]) * 0.2
            assert house.room_at(*(door.center - step)[[0, 2]]).id == a
            assert house.room_at(*(door.center + step)[[0, 2]]).id == b
            parent[_root(parent, a)] = _root(parent, b)
        assert len({_root(parent, r.id) for r in house.rooms}) == 1, seed
        assert len(house.doors) >= len(house.rooms) - 1


@pytest.mark.parametrize("seed", [0, 5])
def test_every_room_reachable_on_the_walkable_grid(seed, houses):
    house = houses[seed]
    grid = WalkableGrid.from_mesh(house.mesh)
    for door in house.doors:
        assert grid.island_of(door.center) == grid.largest_island, (seed, door.id)
    rows, cols = np.nonzero(grid.islands == grid.largest_island)
    points = grid.cell_to_world(rows, cols)
    for room in house.rooms:  # procedural rooms are rectangles
        (x0, z0), (x1, z1) = room.polygon.min(axis=0), room.polygon.max(axis=0)
        inside = ((points[:, 0] > x0) & (points[:, 0] < x1) & (points[:, 2] > z0) & (points[:, 2] < z1))
        area = np.count_nonzero(inside) * grid.cell**2
        assert area >= 0.3 * room.area, (seed, room.type, area, room.area)


def test_negative_seed_is_rejected():
    with pytest.raises(ValueError, match="seed"):
        generate_house(-1)


def test_house_survives_save_and_load(tmp_path, houses):
    loaded = Scene.load(houses[2].save(tmp_path / "h.glb"))
    assert _annotations(loaded) == _annotations(houses[2])
    np.testing.assert_allclose(loaded.mesh.triangles, houses[2].mesh.triangles, atol=1e-5)
