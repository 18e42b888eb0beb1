"""Scaled dot-product attention with a correct padding mask.

Masked positions get energy -inf before the softmax, so they receive exactly zero weight (the
released VLN-CE waypoint code multiplied the energies by the mask instead, which gives padded
positions energy 0 and real tokens near-uniform weight).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn


def scaled_dot_attention(query: Tensor, keys: Tensor, values: Tensor, mask: Tensor | None = None) -> tuple[Tensor, Tensor]:
    """query [B, d], keys [B, L, d], values [B, L, v], mask bool [B, L] (True = attend).

    Returns (attended [B, v], weights [B, L]). Every row of `mask` needs at least one True.
    """
    energies = torch.einsum("bd,bld->bl", query, keys) / math.sqrt(query.shape[-1])
    if mask is not None:
        energies = energies.masked_fill(~mask, float("-inf"))
    weights = torch.softmax(energies, dim=-1)
    return torch.einsum("bl,blv->bv", weights, values), weights


class Attention(nn.Module):
    """Attn(keys_and_values, query): query and keys projected to `attention_size`; values as given
    (or linearly projected to `value_size` when it is set)."""

    def __init__(self, query_size: int, key_size: int, attention_size: int, value_size: int | None = None):
        super().__init__()
        self.query = nn.Linear(query_size, attention_size)
        self.key = nn.Linear(key_size, attention_size)
        self.value = nn.Linear(key_size, value_size) if value_size is not None else nn.Identity()

    def forward(self, query: Tensor, inputs: Tensor, mask: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """query [B, q], inputs [B, L, k] (keys and values), mask [B, L] -> ([B, v], weights [B, L])."""
        return scaled_dot_attention(self.query(query), self.key(inputs), self.value(inputs), mask)
