"""Non-learned baselines for `WaypointNavEnv` (they read only observations, never the simulator).

- `RandomWaypointAgent`: each step STOP with probability `stop_probability` (default 0.05), else a
  waypoint with r uniform in [min_r, max_r] (0.25-4.0 m) and theta uniform in [-pi, pi). Its
  Generator is re-seeded per episode from (seed, episode_id), so its actions do not depend on which
  worker ran the episode or in what order.
- `ForwardOnlyAgent`: waypoints straight ahead (theta = 0) of `step` metres (default 1.0, any value
  in 0.25-4.0) until `total_distance` metres have been commanded (default 9.25 m = the 37 forward
  steps of VLN-CE's forward-only baseline; the last waypoint is shortened), then STOP.
"""

from __future__ import annotations

import math
import zlib
from typing import Literal

from waypoint_vln import seeding
from waypoint_vln.env.actions import WaypointAction


def _episode_seed_key(episode_id) -> int:
    try:
        return int(episode_id)
    except (TypeError, ValueError):
        return zlib.crc32(str(episode_id).encode("utf-8"))


class RandomWaypointAgent:
    """Uniformly random waypoints (see module docstring)."""

    action_space: Literal["waypoint", "lowlevel"] = "waypoint"
    needs_observations: bool = False   # blind: never reads rgb / depth

    def __init__(self, seed: int = 0, stop_probability: float = 0.05, min_r: float = 0.25, max_r: float = 4.0) -> None:
        if not 0.0 <= stop_probability <= 1.0:
            raise ValueError(f"RandomWaypointAgent: stop_probability must be in [0, 1], got {stop_probability}")
        if not 0.0 <= min_r <= max_r:
            raise ValueError(f"RandomWaypointAgent: need 0 <= min_r <= max_r metres, got {min_r}, {max_r}")
        self.seed = seed
        self.stop_probability = stop_probability
        self.min_r = min_r
        self.max_r = max_r
        self._rng = seeding.rng(seed)

    def reset(self, episode, env) -> None:
        self._rng = seeding.rng(self.seed, seeding.RunStream.RANDOM_AGENT_EPISODE, _episode_seed_key(episode.episode_id))

    def act(self, observations: dict) -> WaypointAction:
        if self._rng.random() < self.stop_probability:
            return WaypointAction.stop_action()
        r = float(self._rng.uniform(self.min_r, self.max_r))
        theta = float(self._rng.uniform(-math.pi, math.pi))
        return WaypointAction.from_polar(r, theta)


class ForwardOnlyAgent:
    """Straight-ahead waypoints, then STOP (see module docstring)."""

    action_space: Literal["waypoint", "lowlevel"] = "waypoint"
    needs_observations: bool = False   # blind: never reads rgb / depth

    def __init__(self, step: float = 1.0, total_distance: float = 9.25) -> None:
        if not step > 0 or not total_distance >= 0:
            raise ValueError(f"ForwardOnlyAgent: need step > 0 and total_distance >= 0 metres, got {step}, {total_distance}")
        self.step = step
        self.total_distance = total_distance
        self._commanded = 0.0

    def reset(self, episode, env) -> None:
        self._commanded = 0.0

    def act(self, observations: dict) -> WaypointAction:
        remaining = self.total_distance - self._commanded
        if remaining <= 1e-9:
            return WaypointAction.stop_action()
        r = min(self.step, remaining)
        self._commanded += r
        return WaypointAction.from_polar(r, 0.0)
