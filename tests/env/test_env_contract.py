"""The contract every navigation env must pass (WaypointNavEnv with both navigators, LowLevelNavEnv)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import worlds

from waypoint_vln.env.actions import MOVE_FORWARD, STOP, TURN_LEFT, WaypointAction
from waypoint_vln.env.base import EnvStateError
from waypoint_vln.env.lowlevel_env import LowLevelNavEnv
from waypoint_vln.env.waypoint_env import WaypointNavEnv

EPISODES = [worlds.episode(i, "open", [0.3 * i, 0.0, 1.0], [-2.0, 0.0, -3.0 + i], heading=0.5 * i) for i in range(4)]
# The documented observation contract (docs/env.md): dtype and number of dimensions per key; each
# env must declare exactly this in its observation_space and return observations within it.
OBS_SPEC = {"rgb": (np.uint8, 4), "depth": (np.float32, 4), "instruction": (np.int64, 1),
            "angle_features": (np.float32, 2), "prev_action": (np.float32, 1), "prev_frame": (np.int64, 0)}


def scripted_action(kind: str, t: int):
    """A deterministic non-STOP action sequence that visits several poses."""
    if kind == "lowlevel":
        return MOVE_FORWARD if t % 3 else TURN_LEFT
    return WaypointAction.from_polar(0.5 + 0.25 * (t % 3), math.radians(35 * t - 50))


@pytest.fixture(params=["cn", "dn", "lowlevel"])
def make(request, open_sim):
    kind = request.param

    def build(**config):
        if kind == "lowlevel":
            return kind, LowLevelNavEnv(worlds.env_config(**config), EPISODES, sim_factory=lambda s: open_sim)
        return kind, WaypointNavEnv(worlds.env_config(navigator=kind, **config), EPISODES, sim_factory=lambda s: open_sim)

    return build


def stop_action(kind):
    return STOP if kind == "lowlevel" else WaypointAction.stop_action()


class TestEnvContract:
    def test_step_before_reset_raises(self, make):
        kind, env = make()
        with pytest.raises(EnvStateError, match="reset"):
            env.step(stop_action(kind))

    def test_stop_terminates_then_step_raises_until_reset(self, make):
        kind, env = make()
        env.reset()
        env.step(scripted_action(kind, 1))
        _, reward, terminated, truncated, info = env.step(stop_action(kind))
        assert terminated and not truncated and info["trajectory"].stopped
        with pytest.raises(EnvStateError, match="ended"):
            env.step(stop_action(kind))
        env.reset()
        env.step(stop_action(kind))

    def test_reward_is_the_sum_of_its_terms_and_info_is_complete(self, make):
        kind, env = make()
        _, info = env.reset()
        for t in range(4):
            _, reward, _, _, info = env.step(scripted_action(kind, t))
            assert reward == pytest.approx(info["reward_success"] + info["reward_progress"] + info["reward_slack"])
            for key in ("distance_to_goal", "success", "collided", "num_steps", "num_lowlevel_actions", "episode_id", "scene_id"):
                assert key in info
        traj = info["trajectory"]
        assert len(traj.positions) == len(traj.headings) >= 2

    def test_observation_spec(self, make):
        kind, env = make()
        declared = {key: (space.dtype, len(space.shape)) for key, space in env.observation_space.items()}
        assert declared == OBS_SPEC
        obs, _ = env.reset()
        for t in range(3):
            assert obs in env.observation_space
            assert set(obs) == set(declared)
            for key, (dtype, ndim) in declared.items():
                assert obs[key].dtype == dtype and obs[key].ndim == ndim, key
            assert obs["rgb"].shape[0] == obs["depth"].shape[0] == obs["angle_features"].shape[0] == 12
            assert 0.0 <= obs["depth"].min() and obs["depth"].max() <= 1.0
            obs, *_ = env.step(scripted_action(kind, t))

    def test_same_seed_same_rollout(self, make):
        def rollout():
            kind, env = make()
            out = []
            for k in range(2):
                obs, info = env.reset(seed=4 if k == 0 else None)
                for t in range(3):
                    obs, reward, *_ , info = env.step(scripted_action(kind, t))
                out.append((info["episode_id"], reward, obs["depth"].tobytes(), info["trajectory"].to_dict()))
            return out

        assert rollout() == rollout()
