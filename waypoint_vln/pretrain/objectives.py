"""The pretraining objectives: per-encoder heads on pooled feature maps and their losses.

Each encoder's map [B, C, h, w] is average-pooled to `POOL` x `POOL` cells and flattened
(`pooled_features`, also what the linear probes read); one linear head per objective reads it.
Objectives (labels: `pretrain.frames`), summed with weight 1:
- RGB: `room` (cross-entropy over room types, frames without a room ignored), `objects` and
  `colors` (multi-label binary cross-entropy), `door` (binary cross-entropy);
- depth: `room`, `objects`, `door` (geometry tells a bed from a table and a doorway from a wall)
  and `clearance` (smooth L1 on the sigmoid of the head: walkable distance in 5 directions).
Depth gets no colour head (colour is invisible to it), RGB no clearance head (its depth cue is
weak at 48 px; the depth encoder carries free space).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from waypoint_vln.pretrain.frames import CLEARANCE_ANGLES_DEG, LabelVocab

POOL = 2
"""Pooled feature map side: features are C * POOL * POOL numbers per frame."""
OBJECTIVES = {"rgb": ("room", "objects", "colors", "door"), "depth": ("room", "objects", "door", "clearance")}
"""Objective names per modality."""


def pooled_features(maps: Tensor) -> Tensor:
    """[B, C, h, w] -> [B, C * POOL * POOL] (adaptive average pooling, flattened)."""
    return F.adaptive_avg_pool2d(maps, POOL).flatten(1)


def output_sizes(vocab: LabelVocab) -> dict[str, int]:
    """Head output size of each objective."""
    return {"room": len(vocab.rooms), "objects": len(vocab.categories), "colors": len(vocab.colors),
            "door": 1, "clearance": len(CLEARANCE_ANGLES_DEG)}


class PretrainHeads(nn.Module):
    """The linear heads of one modality's objectives, on `pooled_features` of `channels` maps."""

    def __init__(self, modality: str, channels: int, vocab: LabelVocab):
        super().__init__()
        sizes = output_sizes(vocab)
        self.objectives = OBJECTIVES[modality]
        self.heads = nn.ModuleDict({name: nn.Linear(channels * POOL * POOL, sizes[name]) for name in self.objectives})

    def losses(self, maps: Tensor, labels: dict[str, Tensor]) -> dict[str, Tensor]:
        """Loss of each objective (scalars) for a batch of maps and its labels (`FrameSet` fields as tensors)."""
        x = pooled_features(maps)
        out = {}
        for name in self.objectives:
            logits = self.heads[name](x)
            if name == "room":
                known = labels["room"] >= 0
                out[name] = F.cross_entropy(logits[known], labels["room"][known]) if known.any() else logits.sum() * 0.0
            elif name == "door":
                out[name] = F.binary_cross_entropy_with_logits(logits[:, 0], labels["door"])
            elif name == "clearance":
                out[name] = F.smooth_l1_loss(torch.sigmoid(logits), labels["clearance"], beta=0.1)
            else:
                out[name] = F.binary_cross_entropy_with_logits(logits, labels[name])
        return out
