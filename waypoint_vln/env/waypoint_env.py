"""`WaypointNavEnv`: the paper's task with waypoint actions (STOP or (r, theta)) and a navigator.

Observations (per step): `rgb` uint8[12, H, W, 3], `depth` float32[12, H, W, 1] in [0, 1],
`instruction` int64[200] token ids (0-padded), `angle_features` float32[12, 2] (sin, cos of
i * 30 deg), `prev_action` float32[4] = [r, sin theta_D, cos theta_D, offset] of the previous
waypoint (theta_D = frame * 30 deg, offset in radians; zeros at the start), `prev_frame` int64
(the previous waypoint's frame, -1 at the start). The episode terminates on STOP and is truncated
after `max_waypoint_steps` (200) waypoints, or, with the discrete navigator, once
`max_lowlevel_steps` (500) low-level actions have been executed. Reward: see `env/base.py`.
The gymnasium spaces (`observation_space`, the `Dict` `action_space`): see `env/spaces.py`;
`step` takes a `WaypointAction` or a sample of `action_space`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from waypoint_vln.env.actions import WaypointAction
from waypoint_vln.env.base import EnvConfig, EnvStateError, NavEnvBase
from waypoint_vln.env.navigators import make_navigator
from waypoint_vln.env.spaces import waypoint_action_from_sample, waypoint_action_space
from waypoint_vln.geometry import FRAME_SPACING_RAD
from waypoint_vln.sim.agent import forward_vector

__all__ = ["EnvConfig", "EnvStateError", "WaypointNavEnv"]


class WaypointNavEnv(NavEnvBase):
    """Waypoint-action navigation env (constructor arguments: see `NavEnvBase`).

    distance_range: (min, max) waypoint distance in metres that `action_space["distance"]` spans,
    e.g. a policy's `(model.min_distance, model.max_distance)`; the default (0, inf) is every
    distance a `WaypointAction` may carry.
    """

    def __init__(self, config: EnvConfig, episodes, scenes_dir=None, sim_config=None, rng=None, sim_factory=None, *,
                 render_mode: str | None = None, vocab_size: int | None = None,
                 distance_range: tuple[float, float] = (0.0, math.inf)) -> None:
        super().__init__(config, episodes, scenes_dir, sim_config, rng, sim_factory, render_mode=render_mode, vocab_size=vocab_size)
        self.navigator = make_navigator(config.navigator, config.allow_sliding, config.dn_arrival_tolerance, config.dn_max_actions)
        low, high = distance_range
        self._declare_spaces(waypoint_action_space(low, high), max_r=high)

    def _execute(self, action: WaypointAction | Mapping) -> tuple[bool, float, bool]:
        if isinstance(action, Mapping):
            action = waypoint_action_from_sample(action)
        if not isinstance(action, WaypointAction):
            raise TypeError(f"WaypointNavEnv.step: expected a WaypointAction or an action_space sample (dict), got {type(action).__name__}")
        if action.stop:
            return True, 1.0, False
        frame, offset = action.decomposed()
        state = self.sim.state
        target = np.asarray(state.position, dtype=np.float64) + action.r * np.asarray(forward_vector(state.heading + action.theta))
        # the pose the agent chose from (its panorama) and where its commands begin: the report
        # renders the 12 frames there and splits the commands per waypoint
        self.trajectory.waypoints.append(
            {"r": float(action.r), "theta": float(action.theta), "frame": frame, "offset": float(offset), "target": [float(v) for v in target],
             "position": [float(v) for v in state.position], "heading": float(state.heading),
             "first_command": len(self.trajectory.commands)}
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
