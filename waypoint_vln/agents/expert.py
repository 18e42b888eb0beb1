"""`WaypointExpert`: the next waypoint toward the goal along the geodesic shortest path.

From the agent's pose: STOP when the geodesic distance to the goal is at most `stop_distance`
(metres; default 0.5, well inside the 3 m success radius) or the goal is unreachable. Otherwise the
target is the farthest point along the shortest path (sampled every `sample_spacing` m) that is
within `max_r` metres (straight line) of the agent and in line of sight (every grid cell of the
straight segment walkable). The waypoint is r = that distance clipped to [min_r, max_r] (WPN:
0.25-4.0 m), or the fixed `step` (HPN: 0.25 m) toward it, and theta its bearing relative to the
heading (radians, CCW positive), decomposed into the nearest 30-deg frame and an offset in
[-15, 15] deg. Discrete heads quantise it with `WaypointAction.snapped`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from waypoint_vln.env.actions import WaypointAction, wrap_angle

if TYPE_CHECKING:
    from waypoint_vln.sim.simulator import Simulator


@dataclass(frozen=True)
class ExpertConfig:
    """Settings of the waypoint expert (metres)."""

    min_r: float = 0.25
    """Shortest waypoint distance."""
    max_r: float = 4.0
    """Longest waypoint distance (and look-ahead radius)."""
    step: float | None = None
    """Fixed waypoint distance (HPN: 0.25); None = the distance to the look-ahead point."""
    stop_distance: float = 0.5
    """STOP when the geodesic distance to the goal is at most this."""
    sample_spacing: float = 0.1
    """Spacing of the look-ahead candidates along the shortest path."""

    def validate(self) -> None:
        if not 0 < self.min_r <= self.max_r:
            raise ValueError(f"ExpertConfig: need 0 < min_r <= max_r, got min_r={self.min_r}, max_r={self.max_r}")
        if self.step is not None and not self.step > 0:
            raise ValueError(f"ExpertConfig.step: must be > 0 metres or None, got {self.step}")
        if not (self.stop_distance >= 0 and self.sample_spacing > 0):
            raise ValueError("ExpertConfig: stop_distance must be >= 0 and sample_spacing > 0 metres")


def bearing(position, heading: float, point) -> float:
    """Angle (radians, CCW positive, in [-pi, pi)) of `point` relative to the agent's heading."""
    dx, dz = float(point[0] - position[0]), float(point[2] - position[2])
    return wrap_angle(math.atan2(-dx, -dz) - heading)


def densify(path: np.ndarray, spacing: float) -> np.ndarray:
    """Points along the polyline `path` [N, 3] about every `spacing` metres (vertices included)."""
    points = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / spacing))
        t = np.arange(1, n + 1)[:, None] / n
        points.append(a + t * (b - a))
    return np.concatenate(points, axis=0)


class WaypointExpert:
    """Privileged waypoint teacher over a simulator (see module docstring)."""

    def __init__(self, config: ExpertConfig | None = None) -> None:
        self.config = config or ExpertConfig()
        self.config.validate()

    def lookahead_point(self, sim: Simulator, goal) -> np.ndarray | None:
        """The farthest line-of-sight point of the shortest path within `max_r` of the agent;
        None when the goal is unreachable."""
        position = np.asarray(sim.state.position, dtype=np.float64)
        path = np.asarray(sim.shortest_path(position, np.asarray(goal, dtype=np.float64)), dtype=np.float64)
        if path.ndim != 2 or len(path) == 0:
            return None
        if len(path) == 1:
            return path[0]
        candidates = densify(path, self.config.sample_spacing)
        within = np.flatnonzero(np.linalg.norm(candidates - position, axis=1) <= self.config.max_r)
        for i in within[::-1]:
            if i > 0 and sim.grid.segment_is_walkable(position, candidates[i]):
                return candidates[i]
        return candidates[1]

    def next_waypoint(self, sim: Simulator, goal) -> WaypointAction:
        """STOP or the next waypoint from the simulator's current pose toward `goal`."""
        cfg = self.config
        position = np.asarray(sim.state.position, dtype=np.float64)
        distance = float(sim.geodesic_distance(position, np.asarray(goal, dtype=np.float64)))
        if not math.isfinite(distance) or distance <= cfg.stop_distance:
            return WaypointAction.stop_action()
        point = self.lookahead_point(sim, goal)
        if point is None:
            return WaypointAction.stop_action()
        gap = float(np.linalg.norm(point - position))
        r = cfg.step if cfg.step is not None else min(max(gap, cfg.min_r), cfg.max_r)
        return WaypointAction.from_polar(r, bearing(position, sim.state.heading, point))
