"""`WaypointNavEnv`: the paper's task with waypoint actions (STOP or (r, theta)) and a navigator.

Observations (per step): `rgb` uint8[12, H, W, 3], `depth` float32[12, H, W, 1] in [0, 1],
`instruction` int64[200] token ids (0-padded), `angle_features` float32[12, 2] (sin, cos of
i * 30 deg), `prev_action` float32[4] = [r, sin theta_D, cos theta_D, offset] of the previous
waypoint (theta_D = frame * 30 deg, offset in radians; zeros at the start), `prev_frame` int64
(the previous waypoint's frame, -1 at the start). The episode terminates on STOP and is truncated
after `max_waypoint_steps` (200) waypoints, or, with the discrete navigator, once
`max_lowlevel_steps` (500) low-level actions have been executed. Reward: see `env/base.py`.
"""

from __future__ import annotations

import math

import numpy as np

from waypoint_vln.env.actions import FRAME_SPACING_RAD, WaypointAction
from waypoint_vln.env.base import EnvConfig, EnvStateError, NavEnvBase
from waypoint_vln.env.navigators import make_navigator
from waypoint_vln.sim.agent import forward_vector

__all__ = ["EnvConfig", "EnvStateError", "WaypointNavEnv"]


class WaypointNavEnv(NavEnvBase):
    """Waypoint-action navigation env (constructor arguments: see `NavEnvBase`)."""

    def __init__(self, config: EnvConfig, episodes, scenes_dir=None, sim_config=None, rng=None, sim_factory=None) -> None:
        super().__init__(config, episodes, scenes_dir, sim_config, rng, sim_factory)
        self.navigator = make_navigator(config.navigator, config.allow_sliding, config.dn_arrival_tolerance, config.dn_max_actions)

    def _execute(self, action: WaypointAction) -> tuple[bool, float, bool]:
        if not isinstance(action, WaypointAction):
            raise TypeError(f"WaypointNavEnv.step: expected a WaypointAction, got {type(action).__name__}")
        if action.stop:
            return True, 1.0, False
        frame, offset = action.decomposed()
        state = self.sim.state
        target = np.asarray(state.position, dtype=np.float64) + action.r * np.asarray(forward_vector(state.heading + action.theta))
        self.trajectory.waypoints.append(
            {"r": float(action.r), "theta": float(action.theta), "frame": frame, "offset": float(offset), "target": [float(v) for v in target]}
        )
        budget = self.config.max_lowlevel_steps - len(self.trajectory.actions)
        collided = self.navigator.execute(self.sim, action, self.trajectory, budget)
        theta_d = frame * FRAME_SPACING_RAD
        self._prev_action = np.array([action.r, math.sin(theta_d), math.cos(theta_d), offset], dtype=np.float32)
        self._prev_frame = frame
        return False, action.r / self.config.slack_distance_unit, collided

    def _limit_reached(self) -> bool:
        if self.num_steps >= self.config.max_waypoint_steps:
            return True
        return self.config.navigator == "dn" and len(self.trajectory.actions) >= self.config.max_lowlevel_steps
