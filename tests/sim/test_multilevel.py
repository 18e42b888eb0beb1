"""Two storeys joined by stairs (tests/meshes.two_storey_house): levels, cross-floor geodesics
and shortest paths, motion up and down the stairs, and a plain two-storey .glb."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from meshes import STAIRS_X0, STAIRS_X1, STAIRS_Z, STEP_RISE, STOREY_HEIGHT, two_storey_house

from waypoint_vln.sim.agent import AgentState, move_forward_path
from waypoint_vln.sim.geodesic import GeodesicOracle
from waypoint_vln.sim.navmesh import WalkableGrid
from waypoint_vln.sim.scene import Scene
from waypoint_vln.sim.simulator import Simulator

GROUND_START = np.array([0.5, 0.0, 0.6])         # at the foot of the stairs
UPPER_GOAL = np.array([6.5, STOREY_HEIGHT, 0.6])  # beyond the top of the stairs
FAR_GROUND = np.array([6.5, 0.0, 3.0])            # ground floor, under the upper floor
FAR_UPPER = np.array([0.5, STOREY_HEIGHT, 3.0])   # upper floor, above the start's side


@pytest.fixture(scope="module")
def house_mesh() -> trimesh.Trimesh:
    return trimesh.util.concatenate(two_storey_house())


@pytest.fixture(scope="module")
def house(house_mesh):
    grid = WalkableGrid.from_mesh(house_mesh)
    return grid, GeodesicOracle(grid)


def surface_length(*points) -> float:
    """Length along the floor of the house between consecutive points on the line z = const
    through the stairs: flat parts horizontal, the stairs along their pitch line."""
    total = 0.0
    for a, b in zip(points[:-1], points[1:], strict=True):
        lo, hi = sorted((a[0], b[0]))
        on_stairs = max(0.0, min(hi, STAIRS_X1) - max(lo, STAIRS_X0))
        total += (hi - lo - on_stairs) + on_stairs * math.hypot(1.0, STOREY_HEIGHT / (STAIRS_X1 - STAIRS_X0))
    return total


def test_two_levels_joined_by_the_stairs(house):
    grid, _ = house
    assert grid.levels == 2                      # the roof is not a level: no stairs lead there
    ground, upper = (grid.floor_y[k * grid.level_rows:(k + 1) * grid.level_rows][
        grid.walkable[k * grid.level_rows:(k + 1) * grid.level_rows]] for k in range(2))
    assert np.isclose(np.median(ground), 0.0) and np.isclose(np.median(upper), STOREY_HEIGHT)
    twins = grid.cell_to_world(*np.unravel_index(grid.twins[:, 0], grid.shape))
    assert len(twins) > 100
    assert np.all((twins[:, 0] > STAIRS_X0) & (twins[:, 0] < STAIRS_X1))            # only stairs
    assert np.all((twins[:, 2] > STAIRS_Z[0]) & (twins[:, 2] < STAIRS_Z[1]))
    assert grid.island_of(GROUND_START) == grid.island_of(UPPER_GOAL) == grid.largest_island
    assert grid.level_of(grid.world_to_cell(FAR_GROUND)[0]) == 0
    assert grid.level_of(grid.world_to_cell(FAR_UPPER)[0]) == 1
    assert np.isclose(grid.snap_point(FAR_UPPER + [0, 0.3, 0])[1], STOREY_HEIGHT)


def test_a_one_storey_room_keeps_one_level(room_grid, furnished_grid):
    assert room_grid.levels == 1 and len(room_grid.twins) == 0
    assert furnished_grid.levels == 1


def test_cross_floor_geodesic_is_the_surface_length(house):
    _, oracle = house
    expected = surface_length(GROUND_START, UPPER_GOAL)   # 6.9 m: 6 m in plan
    for a, b in ((GROUND_START, UPPER_GOAL), (UPPER_GOAL, GROUND_START)):
        assert oracle.geodesic_distance(a, b) == pytest.approx(expected, rel=0.03)
    # Straight below the goal, reached only via the foot of the stairs (x < STAIRS_X0): 11.5 m
    # at least (on the ground in plan, then the way up); the detour around the stairs is short.
    below = UPPER_GOAL - [0, STOREY_HEIGHT, 0]
    foot = np.array([STAIRS_X0, 0.0, UPPER_GOAL[2]])
    least = (below[0] - foot[0]) + surface_length(foot, UPPER_GOAL)
    assert least - 0.1 < oracle.geodesic_distance(below, UPPER_GOAL) < least + 1.0


@pytest.mark.parametrize("start, goal", [(FAR_GROUND, FAR_UPPER), (FAR_UPPER, FAR_GROUND)])
def test_shortest_path_goes_via_the_stairs(house, start, goal):
    grid, oracle = house
    path = oracle.shortest_path(start, goal)
    assert len(path) >= 3
    assert np.allclose(path[0], start, atol=1e-6) and np.allclose(path[-1], goal, atol=1e-6)
    assert grid.segments_are_walkable(path[:-1], path[1:]).all()
    # Walk the polyline densely along the surface: it climbs the stairs, step by step.
    dense = np.vstack([a + np.linspace(0, 1, 200)[:, None] * (b - a) for a, b in zip(path[:-1], path[1:], strict=True)])
    heights = grid.floor_y[grid.surface_cells(dense)]
    assert np.all(np.abs(np.diff(heights)) <= STEP_RISE + 1e-4)
    on_stairs = (dense[:, 0] > STAIRS_X0) & (dense[:, 0] < STAIRS_X1) & (dense[:, 2] < STAIRS_Z[1])
    assert on_stairs.any() and np.isclose(heights[0], start[1]) and np.isclose(heights[-1], goal[1])
    length = float(np.linalg.norm(np.diff(path[:, [0, 2]], axis=0), axis=1).sum())
    assert length <= oracle.geodesic_distance(start, goal) + 0.1   # in plan, shorter than on the surface


def test_no_segment_through_a_ceiling(house):
    grid, _ = house
    assert not grid.segment_is_walkable(FAR_GROUND, FAR_GROUND + [0.5, STOREY_HEIGHT, 0])
    assert not grid.segment_is_walkable(GROUND_START + [0, 0, 2.4], FAR_UPPER)
    assert grid.segment_is_walkable(FAR_UPPER, FAR_UPPER + [4.0, 0, 0])


@pytest.mark.parametrize("sliding", [False, True])
def test_motion_up_and_down_the_stairs(house, sliding):
    grid, _ = house
    state, heights = AgentState(GROUND_START, -math.pi / 2), []   # facing +x, up the stairs
    for _ in range(24):                                             # 6 m in plan, to x = 6.5
        state, collided, visited = move_forward_path(grid, state, 0.25, sliding)
        heights += list(visited[:, 1])
        assert not collided
    assert np.isclose(state.position[1], STOREY_HEIGHT) and state.position[0] > STAIRS_X1
    assert np.all(np.diff(heights) >= -1e-6) and np.all(np.diff(heights) <= STEP_RISE + 1e-4)
    state = AgentState(state.position, math.pi / 2)                # back down
    for _ in range(30):
        state, collided, visited = move_forward_path(grid, state, 0.25, sliding)
    assert np.isclose(state.position[1], 0.0) and state.position[0] < STAIRS_X0
    assert collided        # stopped by (or slid along) the west wall at the foot of the stairs


def test_sliding_along_the_stair_wall_climbs(house):
    grid, _ = house
    state = AgentState(GROUND_START, -math.pi / 2 + 0.3)           # into the south wall
    for _ in range(40):
        state, _ = move_forward_path(grid, state, 0.25, True)[:2]
    assert np.isclose(state.position[1], STOREY_HEIGHT)
    stuck = AgentState(GROUND_START, -math.pi / 2 + 0.3)
    for _ in range(40):
        stuck, _ = move_forward_path(grid, stuck, 0.25, False)[:2]
    assert stuck.position[1] < STOREY_HEIGHT / 2                   # without sliding it stops


def test_random_moves_stay_on_the_walkable_surface(house):
    grid, _ = house
    rng = np.random.default_rng(3)
    state = AgentState(GROUND_START, 0.0)
    levels = set()
    for _ in range(3000):
        state = AgentState(state.position, rng.uniform(-math.pi, math.pi))
        state, _, visited = move_forward_path(grid, state, float(rng.choice([0.25, 0.5, 1.0])), True)
        rows, cols = grid.surface_cells(visited)
        assert grid.walkable[rows, cols].all()
        assert np.all(np.abs(np.diff(grid.floor_y[rows, cols])) <= STEP_RISE + 1e-4)
        assert grid.is_navigable(state.position)
        levels.add(int(grid.level_of(grid.world_to_cell(state.position)[0])))
    assert levels == {0, 1}


def test_save_load_keeps_the_levels(house, tmp_path):
    grid, _ = house
    loaded = WalkableGrid.load(grid.save(tmp_path / "two_storeys.npz"))
    assert loaded.levels == 2 and np.array_equal(loaded.twins, grid.twins)
    assert np.array_equal(loaded.islands, grid.islands)


def test_plain_two_storey_glb_is_navigated_across_floors(house_mesh, tmp_path):
    path = tmp_path / "two_storeys.glb"
    house_mesh.export(path)
    scene = Scene.load(path)
    assert not scene.rooms
    sim = Simulator.from_scene_file(path)
    assert sim.grid.levels == 2
    assert sim.geodesic_distance(GROUND_START, UPPER_GOAL) == pytest.approx(
        surface_length(GROUND_START, UPPER_GOAL), rel=0.03)
    sim.set_state(GROUND_START, -math.pi / 2)
    for _ in range(30):
        sim.move_forward(0.25)
    assert np.isclose(sim.state.position[1], STOREY_HEIGHT)
    route = sim.shortest_path(FAR_GROUND, FAR_UPPER)
    assert len(route) and np.isclose(route[-1][1], STOREY_HEIGHT)
    assert sim.grid.segments_are_walkable(route[:-1], route[1:]).all()


def test_maps_draw_each_floor(house, house_mesh, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from waypoint_vln.sim.maps import BLOCKED_RGBA, draw_scene_map

    grid, _ = house
    scene = Scene(name="two_storeys", mesh=house_mesh)
    shown = []
    for level in range(grid.levels):
        fig, ax = plt.subplots()
        draw_scene_map(ax, scene, grid, level=level)
        rgba = ax.images[0].get_array()
        shown.append(~np.isclose(rgba[..., 3], BLOCKED_RGBA[3]))
        plt.close(fig)
    block = slice(0, grid.level_rows)
    assert shown[0].shape == (grid.level_rows, grid.shape[1])
    assert np.array_equal(shown[0], grid.walkable[block])
    assert np.array_equal(shown[1], grid.walkable[grid.level_rows:])
    assert not np.array_equal(shown[0], shown[1])
