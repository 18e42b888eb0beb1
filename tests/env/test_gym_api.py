"""The envs as gymnasium envs: `check_env`, the spaces, the registered ids, wrappers and vector envs."""

from __future__ import annotations

import functools
import math
import warnings

import gymnasium
import numpy as np
import pytest
import worlds
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import waypoint_vln.env  # noqa: F401  (registers the ids)
from waypoint_vln.builtin.benchmark import Profile, generate_benchmark
from waypoint_vln.env.actions import MOVE_FORWARD, STOP, WaypointAction
from waypoint_vln.env.lowlevel_env import LowLevelNavEnv
from waypoint_vln.env.map_view import PICTURE_SIZE_PX
from waypoint_vln.env.registration import LOWLEVEL_NAV_ID, WAYPOINT_NAV_ID, make_lowlevel_nav
from waypoint_vln.env.spaces import waypoint_action_from_sample, waypoint_action_to_sample
from waypoint_vln.env.vector import SyncVectorEnv
from waypoint_vln.env.waypoint_env import WaypointNavEnv

EPISODES = [worlds.episode(i, "open", [0.3 * i, 0.0, 1.0], [-2.0, 0.0, -3.0 + i], heading=0.5 * i) for i in range(4)]


@pytest.fixture(scope="module")
def mini_data(tmp_path_factory):
    """data_dir with a val_unseen split of 3 episodes (1 path x 3 instructions) in one house."""
    out = tmp_path_factory.mktemp("gym_mini")
    generate_benchmark(out, Profile("gym-mini", 0, 1, 0, 0, 0, 1, 0), seed=0, workers=1)
    return out


def build(kind: str, sim, **kwargs):
    if kind == "lowlevel":
        return LowLevelNavEnv(worlds.env_config(), EPISODES, sim_factory=lambda s: sim, **kwargs)
    return WaypointNavEnv(worlds.env_config(navigator=kind), EPISODES, sim_factory=lambda s: sim, **kwargs)


