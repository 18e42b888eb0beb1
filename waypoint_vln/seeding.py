"""One seed tree for the whole system: run seed -> rank -> env (docs/design.md, section 5).

Every component that needs randomness owns a `numpy.random.Generator` made here, so the same
run seed reproduces every rollout. Rank r's env e gets the child key (r * num_envs + e), i.e.
the documented `seed + r * num_envs` convention expressed as a SeedSequence spawn key.
"""

from __future__ import annotations

import numpy as np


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
    return rng(seed, 1, rank * num_envs + env_index)


def torch_seed(seed: int, *path: int) -> int:
    """A 63-bit integer seed for torch derived from the same tree."""
    return int(seed_sequence(seed, 2, *path).generate_state(2, dtype=np.uint32).astype(np.uint64) @ np.array([1 << 31, 1], dtype=np.uint64)) & ((1 << 63) - 1)
