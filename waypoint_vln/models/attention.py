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
    """Attn(inputs, query) with learned projections: energy_l = (W_q q + b_q) . (W_k x_l) / sqrt(A),
    output = W_v (sum_l w_l x_l) + b_v (or the plain weighted sum when `value_size` is None).

    Computed in the cheaper but identical order: the query is mapped into input space
    (W_k^T (W_q q + b_q)) instead of projecting every input position; a key bias would add the
    same energy to every position, so the key projection has none. This is exactly 1x1-conv
    keys / values over a feature map.
    """

    def __init__(self, query_size: int, key_size: int, attention_size: int, value_size: int | None = None):
        super().__init__()
        self.scale = 1.0 / math.sqrt(attention_size)
        self.query = nn.Linear(query_size, attention_size)
        self.key = nn.Linear(key_size, attention_size, bias=False)
        self.value = nn.Linear(key_size, value_size) if value_size is not None else nn.Identity()

    def forward(self, query: Tensor, inputs: Tensor, mask: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """query [B, q]; inputs [B, *S, L, k] (S: optional extra dims sharing the query, e.g. the
        12 frames); mask bool [B, *S, L] or None -> (output [B, *S, v], weights [B, *S, L])."""
        q = (self.query(query) @ self.key.weight) * self.scale  # [B, k]
        q = q.view(q.shape[0], *([1] * (inputs.dim() - 3)), q.shape[1], 1)
        energies = (inputs @ q).squeeze(-1)
        if mask is not None:
            energies = energies.masked_fill(~mask, float("-inf"))
        weights = torch.softmax(energies, dim=-1)
        pooled = (weights.unsqueeze(-2) @ inputs).squeeze(-2)
        return self.value(pooled), weights
