"""WalkableGrid: floors, clearance, steps, islands, snapping, sampling, segments, persistence."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from waypoint_vln.fileio import DataFileError
from waypoint_vln.sim.navmesh import SnapError, WalkableGrid


def test_box_room_walkable_area_is_the_floor_minus_the_radius_margin(room_grid, mesh_kit):
    inner = 4.0 - 2 * mesh_kit.wall_thickness
    area = room_grid.walkable.sum() * room_grid.cell ** 2
    # The margin to the walls is the agent radius (0.1 m), conservative by at most one cell.
    assert (inner - 2 * 0.16) ** 2 <= area <= (inner - 2 * 0.1) ** 2
    assert room_grid.is_navigable([0.0, 0.0, 0.0])
    assert room_grid.is_navigable([inner / 2 - 0.17, 0.0, 0.0])
    assert not room_grid.is_navigable([inner / 2 - 0.09, 0.0, 0.0])
    assert not room_grid.is_navigable([10.0, 0.0, 0.0])
    assert len(room_grid.island_sizes) == 1
    assert np.allclose(room_grid.floor_y[room_grid.walkable], 0.0, atol=1e-4)


def test_ceiling_does_not_hide_the_floor(room_grid):
    # The fixture room has a ceiling slab; the floor beneath it is still found.
    row, col = room_grid.world_to_cell(np.array([0.0, 0.0, 0.0]))
    assert abs(room_grid.floor_y[row, col]) < 1e-4


def test_furniture_blocks_and_steps(furnished_grid):
    grid = furnished_grid
    main = grid.largest_island
    assert grid.island_of([0.0, 0.0, 0.0]) == main
    # Under the table (top at 0.75 m): not part of the floor the agent walks on.
    assert grid.island_of([-1.5, 0.0, -1.5]) != main
    # Next to a table leg (within the radius): blocked.
    assert not grid.is_navigable([-2.0 + 0.025, 0.0, -2.0 - 0.08])
    # A 0.1 m platform is climbable: on the main island, floor at its top.
    assert grid.island_of([1.5, 0.0, -1.5]) == main
    row, col = grid.world_to_cell(np.array([1.5, 0.0, -1.5]))
    assert abs(grid.floor_y[row, col] - 0.1) < 1e-3
    # A 0.5 m box is not: its footprint is off the main island, its edge blocked on the floor side.
    assert grid.island_of([1.5, 0.0, 1.5]) != main
    assert not grid.is_navigable([0.95, 0.0, 1.5])
    assert grid.is_navigable([0.8, 0.0, 1.5])


def test_low_overhang_blocks_but_high_one_does_not():
    floor = trimesh.creation.box(extents=(4, 0.05, 4))
    floor.apply_translation((0, -0.025, 0))
    low = trimesh.creation.box(extents=(1, 0.05, 1))          # bottom at 1.2 m: blocks
    low.apply_translation((-1, 1.225, 0))
    high = trimesh.creation.box(extents=(1, 0.05, 1))         # bottom at 1.6 m: clear
    high.apply_translation((1, 1.625, 0))
    grid = WalkableGrid.from_mesh(trimesh.util.concatenate([floor, low, high]))
    assert not grid.is_navigable([-1.0, 0.0, 0.0])
    assert grid.is_navigable([1.0, 0.0, 0.0])


def test_disconnected_rooms_are_separate_islands(two_rooms):
    grid = WalkableGrid.from_mesh(two_rooms)
    a, b = grid.island_of([1.5, 0.0, 1.5]), grid.island_of([5.5, 0.0, 1.5])
    assert a >= 0 and b >= 0 and a != b
    assert grid.island_of([3.5, 0.0, 1.5]) == -1
    rng = np.random.default_rng(0)
    points = [grid.sample_navigable_point(rng, island=b) for _ in range(50)]
    assert all(grid.island_of(p) == b for p in points)
    with pytest.raises(ValueError, match="no island"):
        grid.sample_navigable_point(rng, island=99)


def test_sampled_points_are_walkable_and_deterministic(furnished_grid):
    first = [furnished_grid.sample_navigable_point(np.random.default_rng(3)) for _ in range(2)]
    assert np.array_equal(first[0], first[1])
    rng = np.random.default_rng(1)
    points = np.array([furnished_grid.sample_navigable_point(rng) for _ in range(500)])
    assert np.all(furnished_grid.is_navigable(points))
    assert {furnished_grid.island_of(p) for p in points} == {furnished_grid.largest_island}
    assert points[:, 0].std() > 1.0   # spread over the room, not one cell


def test_snap_point(room_grid):
    snapped = room_grid.snap_point([1.95, 0.7, 0.0])
    assert room_grid.is_navigable(snapped)
    assert abs(snapped[0] - 1.95) < 0.3 and abs(snapped[2]) < 0.06
    assert abs(snapped[1]) < 1e-4                      # y moved to the floor
    inside = np.array([0.3, 0.9, -0.2])
    assert np.allclose(room_grid.snap_point(inside), [0.3, 0.0, -0.2], atol=1e-4)
    with pytest.raises(SnapError, match=r"\[9\.0, 0\.0, 9\.0\]"):
        room_grid.snap_point([9.0, 0.0, 9.0])
    with pytest.raises(SnapError, match="non-finite"):
        room_grid.snap_point([np.nan, 0.0, 0.0])


def test_segment_is_walkable(two_rooms):
    grid = WalkableGrid.from_mesh(two_rooms)
    assert grid.segment_is_walkable([0.5, 0, 0.5], [2.5, 0, 2.5])
    assert not grid.segment_is_walkable([1.5, 0, 1.5], [5.5, 0, 1.5])
    assert grid.segment_is_walkable([1.0, 0, 1.0], [1.0, 0, 1.0])


def test_cell_coordinates_round_trip(room_grid):
    rows, cols = np.array([3, 40, 70]), np.array([5, 41, 60])
    world = room_grid.cell_to_world(rows, cols)
    back = room_grid.world_to_cell(world + room_grid.cell * 0.49)
    assert np.array_equal(back[0], rows) and np.array_equal(back[1], cols)


def test_save_load_round_trip(tmp_path, furnished_grid):
    path = furnished_grid.save(tmp_path / "room.navgrid.npz")
    loaded = WalkableGrid.load(path)
    assert np.array_equal(loaded.walkable, furnished_grid.walkable)
    assert np.array_equal(loaded.islands, furnished_grid.islands)
    assert np.allclose(loaded.floor_y, furnished_grid.floor_y, equal_nan=True)
    assert loaded.cell == furnished_grid.cell and np.allclose(loaded.origin, furnished_grid.origin)
    assert loaded.params == furnished_grid.params
    corrupt = tmp_path / "corrupt.navgrid.npz"
    corrupt.write_bytes(b"not a zip file")
    with pytest.raises(DataFileError, match="corrupt.navgrid.npz"):
        WalkableGrid.load(corrupt)


def test_bad_input_is_a_clear_error(box_room):
    with pytest.raises(ValueError, match="no triangles"):
        WalkableGrid.from_mesh(trimesh.Trimesh())
    with pytest.raises(ValueError, match="agent_radius"):
        WalkableGrid.from_mesh(box_room, agent_radius=-1)
    with pytest.raises(ValueError, match="max_climb"):
        WalkableGrid.from_mesh(box_room, agent_height=0.1, max_climb=0.2)
    stray = trimesh.util.concatenate([box_room, trimesh.creation.box(extents=(0.1, 0.1, 0.1))])
    stray.vertices[-8:] += [500.0, 0.0, 500.0]
    with pytest.raises(ValueError, match="stray far-away geometry"):
        WalkableGrid.from_mesh(stray)


@pytest.mark.parametrize("seed", [0, 6])
def test_procedural_house_rooms_are_connected(seed):
    from matplotlib.path import Path

    from waypoint_vln.builtin.layout import generate_house

    scene = generate_house(seed)
    grid = WalkableGrid.from_mesh(scene.mesh)
    main = grid.islands == grid.largest_island
    assert main.sum() > 0.8 * grid.walkable.sum()
    centres = grid.cell_to_world(*np.nonzero(main))[:, [0, 2]]
    for room in scene.rooms:
        inside = Path(room.polygon).contains_points(centres)
        assert inside.sum() * grid.cell ** 2 > 0.5, f"room {room.id} ({room.type}) is not reachable"


def test_generated_stage_scene_has_walkable_area(stage_scene_file):
    """The 8 x 6 m room less its 1 x 1.5 m pillar, eroded by the agent radius, is one island."""
    from waypoint_vln.sim.scene import Scene

    grid = WalkableGrid.from_mesh(Scene.load(stage_scene_file).mesh)
    largest_area = grid.island_sizes[grid.largest_island] * grid.cell ** 2
    assert 30.0 < largest_area < 7.8 * 5.8 - 1.5
    assert grid.island_of(np.array([0.0, 0.0, 2.0])) == grid.largest_island
    assert grid.island_of(np.array([1.5, 0.0, 0.0])) != grid.largest_island  # the pillar


@pytest.mark.parametrize("name, min_area", [("simple_room", 50.0), ("stage_floor1", 1000.0)])
def test_shared_glb_scenes_have_walkable_area(name, min_area, external_scenes_dir):
    from waypoint_vln.sim.scene import Scene

    scene = Scene.load(external_scenes_dir / f"{name}.glb")
    grid = WalkableGrid.from_mesh(scene.mesh)
    largest_area = grid.island_sizes[grid.largest_island] * grid.cell ** 2
    assert largest_area > min_area
    point = grid.sample_navigable_point(np.random.default_rng(0))
    assert grid.is_navigable(point) and np.isfinite(point[1])
