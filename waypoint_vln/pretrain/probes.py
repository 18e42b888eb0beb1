"""Linear probes: how much of a frame's room, objects, colours and doorways a frozen encoder's
features hold, as numbers.

Features are `objectives.pooled_features` of the encoder's maps (C * 4 numbers a frame),
standardised with the fitting frames' mean and std. Each probe is a logistic regression
(softmax over room types; one sigmoid per object category / colour; one for the doorway) with
L2 penalty `L2`, fitted full-batch by L-BFGS (`ITERATIONS`) on the fitting frames and scored on
the test frames:
- `room_accuracy`: share of test frames (with a room) whose room type is the arg-max;
- `object_map` / `color_map`: mean over labels with at least one positive test frame of the
  average precision of the label's scores;
- `door_accuracy`: share of test frames whose doorway-in-view bit is predicted right
  (`door_chance`: the larger class share of the test frames, what a constant guess gets).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from waypoint_vln.pretrain.frames import FrameSet
from waypoint_vln.pretrain.objectives import pooled_features

L2 = 1e-3
"""L2 penalty (per weight, mean loss units) of every probe."""
ITERATIONS = 100
"""L-BFGS iterations per probe."""
BATCH = 256
"""Frames per encoder forward pass."""


@torch.no_grad()
def encoder_features(encoder: nn.Module, images: np.ndarray) -> np.ndarray:
    """float32[N, D] pooled features of `images` (channels-last frames) through `encoder` in eval
    mode (its train / eval mode is restored)."""
    was_training = encoder.training
    encoder.eval()
    try:
        out = []
        for i in range(0, len(images), BATCH):
            chunk = images[i:i + BATCH]
            out.append(pooled_features(encoder(torch.from_numpy(chunk if chunk.dtype == np.uint8 else chunk.astype(np.float32)))))
    finally:
        encoder.train(was_training)
    return torch.cat(out).numpy()


def _fit(x: torch.Tensor, y: torch.Tensor, outputs: int, multi_label: bool) -> nn.Linear:
    torch.manual_seed(0)
    probe = nn.Linear(x.shape[1], outputs)
    nn.init.zeros_(probe.weight), nn.init.zeros_(probe.bias)
    optimizer = torch.optim.LBFGS(probe.parameters(), max_iter=ITERATIONS, line_search_fn="strong_wolfe")

    def closure():
        optimizer.zero_grad()
        logits = probe(x)
        loss = F.binary_cross_entropy_with_logits(logits, y) if multi_label else F.cross_entropy(logits, y)
        loss = loss + L2 * probe.weight.pow(2).sum()
        loss.backward()
        return loss

    optimizer.step(closure)
    return probe


def average_precision(scores: np.ndarray, positives: np.ndarray) -> float:
    """Average precision of `scores` ranking the boolean `positives` (nan when none is positive)."""
    if not positives.any():
        return float("nan")
    order = np.argsort(-scores, kind="stable")
    hits = positives[order].astype(np.float64)
    precision = np.cumsum(hits) / np.arange(1, len(hits) + 1)
    return float((precision * hits).sum() / hits.sum())


def probe_scores(fit_x: np.ndarray, fit: FrameSet, test_x: np.ndarray, test: FrameSet, colors: bool = True) -> dict[str, float]:
    """The probe metrics (module docstring) of features `fit_x` / `test_x` of frames `fit` / `test`."""
    mean, std = fit_x.mean(0), fit_x.std(0) + 1e-6
    xf = torch.from_numpy((fit_x - mean) / std).float()
    xt = torch.from_numpy((test_x - mean) / std).float()
    out: dict[str, float] = {}
    known_f, known_t = fit.room >= 0, test.room >= 0
    rooms = int(max(fit.room.max(), test.room.max())) + 1
    probe = _fit(xf[known_f], torch.from_numpy(fit.room[known_f]), rooms, multi_label=False)
    with torch.no_grad():
        out["room_accuracy"] = float((probe(xt[known_t]).argmax(1).numpy() == test.room[known_t]).mean())
    for key in ("objects", "colors") if colors else ("objects",):
        labels_f, labels_t = getattr(fit, key), getattr(test, key)
        probe = _fit(xf, torch.from_numpy(labels_f), labels_f.shape[1], multi_label=True)
        with torch.no_grad():
            scores = probe(xt).numpy()
        aps = [average_precision(scores[:, k], labels_t[:, k] > 0.5) for k in range(labels_t.shape[1])]
        out[f"{key.removesuffix('s')}_map"] = float(np.nanmean(aps)) if not all(np.isnan(aps)) else float("nan")
    probe = _fit(xf, torch.from_numpy(fit.door[:, None]), 1, multi_label=True)
    with torch.no_grad():
        predicted = probe(xt)[:, 0].numpy() > 0
    out["door_accuracy"] = float((predicted == (test.door > 0.5)).mean())
    out["door_chance"] = float(max(test.door.mean(), 1 - test.door.mean()))
    return out
