"""RRT* across storeys (the paper's multi-floor extension) on the two-storey house of tests/meshes.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from meshes import STEP_RISE, STOREY_HEIGHT, two_storey_house

from waypoint_vln.eval.motion_model import MotionModel
from waypoint_vln.eval.sct import RRTStarConfig, plan_minimal_time
from waypoint_vln.sim.geodesic import GeodesicOracle
from waypoint_vln.sim.navmesh import WalkableGrid
from waypoint_vln.task import SUCCESS_DISTANCE

MODEL = MotionModel.load("locobot-movebase")


@pytest.fixture(scope="module")
def house():
    grid = WalkableGrid.from_mesh(trimesh.util.concatenate(two_storey_house()))
    return grid, GeodesicOracle(grid)


@pytest.mark.parametrize("start, goal", [([6.5, 0.0, 3.0], [0.5, STOREY_HEIGHT, 3.0]),
                                         ([0.5, STOREY_HEIGHT, 3.0], [6.5, 0.0, 3.0])])
@pytest.mark.parametrize("seeded", [True, False])
def test_rrt_star_crosses_storeys(house, start, goal, seeded):
    grid, oracle = house
    start, goal = np.array(start), np.array(goal)
    field = oracle.distance_field(goal)
    seed_path = oracle.shortest_path(start, goal) if seeded else None
    config = RRTStarConfig(iterations=300 if seeded else 800)
    result = plan_minimal_time(grid, field, start, 0.0, MODEL, config, seed_path=seed_path)
    assert math.isfinite(result.time_s)
    # Lower bound: driving the geodesic distance to the goal region, without turning.
    bound = MODEL.translation_time(oracle.geodesic_distance(start, goal) - SUCCESS_DISTANCE)
    assert result.time_s >= bound - 1e-6
    assert np.all(np.diff(result.curve[np.isfinite(result.curve)]) <= 1e-9)   # T never increases
    path = result.path
    assert np.isclose(path[0, 1], start[1]) and np.isclose(path[-1, 1], goal[1], atol=STEP_RISE)
    assert grid.segments_are_walkable(path[:-1], path[1:]).all()
    assert oracle.geodesic_distance(path[-1], goal) < SUCCESS_DISTANCE + grid.cell   # nearest-cell lookup


def test_rrt_star_samples_every_storey(house):
    grid, oracle = house
    goal = np.array([0.5, STOREY_HEIGHT, 3.0])
    field = oracle.distance_field(goal)
    reachable = grid.walkable & np.isfinite(field)
    assert set(np.unique(grid.level_of(np.argwhere(reachable)[:, 0]))) == {0, 1}
