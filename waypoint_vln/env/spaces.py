"""The gymnasium spaces of the navigation envs, and the waypoint action as a space sample.

Observation space (`observation_space`), a `Dict` with exactly the keys the envs return:
- `rgb`: uint8[12, rgb_size, rgb_size, 3], 0..255 (only when `EnvConfig.render`);
- `depth`: float32[12, depth_size, depth_size, 1], z-depth / depth_max in [0, 1] (only when rendering);
- `instruction`: int64[instruction_length] token ids in [0, vocab_size), 0-padded;
- `angle_features`: float32[12, 2], (sin, cos) of each frame's angle, in [-1, 1];
- `prev_action`: float32[4] = [r (m), sin theta_D, cos theta_D, offset (rad)] of the previous
  waypoint, r in [0, max_r], offset in [-15, 15] deg;
- `prev_frame`: `Discrete(13, start=-1)`, the previous waypoint's frame, -1 at an episode start.

Waypoint action space (`waypoint_action_space`), a `Dict`: `stop` `Discrete(2)` (1 = STOP, the
other entries are then ignored), `frame` `Discrete(12)`, `offset` float32 scalar `Box` in
[-15, 15] deg (radians), `distance` float32 scalar `Box` in [min_r, max_r] metres. It round-trips
with `WaypointAction` through `waypoint_action_from_sample` / `waypoint_action_to_sample`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from gymnasium import spaces

from waypoint_vln.env.actions import WaypointAction
from waypoint_vln.geometry import FRAME_SPACING_RAD, NUM_FRAMES

MAX_OFFSET_RAD = FRAME_SPACING_RAD / 2.0
"""Largest |offset| of a waypoint: half the frame spacing (15 deg, in radians)."""


def _scalar_box(low: float, high: float) -> spaces.Box:
    return spaces.Box(low=np.float32(low), high=np.float32(high), shape=(), dtype=np.float32)


def observation_space(rgb_size: int, depth_size: int, render: bool, instruction_length: int,
                      vocab_size: int, max_r: float) -> spaces.Dict:
    """The observation space of an env with these settings (see the module docstring).

    vocab_size: token ids lie in [0, vocab_size); max_r: largest waypoint distance (metres) that
    `prev_action` can carry (may be inf)."""
    if vocab_size < 1:
        raise ValueError(f"observation_space: vocab_size must be >= 1, got {vocab_size}")
    entries: dict[str, spaces.Space] = {}
    if render:
        entries["rgb"] = spaces.Box(0, 255, shape=(NUM_FRAMES, rgb_size, rgb_size, 3), dtype=np.uint8)
        entries["depth"] = spaces.Box(0.0, 1.0, shape=(NUM_FRAMES, depth_size, depth_size, 1), dtype=np.float32)
    entries["instruction"] = spaces.Box(0, vocab_size - 1, shape=(instruction_length,), dtype=np.int64)
    entries["angle_features"] = spaces.Box(-1.0, 1.0, shape=(NUM_FRAMES, 2), dtype=np.float32)
    entries["prev_action"] = spaces.Box(
        low=np.array([0.0, -1.0, -1.0, -MAX_OFFSET_RAD], dtype=np.float32),
        high=np.array([max_r, 1.0, 1.0, MAX_OFFSET_RAD], dtype=np.float32),
        dtype=np.float32,
    )
    entries["prev_frame"] = spaces.Discrete(NUM_FRAMES + 1, start=-1)
    return spaces.Dict(entries)


def waypoint_action_space(min_r: float, max_r: float) -> spaces.Dict:
    """The waypoint action space with distances in [min_r, max_r] metres (see the module docstring)."""
    if not 0.0 <= min_r < max_r:
        raise ValueError(f"waypoint_action_space: need 0 <= min_r < max_r metres, got {min_r}, {max_r}")
    return spaces.Dict({
        "stop": spaces.Discrete(2),
        "frame": spaces.Discrete(NUM_FRAMES),
        "offset": _scalar_box(-MAX_OFFSET_RAD, MAX_OFFSET_RAD),
        "distance": _scalar_box(min_r, max_r),
    })


def waypoint_action_from_sample(sample: Mapping) -> WaypointAction:
    """The `WaypointAction` of a waypoint action space sample (STOP when `stop` is 1)."""
    missing = {"stop", "frame", "offset", "distance"} - set(sample)
    if missing:
        raise ValueError(f"waypoint action: the dict lacks {sorted(missing)} (expected stop, frame, offset, distance)")
    if int(sample["stop"]):
        return WaypointAction.stop_action()
    return WaypointAction.from_frame(int(sample["frame"]), float(sample["offset"]), float(sample["distance"]))


def waypoint_action_to_sample(action: WaypointAction, action_space: spaces.Dict) -> dict[str, np.ndarray]:
    """The sample of `action_space` (a `waypoint_action_space`) that stands for `action`.

    STOP gives stop = 1, frame 0, offset 0 and the space's smallest distance; a waypoint's
    (frame, offset) come from `WaypointAction.decomposed`."""
    if action.stop:
        frame, offset, r = 0, 0.0, float(action_space["distance"].low)
    else:
        (frame, offset), r = action.decomposed(), action.r
    return {
        "stop": np.int64(int(action.stop)),
        "frame": np.int64(frame),
        "offset": np.array(offset, dtype=np.float32),
        "distance": np.array(r, dtype=np.float32),
    }
