"""`waypoint-vln bench pretrain`: linear probes of frozen encoders on frames of unseen houses
(probe definitions: `pretrain.probes`; docs/pretrain.md lists the measured numbers).

Encoders compared (same architecture, the weight files' `model` shape keys):
- `pretrained`: the weight files (default the shipped `pkg:encoders/compact-{rgb,depth}.pt`);
- `random`: that architecture at the initialisation pretraining starts from (seed 0);
- `il`: the encoders an imitation-learning checkpoint learned end to end (`--il-checkpoint`;
  left out, with `il_note` saying so, when none is given).
Frames: the probes are fitted on `FIT_POSES` panoramas per train scene and scored on `TEST_POSES`
per val_unseen scene (both drawn from the `PROBE_POSES` seed stream, not the pretraining poses).
Without `--data` a `tiny` benchmark is generated in a temporary folder (a smoke run).
Fields: `<encoder>/<modality>/<metric>` (metrics: `room_accuracy`, `object_map`, `color_map`
(RGB only), `door_accuracy`, `door_chance`), plus `fit_frames`, `test_frames`, `data_dir`,
`weights`, `il_checkpoint`, `seconds`.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

import torch

from waypoint_vln import seeding
from waypoint_vln.builtin.benchmark import generate_benchmark
from waypoint_vln.models.wpn import ModelConfig, WaypointPolicy, build_encoders
from waypoint_vln.pretrain.frames import LabelVocab, render_frames, split_scene_ids, train_scene_ids
from waypoint_vln.pretrain.probes import encoder_features, probe_scores
from waypoint_vln.pretrain.weights import SHIPPED_COMPACT_WEIGHTS, read_sidecar
from waypoint_vln.sim.simulator import SimConfig

FIT_POSES, TEST_POSES = 4, 16
"""Panoramas per train scene (probe fitting) and per val_unseen scene (probe scoring)."""
QUICK_FIT_POSES, QUICK_TEST_POSES = 2, 4
TORCH_THREADS = 1


def run(quick: bool = False, data_dir: str | Path | None = None, rgb_weights: str = SHIPPED_COMPACT_WEIGHTS["rgb"],
        depth_weights: str = SHIPPED_COMPACT_WEIGHTS["depth"], il_checkpoint: str | Path | None = None) -> dict:
    """Probe the encoders (module docstring) on `data_dir` (a temporary `tiny` when None)."""
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(TORCH_THREADS)
    try:
        if data_dir is not None:
            return _measure(Path(data_dir), quick, rgb_weights, depth_weights, il_checkpoint)
        with tempfile.TemporaryDirectory(prefix="bench_pretrain_") as tmp:
            generate_benchmark(Path(tmp) / "data", "tiny", seed=0, workers=1)
            return _measure(Path(tmp) / "data", quick, rgb_weights, depth_weights, il_checkpoint)
    finally:
        torch.set_num_threads(previous_threads)


def _encoders(rgb_weights: str, depth_weights: str, il_checkpoint) -> tuple[ModelConfig, dict, LabelVocab | None]:
    meta = read_sidecar(rgb_weights)
    shape = ModelConfig(**meta["model"])
    encoders = {"pretrained": build_encoders(dataclasses.replace(shape, rgb_weights=rgb_weights, depth_weights=depth_weights))}
    torch.manual_seed(seeding.torch_seed(0, seeding.TorchStream.PRETRAIN_INIT))
    encoders["random"] = build_encoders(shape, load_pretrained=False)
    if il_checkpoint:
        policy = WaypointPolicy.load(il_checkpoint)
        encoders["il"] = (policy.rgb_encoder, policy.depth_encoder)
    return shape, encoders, LabelVocab.from_dict(meta["labels"])


def _measure(data_dir: Path, quick: bool, rgb_weights: str, depth_weights: str, il_checkpoint) -> dict:
    started = time.perf_counter()
    shape, encoders, vocab = _encoders(rgb_weights, depth_weights, il_checkpoint)
    sim = SimConfig(rgb_size=shape.rgb_size, depth_size=shape.depth_size)
    fit_poses, test_poses = (QUICK_FIT_POSES, QUICK_TEST_POSES) if quick else (FIT_POSES, TEST_POSES)
    stream = seeding.RunStream.PROBE_POSES
    fit, _ = render_frames(data_dir, train_scene_ids(data_dir), sim, fit_poses, 0, stream, vocab)
    test, _ = render_frames(data_dir, split_scene_ids(data_dir, "val_unseen"), sim, test_poses, 1, stream, vocab)
    result: dict = {"data_dir": str(data_dir), "weights": [rgb_weights, depth_weights],
                    "il_checkpoint": str(il_checkpoint) if il_checkpoint else None,
                    "fit_frames": len(fit), "test_frames": len(test), "torch_threads": torch.get_num_threads()}
    if not il_checkpoint:
        result["il_note"] = "no --il-checkpoint given: the encoders of an end-to-end IL run are not probed"
    for name, (rgb, depth) in encoders.items():
        for modality, encoder, frames_of in (("rgb", rgb, lambda f: f.rgb), ("depth", depth, lambda f: f.depth)):
            scores = probe_scores(encoder_features(encoder, frames_of(fit)), fit, encoder_features(encoder, frames_of(test)),
                                  test, colors=modality == "rgb")
            result.update({f"{name}/{modality}/{k}": v for k, v in scores.items()})
    result["seconds"] = time.perf_counter() - started
    return result
