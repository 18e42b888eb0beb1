"""`LowLevelNavEnv`: VLN-CE's action space (0 STOP, 1 MOVE_FORWARD 0.25 m, 2 TURN_LEFT 15 deg,
3 TURN_RIGHT 15 deg) with the same observations as `WaypointNavEnv`.

For prior-work comparisons and the low-level oracle. Truncated after `max_lowlevel_steps` (500)
actions. Reward as in `env/base.py`, with slack `slack_reward` (-0.05) for every action.
`prev_action` encodes the previous action as the equivalent waypoint: MOVE_FORWARD = (0.25 m,
0 deg), TURN_LEFT = (0 m, +15 deg), TURN_RIGHT = (0 m, -15 deg), decomposed as frame + offset.
`action_space` is `Discrete(4)`; the observation space: see `env/spaces.py`.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from waypoint_vln.env.actions import (
    LOWLEVEL_ACTION_NAMES,
    MOVE_FORWARD,
    STOP,
    TURN_LEFT,
    TURN_RIGHT,
    decompose_theta,
)
from waypoint_vln.env.base import NavEnvBase
from waypoint_vln.env.navigators import execute_lowlevel
from waypoint_vln.geometry import FRAME_SPACING_RAD
from waypoint_vln.task import FORWARD_STEP_M, TURN_STEP_RAD

_EQUIVALENT_WAYPOINT = {MOVE_FORWARD: (FORWARD_STEP_M, 0.0), TURN_LEFT: (0.0, TURN_STEP_RAD), TURN_RIGHT: (0.0, -TURN_STEP_RAD)}


class LowLevelNavEnv(NavEnvBase):
    """Low-level-action navigation env (constructor arguments: see `NavEnvBase`)."""

    def __init__(self, config, episodes, scenes_dir=None, sim_config=None, rng=None, sim_factory=None, *,
                 render_mode: str | None = None, vocab_size: int | None = None) -> None:
        super().__init__(config, episodes, scenes_dir, sim_config, rng, sim_factory, render_mode=render_mode, vocab_size=vocab_size)
        self._declare_spaces(spaces.Discrete(len(LOWLEVEL_ACTION_NAMES)), max_r=FORWARD_STEP_M)

    def _execute(self, action: int) -> tuple[bool, float, bool]:
        if isinstance(action, np.ndarray) and action.shape == ():
            action = action[()]
        if isinstance(action, bool) or not isinstance(action, (int, np.integer)) or action not in (STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT):
            raise ValueError(f"LowLevelNavEnv.step: action must be an int in 0..3 (STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT), got {action!r}")
        if action == STOP:
            return True, 1.0, False
        collided = execute_lowlevel(self.sim, int(action), self.trajectory, self.config.allow_sliding)
        r, theta = _EQUIVALENT_WAYPOINT[int(action)]
        frame, offset = decompose_theta(theta)
        theta_d = frame * FRAME_SPACING_RAD
        self._prev_action = np.array([r, math.sin(theta_d), math.cos(theta_d), offset], dtype=np.float32)
        self._prev_frame = frame
        return False, 1.0, collided

    def _limit_reached(self) -> bool:
        return len(self.trajectory.actions) >= self.config.max_lowlevel_steps
