"""Tiny synthetic observations and embeddings for the model tests (built in code)."""

from __future__ import annotations

import pytest
import torch

VOCAB = 40


def make_obs(lead: tuple[int, ...], size: int = 48, seed: int = 0, instruction_len: int = 12) -> dict[str, torch.Tensor]:
    """Observations shaped like WaypointNavEnv's, with leading dims `lead` ([N] or [T, N])."""
    g = torch.Generator().manual_seed(seed)
    tokens = torch.randint(1, VOCAB, (*lead, 200), generator=g)
    lengths = torch.randint(1, instruction_len + 1, lead, generator=g)
    tokens = tokens * (torch.arange(200) < lengths.unsqueeze(-1))
    angles = torch.arange(12) * (torch.pi / 6)
    return {
        "rgb": torch.randint(0, 256, (*lead, 12, size, size, 3), generator=g, dtype=torch.uint8),
        "depth": torch.rand((*lead, 12, size, size, 1), generator=g),
        "instruction": tokens,
        "angle_features": torch.stack([angles.sin(), angles.cos()], -1).expand(*lead, 12, 2).contiguous(),
        "prev_action": torch.randn((*lead, 4), generator=g),
        "prev_frame": torch.randint(-1, 12, lead, generator=g),
    }


@pytest.fixture
def embeddings() -> torch.Tensor:
    g = torch.Generator().manual_seed(1)
    emb = torch.randn(VOCAB, 50, generator=g)
    emb[0] = 0.0
    return emb


@pytest.fixture
def obs_factory():
    return make_obs
