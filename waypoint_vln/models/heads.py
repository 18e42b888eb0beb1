"""Per-frame Offset and Distance heads: features [N, 12, F] -> a distribution with batch [N, 12].

kind `continuous`: a linear layer predicts (u, s); mean = centre + half_range * tanh(u) for
offsets (into [-max, max] radians) or low + (high - low) * sigmoid(u) for distances (metres);
sigma = softplus(s) + min_sigma; a `TruncatedNormal` on the bounds.
kind `discrete`: logits over the bin values (`BinnedCategorical`).
kind `none`: the fixed value (`FixedValue`), no parameters.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from waypoint_vln.models.distributions import (
    BinnedCategorical,
    ComponentDistribution,
    FixedValue,
    TruncatedNormal,
)

HEAD_KINDS = ("continuous", "discrete", "none")


class ComponentHead(nn.Module):
    """One action component (offset or distance) for every frame.

    squash: "tanh" (symmetric bounds, offsets) or "sigmoid" (distances); low / high: the
    continuous bounds; bins: the discrete values; fixed: the `none` value; min_sigma: the
    continuous sigma floor (same unit as the values).
    """

    def __init__(self, kind: str, in_size: int, *, squash: str, low: float, high: float, bins: list[float], fixed: float, min_sigma: float):
        super().__init__()
        if kind not in HEAD_KINDS:
            raise ValueError(f"ComponentHead: kind must be one of {HEAD_KINDS}, got {kind!r}")
        self.kind, self.squash = kind, squash
        self.low, self.high, self.fixed, self.min_sigma = float(low), float(high), float(fixed), float(min_sigma)
        self.register_buffer("bins", torch.tensor(bins, dtype=torch.float32), persistent=False)
        outputs = {"continuous": 2, "discrete": len(bins), "none": 0}[kind]
        self.linear = nn.Linear(in_size, outputs) if outputs else None

    def forward(self, features: Tensor) -> ComponentDistribution:
        if self.linear is None:
            return FixedValue(self.fixed, features.shape[:-1], features.device, features.dtype)
        out = self.linear(features)
        if self.kind == "discrete":
            return BinnedCategorical(out, self.bins)
        u, s = out.unbind(-1)
        if self.squash == "tanh":
            centre, half = 0.5 * (self.high + self.low), 0.5 * (self.high - self.low)
            mean = centre + half * torch.tanh(u)
        else:
            mean = self.low + (self.high - self.low) * torch.sigmoid(u)
        sigma = F.softplus(s) + self.min_sigma
        return TruncatedNormal(mean, sigma, self.low, self.high)
