"""Named seed streams keep the numbers every recorded result was drawn with."""

from __future__ import annotations

import numpy as np

from waypoint_vln import seeding
from waypoint_vln.seeding import DataStream, RunStream, TorchStream


def test_stream_numbers_are_fixed():
    assert {s.name: int(s) for s in DataStream} == {"HOUSE": 3, "SCENE_PATHS": 4, "AUGMENT_PATHS": 5}
    assert {s.name: int(s) for s in RunStream} == {
        "ENV": 1, "TORCH": 2, "RANDOM_AGENT_EPISODE": 3, "DAGGER_COINS": 5, "IL_ROUND_EPISODES": 7,
        "PRETRAIN_POSES": 11, "PROBE_POSES": 12}
    assert {s.name: int(s) for s in TorchStream} == {
        "MODEL_INIT": 0, "PPO_ACTIONS": 1, "PPO_MINIBATCHES": 2, "DAGGER_ACTIONS": 5, "IL_BATCH_ORDER": 6,
        "PRETRAIN_INIT": 11, "PRETRAIN_BATCH_ORDER": 12}


def test_named_paths_draw_what_the_bare_numbers_drew():
    assert seeding.env_rng(7, 1, 2, 4).random() == np.random.default_rng(
        np.random.SeedSequence(7, spawn_key=(1, 6))).random()
    state = np.random.SeedSequence(7, spawn_key=(2, 6, 1, 3)).generate_state(2, dtype=np.uint32).astype(np.uint64)
    expected = int(state @ np.array([1 << 31, 1], dtype=np.uint64)) & ((1 << 63) - 1)
    assert seeding.torch_seed(7, TorchStream.IL_BATCH_ORDER, 1, 3) == expected
