"""One seed tree for the whole system: run seed -> rank -> env (docs/design.md, section 5).

Every component that needs randomness owns a `numpy.random.Generator` made here, so the same
run seed reproduces every rollout. Rank r's env e gets the child key (r * num_envs + e), i.e.
the documented `seed + r * num_envs` convention expressed as a SeedSequence spawn key.

A path's first element names the stream: `DataStream` below the benchmark seed of `data
generate`, `RunStream` below the run seed of training and evaluation, `TorchStream` below
`RunStream.TORCH` (the torch seeds). The numbers are fixed: renumbering a stream changes every
result drawn from it.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class DataStream(IntEnum):
    """Streams of the benchmark generator (root: `data generate --seed`)."""

    HOUSE = 3
    """Per scene k: the `generate_house` seed."""
    SCENE_PATHS = 4
    """Per scene k: start / goal sampling and split assignment of its paths."""
    AUGMENT_PATHS = 5
    """Per train scene k: the paths of `data augment` (root: its `--seed`)."""


class RunStream(IntEnum):
    """Numpy streams of a training or evaluation run (root: the run seed)."""

    ENV = 1
    """Per global env id: the env's episode order (`env_rng`)."""
    TORCH = 2
    """Root of every torch seed (`torch_seed`, paths named by `TorchStream`)."""
    RANDOM_AGENT_EPISODE = 3
    """Per episode: the random baseline's draws."""
    DAGGER_COINS = 5
    """Per DAgger round: the expert-or-policy coin of each step."""
    IL_ROUND_EPISODES = 7
    """Per DAgger round: which episodes are collected (when fewer than the split)."""
    PRETRAIN_POSES = 11
    """Per pretraining scene (index in the sorted train scene list): the sampled camera poses."""
    PROBE_POSES = 12
    """Per probe scene (`bench pretrain`): the sampled camera poses."""


class TorchStream(IntEnum):
    """Torch streams below `RunStream.TORCH`."""

    MODEL_INIT = 0
    """The policy's initial weights."""
    PPO_ACTIONS = 1
    """Per rank: DD-PPO's action sampling."""
    PPO_MINIBATCHES = 2
    """Per rank: DD-PPO's mini-batch order."""
    DAGGER_ACTIONS = 5
    """Per DAgger round: the policy's action sampling during collection."""
    IL_BATCH_ORDER = 6
    """Per DAgger round and epoch: the order of the episode batches."""
    PRETRAIN_INIT = 11
    """The initial weights of the pretrained encoders and their heads."""
    PRETRAIN_BATCH_ORDER = 12
    """Per pretraining epoch: the order of the frames."""


def seed_sequence(seed: int, *path: int) -> np.random.SeedSequence:
    """The SeedSequence at `path` below the run seed (deterministic, independent streams)."""
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    return np.random.SeedSequence(entropy=seed, spawn_key=tuple(int(p) for p in path))


def rng(seed: int, *path: int) -> np.random.Generator:
    """A numpy Generator for the node `path` of the seed tree rooted at `seed`."""
    return np.random.default_rng(seed_sequence(seed, *path))


def env_rng(seed: int, rank: int, env_index: int, num_envs: int) -> np.random.Generator:
    """The Generator of env `env_index` on distributed rank `rank` (global env id rank*num_envs+env_index)."""
    return rng(seed, RunStream.ENV, rank * num_envs + env_index)


def torch_seed(seed: int, stream: TorchStream, *path: int) -> int:
    """A 63-bit integer seed for torch at `stream` / `path` below `RunStream.TORCH`."""
    return int(seed_sequence(seed, RunStream.TORCH, stream, *path).generate_state(2, dtype=np.uint32).astype(np.uint64) @ np.array([1 << 31, 1], dtype=np.uint64)) & ((1 << 63) - 1)
