"""The gymnasium ids of the navigation envs and the factories `gymnasium.make` calls.

    import gymnasium
    import waypoint_vln.env  # registers the ids below

    env = gymnasium.make("waypoint_vln/LowLevelNav-v0", data_dir="data", split="val_unseen")

`gymnasium.make("waypoint_vln.env:waypoint_vln/LowLevelNav-v0", ...)` imports the module itself
(handy in subprocesses). Keyword arguments other than `data_dir`, `split` and `render_mode` are
`EnvConfig` fields (e.g. `render=False`, `rgb_size=32`, `max_lowlevel_steps=100`); the waypoint
env also takes `distance_range=(min_m, max_m)`. The envs truncate episodes themselves (no
`TimeLimit` is added); `gymnasium.wrappers` apply as to any env.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import gymnasium

from waypoint_vln.data.episodes import load_split
from waypoint_vln.env.base import EnvConfig
from waypoint_vln.env.lowlevel_env import LowLevelNavEnv
from waypoint_vln.env.waypoint_env import WaypointNavEnv

NAMESPACE = "waypoint_vln"
WAYPOINT_NAV_ID = f"{NAMESPACE}/WaypointNav-v0"
"""Waypoint actions (the paper's task), `make_waypoint_nav`."""
LOWLEVEL_NAV_ID = f"{NAMESPACE}/LowLevelNav-v0"
"""VLN-CE's four low-level actions, `make_lowlevel_nav`."""


def _env_config(config_fields: dict) -> EnvConfig:
    known = {f.name for f in dataclasses.fields(EnvConfig)}
    unknown = sorted(set(config_fields) - known)
    if unknown:
        raise TypeError(f"gymnasium.make: unknown keyword(s) {unknown}; expected data_dir, split, render_mode or EnvConfig fields {sorted(known)}")
    return EnvConfig(**config_fields)


def make_waypoint_nav(data_dir: str | Path, split: str, render_mode: str | None = None,
                      distance_range: tuple[float, float] | None = None, **config_fields) -> WaypointNavEnv:
    """A `WaypointNavEnv` over `data_dir/split` (checked as `load_split` does), with the split's
    vocabulary size bounding the instruction space."""
    loaded = load_split(data_dir, split)
    extra = {} if distance_range is None else {"distance_range": tuple(distance_range)}
    return WaypointNavEnv(_env_config(config_fields), loaded.episodes, loaded.scenes_dir,
                          render_mode=render_mode, vocab_size=len(loaded.vocab.words), **extra)


def make_lowlevel_nav(data_dir: str | Path, split: str, render_mode: str | None = None,
                      **config_fields) -> LowLevelNavEnv:
    """A `LowLevelNavEnv` over `data_dir/split` (see `make_waypoint_nav`)."""
    loaded = load_split(data_dir, split)
    return LowLevelNavEnv(_env_config(config_fields), loaded.episodes, loaded.scenes_dir,
                          render_mode=render_mode, vocab_size=len(loaded.vocab.words))


def register_envs() -> None:
    """Register both ids with gymnasium (idempotent)."""
    for env_id, factory in ((WAYPOINT_NAV_ID, make_waypoint_nav), (LOWLEVEL_NAV_ID, make_lowlevel_nav)):
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=f"{__name__}:{factory.__name__}")
