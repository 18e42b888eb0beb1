"""Agent pose conventions and collision-aware motion (stop at walls, sliding, never off the grid)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from waypoint_vln.geometry import wrap_angle
from waypoint_vln.sim.agent import (
    SUBSTEP_CELLS,
    AgentState,
    forward_vector,
    heading_to_quaternion,
    move_forward,
    move_forward_path,
    quaternion_to_heading,
    turn,
)
from waypoint_vln.sim.navmesh import WalkableGrid


def wall_z(grid: WalkableGrid) -> float:
    """z of the last walkable cell centre on the -z side of the box room, along x = 0."""
    rows, _ = np.nonzero(grid.walkable)
    return float(grid.cell_to_world(rows.min(), 0)[2])


def test_heading_conventions():
    assert np.allclose(forward_vector(0.0), [0, 0, -1])
    assert np.allclose(forward_vector(math.pi / 2), [-1, 0, 0])     # turning left from -z faces -x
    assert heading_to_quaternion(0.0) == [0.0, 0.0, 0.0, 1.0]
    assert np.allclose(heading_to_quaternion(math.pi), [0, 1, 0, 0], atol=1e-12)


def test_quaternion_round_trip():
    for h in np.random.default_rng(0).uniform(-math.pi, math.pi, 200):
        assert quaternion_to_heading(heading_to_quaternion(h)) == pytest.approx(h, abs=1e-9)
    # -q is the same rotation; an unnormalised quaternion is accepted.
    q = -2.0 * np.array(heading_to_quaternion(1.0))
    assert quaternion_to_heading(q) == pytest.approx(1.0)
    # A VLN-CE start_rotation (R2R val_unseen style): rotation about +y only.
    assert quaternion_to_heading([0, 0.7071068, 0, 0.7071068]) == pytest.approx(math.pi / 2, abs=1e-6)
    assert AgentState([0, 0, 0], 0.5).rotation == pytest.approx(heading_to_quaternion(0.5))


def test_bad_quaternion_is_a_clear_error():
    with pytest.raises(ValueError, match="quaternion"):
        quaternion_to_heading([0, 0, 0])
    with pytest.raises(ValueError, match="quaternion"):
        quaternion_to_heading([0, 0, 0, 0])
    with pytest.raises(ValueError, match="straight up or down"):
        quaternion_to_heading([math.sin(math.pi / 4), 0, 0, math.cos(math.pi / 4)])


def test_turn_wraps_and_keeps_position():
    state = AgentState([1.0, 0.0, 2.0], 3.0)
    turned = turn(state, 0.5)
    assert turned.heading == pytest.approx(wrap_angle(3.5))
    assert -math.pi < turned.heading <= math.pi
    assert np.array_equal(turned.position, state.position)
    assert wrap_angle(-math.pi) == math.pi


def test_free_move_travels_exactly(room_grid):
    state, collided = move_forward(room_grid, AgentState([0.0, 0.0, 0.5], 0.0), 0.25, False)
    assert not collided
    assert np.allclose(state.position, [0.0, 0.0, 0.25], atol=1e-6)
    back, collided = move_forward(room_grid, state, -0.25, False)
    assert not collided and np.allclose(back.position, [0.0, 0.0, 0.5], atol=1e-6)


def test_without_sliding_the_agent_stops_at_the_wall(room_grid):
    start = AgentState([0.0, 0.0, 0.0], 0.0)
    state, collided = move_forward(room_grid, start, 5.0, allow_sliding=False)
    assert collided
    assert room_grid.is_navigable(state.position)
    # Stopped within one sub-step (cell / 2) of the last walkable cell, straight ahead.
    assert state.position[2] == pytest.approx(wall_z(room_grid), abs=room_grid.cell)
    assert state.position[0] == pytest.approx(0.0)
    # At 45 deg it also stops at the first collision, on its own line.
    state, collided = move_forward(room_grid, AgentState([0.0, 0.0, 0.0], math.pi / 4), 5.0, False)
    assert collided and room_grid.is_navigable(state.position)
    assert state.position[0] == pytest.approx(state.position[2], abs=1e-9)


def test_with_sliding_the_agent_glides_along_a_wall_hit_at_45_deg(room_grid):
    z_wall = wall_z(room_grid)
    start = AgentState([0.0, 0.0, z_wall + 0.2], math.pi / 4)      # wall 0.2 m ahead-left
    stopped, _ = move_forward(room_grid, start, 1.0, allow_sliding=False)
    slid, collided = move_forward(room_grid, start, 1.0, allow_sliding=True)
    assert collided and room_grid.is_navigable(slid.position)
    # Along the wall it keeps the full x component of the motion (1 m * sin 45 deg).
    assert slid.position[0] == pytest.approx(-math.sqrt(0.5), abs=room_grid.cell)
    assert slid.position[2] == pytest.approx(z_wall, abs=room_grid.cell)
    assert abs(slid.position[0]) > abs(stopped.position[0]) + 0.4
    # Head-on (90 deg) there is nothing to slide along.
    head_on, collided = move_forward(room_grid, AgentState([0.0, 0.0, z_wall + 0.1], 0.0), 1.0, True)
    assert collided and head_on.position[0] == pytest.approx(0.0)


def test_sliding_into_a_corner_stops_there(room_grid):
    state, collided = move_forward(room_grid, AgentState([0.0, 0.0, 0.0], math.pi / 4), 10.0, True)
    assert collided and room_grid.is_navigable(state.position)
    rows, cols = np.nonzero(room_grid.walkable)
    corner = room_grid.cell_to_world(rows.min(), cols.min())
    assert np.allclose(state.position[[0, 2]], corner[[0, 2]], atol=room_grid.cell)


def test_y_follows_the_floor(furnished_grid):
    # Walk onto the 0.1 m platform (x, z in [1, 2] x [-2, -1]) from the floor.
    state, _ = move_forward(furnished_grid, AgentState([1.5, 0.0, 0.0], 0.0), 1.5, False)
    assert state.position[2] == pytest.approx(-1.5)
    assert state.position[1] == pytest.approx(0.1, abs=1e-3)


def test_start_off_the_grid_is_snapped(room_grid):
    state, _ = move_forward(room_grid, AgentState([1.97, 0.0, 0.0], 0.0), 0.0, False)
    assert room_grid.is_navigable(state.position)


@pytest.mark.parametrize("sliding", [False, True])
def test_ten_thousand_random_moves_never_leave_the_walkable_area(furnished_grid, sliding):
    grid = furnished_grid
    rng = np.random.default_rng(11 + sliding)
    state = AgentState(grid.sample_navigable_point(rng), 0.0)
    island = grid.island_of(state.position)
    positions = np.empty((10_000, 3))
    collisions = 0
    for i in range(10_000):
        state = turn(state, rng.uniform(-math.pi, math.pi))
        state, collided = move_forward(grid, state, float(rng.choice([0.25, rng.uniform(0.0, 3.0)])), sliding)
        positions[i] = state.position
        collisions += collided
    assert np.all(grid.is_navigable(positions))
    assert {grid.island_of(p) for p in positions[::50]} == {island}
    assert np.allclose(positions[:, 1], grid.cell_to_world(*grid.world_to_cell(positions))[:, 1])
    assert 500 < collisions < 9_500       # the walls and furniture were actually hit


def test_non_finite_distance_is_a_clear_error(room_grid):
    with pytest.raises(ValueError, match="distance"):
        move_forward(room_grid, AgentState([0, 0, 0], 0.0), math.nan, False)


@pytest.mark.parametrize("sliding", [False, True])
def test_move_forward_path_lists_the_sub_steps_taken(furnished_grid, sliding):
    rng = np.random.default_rng(4)
    blocked = 0
    for _ in range(200):
        state = AgentState(furnished_grid.sample_navigable_point(rng), float(rng.uniform(-math.pi, math.pi)))
        distance = float(rng.uniform(0.1, 4.0))
        end, collided, visited = move_forward_path(furnished_grid, state, distance, sliding)
        same_end, same_collided = move_forward(furnished_grid, state, distance, sliding)
        np.testing.assert_array_equal(end.position, same_end.position)
        assert collided == same_collided and end.heading == state.heading
        np.testing.assert_allclose(visited[0][[0, 2]], state.position[[0, 2]])
        np.testing.assert_array_equal(visited[-1], end.position)
        steps = np.linalg.norm(np.diff(visited[:, [0, 2]], axis=0), axis=1)
        assert np.all(steps <= furnished_grid.cell * SUBSTEP_CELLS + 1e-9)
        assert furnished_grid.steps_are_walkable(visited).all()
        if not collided:
            assert len(visited) == math.ceil(distance / (furnished_grid.cell * SUBSTEP_CELLS)) + 1
        blocked += collided
    assert blocked > 0