def checked_without_warnings(env) -> None:
    """`check_env` passes and warns about nothing but the missing spec of an env built by hand."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    problems = [str(w.message) for w in caught if "not having a spec" not in str(w.message)]
    assert problems == []


@pytest.mark.parametrize("kind", ["cn", "dn", "lowlevel"])
def test_check_env_passes(kind, open_sim):
    extra = {} if kind == "lowlevel" else {"distance_range": (0.25, 4.0)}
    checked_without_warnings(build(kind, open_sim, render_mode="rgb_array", **extra))


def test_check_env_passes_for_blind_envs(open_sim):
    env = LowLevelNavEnv(worlds.env_config(render=False), EPISODES, sim_factory=lambda s: open_sim)
    assert "rgb" not in env.observation_space.spaces and "depth" not in env.observation_space.spaces
    checked_without_warnings(env)


def test_spaces_are_exact(open_sim):
    env = build("cn", open_sim, distance_range=(0.25, 4.0))
    assert env.observation_space["rgb"].shape == (12, 16, 16, 3)
    assert env.observation_space["depth"].shape == (12, 16, 16, 1)
    assert env.observation_space["instruction"].high.max() == max(worlds.INSTRUCTION)
    assert env.observation_space["prev_frame"] == gymnasium.spaces.Discrete(13, start=-1)
    action_space = env.action_space
    assert action_space["frame"].n == 12 and action_space["stop"].n == 2
    assert action_space["distance"].low == pytest.approx(0.25) and action_space["distance"].high == pytest.approx(4.0)
    assert action_space["offset"].high == pytest.approx(math.radians(15.0), rel=1e-6)
    assert build("lowlevel", open_sim).action_space == gymnasium.spaces.Discrete(4)


def test_the_env_generator_is_gymnasiums_np_random(open_sim):
    rng = np.random.default_rng(7)
    env = build("lowlevel", open_sim, rng=rng)
    assert env.np_random_seed == -1 and env.np_random is rng  # reading the seed keeps the Generator
    env.reset(seed=5)
    assert env.np_random_seed == 5
    assert build("lowlevel", open_sim).np_random_seed == 0


def test_a_token_outside_the_vocabulary_is_refused(open_sim):
    with pytest.raises(ValueError, match="episode 0: instruction_tokens holds id 11"):
        build("lowlevel", open_sim, vocab_size=11)


def test_waypoint_actions_round_trip_through_the_action_space(open_sim):
    space = build("cn", open_sim, distance_range=(0.25, 4.0)).action_space
    space.seed(3)
    for _ in range(50):
        sample = space.sample()
        action = waypoint_action_from_sample(sample)
        assert action.stop == bool(sample["stop"])
        if not action.stop:
            back = waypoint_action_to_sample(action, space)
            assert back in space
            assert (back["frame"], back["stop"]) == (sample["frame"], sample["stop"])
            np.testing.assert_allclose([back["offset"], back["distance"]], [sample["offset"], sample["distance"]], atol=1e-6)
    for action in (WaypointAction.from_polar(1.5, math.radians(70)), WaypointAction.stop_action()):
        sample = waypoint_action_to_sample(action, space)
        assert sample in space
        again = waypoint_action_from_sample(sample)
        assert again.stop == action.stop
        if not action.stop:
            assert again.decomposed() == pytest.approx(action.decomposed()) and again.r == pytest.approx(action.r)


def test_a_dict_action_steps_like_its_waypoint_action(open_sim):
    action = WaypointAction.from_frame(10, float(np.float32(0.1)), 1.25)  # float32-exact, as a sample is
    runs = []
    for as_sample in (False, True):
        env = build("cn", open_sim)
        env.reset(seed=1)
        step = waypoint_action_to_sample(action, env.action_space) if as_sample else action
        obs, reward, *_ = env.step(step)
        runs.append((reward, obs["prev_action"].tolist(), env.trajectory.positions))
    assert runs[0] == runs[1]


def test_render_gives_the_map_picture(open_sim):
    env = build("lowlevel", open_sim, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (PICTURE_SIZE_PX, PICTURE_SIZE_PX, 3) and first.dtype == np.uint8
    for _ in range(6):
        env.step(MOVE_FORWARD)
    assert not np.array_equal(env.render(), first)  # the path walked is drawn
    assert build("lowlevel", open_sim).render() is None


@pytest.mark.parametrize("env_id", [WAYPOINT_NAV_ID, LOWLEVEL_NAV_ID, f"waypoint_vln.env:{LOWLEVEL_NAV_ID}"])
def test_gymnasium_make_builds_a_checked_env(env_id, mini_data):
    extra = {"distance_range": (0.25, 4.0)} if env_id == WAYPOINT_NAV_ID else {}
    env = gymnasium.make(env_id, data_dir=mini_data, split="val_unseen", render_mode="rgb_array", rgb_size=16, depth_size=16, **extra)
    assert env.spec.id == env_id.split(":")[-1]
    assert env.unwrapped.observation_space["instruction"].high.max() > 2  # the split's vocabulary
    checked_without_warnings(env.unwrapped)
    env.close()


def test_gymnasium_make_names_an_unknown_keyword(mini_data):
    with pytest.raises(TypeError, match="unknown keyword.*'rgb_px'"):
        gymnasium.make(LOWLEVEL_NAV_ID, data_dir=mini_data, split="val_unseen", rgb_px=16)


def test_wrappers_apply(mini_data):
    env = gymnasium.make(LOWLEVEL_NAV_ID, data_dir=mini_data, split="val_unseen", render=False)
    env = gymnasium.wrappers.RecordEpisodeStatistics(gymnasium.wrappers.TimeLimit(env, max_episode_steps=3))
    env = gymnasium.wrappers.FilterObservation(env, ["instruction", "prev_action"])
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"instruction", "prev_action"} and obs in env.observation_space
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(MOVE_FORWARD)
    assert truncated and not terminated and info["episode"]["l"] == 3


def test_async_vector_env_autoresets_like_the_project_vector_env(mini_data):
    """Under gymnasium's AsyncVectorEnv in SAME_STEP mode an env that ends is reset in the same
    step, and infos["final_obs"] / ["final_info"] hold the finished episode's last values: what
    the project's vector envs return, per env, as infos[i]["final_observation"] / ["final_info"]."""
    actions = [np.array([MOVE_FORWARD, MOVE_FORWARD]), np.array([STOP, MOVE_FORWARD])]
    ours = SyncVectorEnv([functools.partial(make_lowlevel_nav, mini_data, "val_unseen", render=False)] * 2)
    ours.reset(seeds=[0, 1])  # what gymnasium's reset(seed=0) gives env i: seed 0 + i
    our_steps = [ours.step(list(a)) for a in actions]
    envs = gymnasium.make_vec(LOWLEVEL_NAV_ID, num_envs=2, vectorization_mode="async",
                              vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP},
                              data_dir=str(mini_data), split="val_unseen", render=False)
    try:
        obs, _ = envs.reset(seed=0)
        assert obs["instruction"].shape == (2, 200)
        envs.step(actions[0])
        obs, rewards, terminated, truncated, infos = envs.step(actions[1])
        assert terminated.tolist() == [True, False]
        assert infos["_final_obs"].tolist() == [True, False]
        assert infos["final_info"]["num_steps"][0] == 2
        assert obs["prev_frame"][0] == -1 and obs["prev_frame"][1] == 0  # env 0 already restarted
    finally:
        envs.close()
    our_obs, our_rewards, our_terminated, _, our_infos = our_steps[-1]
    assert our_terminated.tolist() == terminated.tolist() and our_rewards == pytest.approx(rewards)
    for key in obs:
        np.testing.assert_array_equal(our_obs[key], obs[key])
        np.testing.assert_array_equal(our_infos[0]["final_observation"][key], infos["final_obs"][0][key])
    assert our_infos[0]["final_info"]["num_steps"] == infos["final_info"]["num_steps"][0]
