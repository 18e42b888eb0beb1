"""Encoder pretraining (`waypoint_vln.pretrain`) on the tiny benchmark: the loss falls, only train
scenes are rendered, weight files load with their recorded identity, resume ends where an
uninterrupted run ends, and the probes run."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from waypoint_vln.config import ConfigError, load_config
from waypoint_vln.data.episodes import load_split, write_split
from waypoint_vln.fileio import DataFileError, read_json
from waypoint_vln.models.wpn import ModelConfig, build_encoders
from waypoint_vln.pretrain import frames as frames_module
from waypoint_vln.pretrain.config import PretrainConfig, load_pretrain_config
from waypoint_vln.pretrain.frames import PretrainDataError, split_scene_ids, train_scene_ids
from waypoint_vln.pretrain.probes import encoder_features, probe_scores
from waypoint_vln.pretrain.trainer import PretrainRun, pretrain
from waypoint_vln.pretrain.weights import read_sidecar
from waypoint_vln.progress import ProgressBar
from waypoint_vln.train.signals import StopRequest


def small_pretrain_config(data_dir, out_dir, *overrides: str) -> PretrainConfig:
    """A fast pretraining run: 32 px frames, a small compact encoder, 3 panoramas a scene."""
    return load_config(PretrainConfig, None, [
        f"data_dir={data_dir}", f"out_dir={out_dir}", "model.rgb_size=32", "model.depth_size=32",
        "model.compact_channels=[8,16]", "pretrain.poses_per_scene=3", "pretrain.label_rays=8",
        "pretrain.epochs=2", "pretrain.batch_frames=16", "pretrain.lr=0.003", *overrides])


def test_the_shipped_pretrain_configs_load():
    compact, paper = load_pretrain_config("pretrain-compact"), load_pretrain_config("pretrain-paper")
    assert (compact.model.encoder, compact.sim.rgb_size, compact.model.compact_channels) == ("compact", 48, [16, 32])
    assert (paper.model.encoder, paper.sim.rgb_size, paper.sim.depth_size) == ("resnet", 224, 256)


def test_pretraining_refuses_frozen_encoders(tiny_data, tmp_path):
    with pytest.raises(ConfigError, match="model.freeze_encoders"):
        small_pretrain_config(tiny_data, tmp_path, "model.freeze_encoders=true")


def test_pretraining_on_tiny_reduces_its_loss(tiny_data, tmp_path):
    run = PretrainRun(small_pretrain_config(tiny_data, tmp_path, "pretrain.poses_per_scene=6"), progress=False)
    with ProgressBar(0, "test", enabled=False) as bar:
        losses = [run.train_epoch(bar)["pretrain/loss"] for _ in range(6)]
    assert losses[-1] < 0.9 * losses[0], losses


def test_pretraining_renders_train_scenes_only(tiny_data, tmp_path, monkeypatch):
    loaded = []
    original = frames_module.Simulator.from_scene_file

    def recording(path, *args, **kwargs):
        loaded.append(path)
        return original(path, *args, **kwargs)

    monkeypatch.setattr(frames_module.Simulator, "from_scene_file", staticmethod(recording))
    run = PretrainRun(small_pretrain_config(tiny_data, tmp_path), progress=False)
    train = set(split_scene_ids(tiny_data, "train"))
    held_out = set(split_scene_ids(tiny_data, "val_unseen")) | set(split_scene_ids(tiny_data, "test"))
    assert train and held_out and not train & held_out
    assert set(run.frames.scene_ids) == train and set(np.unique(run.frames.scene)) == set(range(len(train)))
    assert loaded and all(p.relative_to(tiny_data / "scenes").as_posix() in train for p in loaded)


def test_a_benchmark_whose_unseen_split_uses_a_train_scene_is_refused(tiny_data, tmp_path):
    import shutil

    data = tmp_path / "data"
    shutil.copytree(tiny_data, data)
    split = load_split(data, "val_unseen", check=False)
    train_scene = split_scene_ids(data, "train")[0]
    episodes = [dataclasses.replace(split.episodes[0], scene_id=train_scene), *split.episodes[1:]]
    write_split(data, "val_unseen", episodes, split.vocab, split.ground_truth)
    with pytest.raises(PretrainDataError, match=f"val_unseen.*{train_scene}.*must not see val_unseen"):
        train_scene_ids(data)


def test_weight_files_load_with_their_identity(tiny_data, tmp_path):
    cfg = small_pretrain_config(tiny_data, tmp_path / "run")
    written = pretrain(cfg, progress=False)
    meta = read_sidecar(written["rgb"])
    assert (meta["modality"], meta["seed"], meta["epochs"], meta["benchmark"]["scenes"]) == ("rgb", 0, 2, 2)
    assert meta["benchmark"]["profile"] == "tiny" and meta["model"]["compact_channels"] == [8, 16]
    assert meta["benchmark"]["benchmark_version"] == read_json(tiny_data / "benchmark.json")["benchmark_version"] is not None
    shape = ModelConfig(**meta["model"])
    rgb, depth = build_encoders(dataclasses.replace(shape, rgb_weights=str(written["rgb"]), depth_weights=str(written["depth"])))
    frames = torch.randint(0, 256, (3, 32, 32, 3), dtype=torch.uint8)
    first = rgb(frames)
    again, _ = build_encoders(dataclasses.replace(shape, rgb_weights=str(written["rgb"]), depth_weights=str(written["depth"])))
    assert torch.equal(first, again(frames))
    assert torch.equal(depth.net[0].weight, torch.load(written["depth"], weights_only=True)["net.0.weight"])
    data = bytearray(written["rgb"].read_bytes())
    data[len(data) // 2] ^= 0xFF
    written["rgb"].write_bytes(bytes(data))
    with pytest.raises(DataFileError, match="sha256"):
        read_sidecar(written["rgb"])


class _StopAfter(StopRequest):
    """A stop request that arrives after the first `checks` polls."""

    def __init__(self, checks: int):
        super().__init__()
        self.checks = checks

    @property
    def requested(self) -> bool:
        self.checks -= 1
        return self.checks < 0

    @requested.setter
    def requested(self, value: bool) -> None:
        pass


def test_a_resumed_pretraining_run_ends_with_the_same_weights(tiny_data, tmp_path):
    full = pretrain(small_pretrain_config(tiny_data, tmp_path / "full", "pretrain.epochs=3"), progress=False)
    cfg = small_pretrain_config(tiny_data, tmp_path / "part", "pretrain.epochs=2")
    assert pretrain(cfg, progress=False, stop=_StopAfter(1)) == {}  # stopped after its first epoch
    assert torch.load(tmp_path / "part" / "latest.pt", weights_only=False)["epochs_done"] == 1
    with pytest.raises(FileExistsError):
        pretrain(cfg, progress=False)
    with pytest.raises(ConfigError, match="pretrain.lr"):
        pretrain(dataclasses.replace(cfg, pretrain=dataclasses.replace(cfg.pretrain, lr=0.1)), progress=False, resume=True)
    # the epoch count may change on resume: 1 + 2 more epochs equal 3 from the start
    resumed = pretrain(dataclasses.replace(cfg, pretrain=dataclasses.replace(cfg.pretrain, epochs=3)), progress=False, resume=True)
    assert read_sidecar(resumed["rgb"])["epochs"] == 3
    for modality in ("rgb", "depth"):
        a, b = (torch.load(p[modality], weights_only=True) for p in (full, resumed))
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_probes_score_every_metric(tiny_data):
    from waypoint_vln.pretrain.frames import render_frames
    from waypoint_vln.seeding import RunStream
    from waypoint_vln.sim.simulator import SimConfig

    sim = SimConfig(rgb_size=32, depth_size=32, render_threads=1)
    fit, vocab = render_frames(tiny_data, train_scene_ids(tiny_data), sim, 3, 0, RunStream.PROBE_POSES, label_rays=8)
    test, _ = render_frames(tiny_data, split_scene_ids(tiny_data, "val_unseen"), sim, 3, 1, RunStream.PROBE_POSES, vocab, label_rays=8)
    rgb, _ = build_encoders(ModelConfig(rgb_size=32, depth_size=32, compact_channels=[8, 16]), load_pretrained=False)
    scores = probe_scores(encoder_features(rgb, fit.rgb), fit, encoder_features(rgb, test.rgb), test)
    assert set(scores) == {"room_accuracy", "object_map", "color_map", "door_accuracy", "door_chance"}
    assert all(0.0 <= v <= 1.0 for v in scores.values()), scores


@pytest.mark.parametrize("modality", ["rgb", "depth"])
def test_the_shipped_compact_encoders_load_with_their_recorded_identity(modality):
    from waypoint_vln.pretrain.weights import SHIPPED_COMPACT_WEIGHTS

    meta = read_sidecar(SHIPPED_COMPACT_WEIGHTS[modality])  # checks the bytes' sha256
    assert meta["modality"] == modality and meta["benchmark"]["profile"] == "standard" and meta["benchmark"]["split"] == "train"
    assert meta["model"] == {"encoder": "compact", "rgb_size": 48, "depth_size": 48, "compact_channels": [16, 32], "compact_patch": 4}
    assert meta["config"]["name"] == "pretrain-compact" and meta["seed"] == meta["config"]["seed"] == 0
    config = ModelConfig(rgb_weights=SHIPPED_COMPACT_WEIGHTS["rgb"], depth_weights=SHIPPED_COMPACT_WEIGHTS["depth"], freeze_encoders=True)
    frames = torch.randint(0, 256, (2, 48, 48, 3), dtype=torch.uint8) if modality == "rgb" else torch.rand(2, 48, 48, 1)
    index = 0 if modality == "rgb" else 1
    first, second = build_encoders(config)[index](frames), build_encoders(config)[index](frames)
    assert torch.equal(first, second)
    torch.manual_seed(0)
    assert not torch.equal(first, build_encoders(config, load_pretrained=False)[index](frames))


def test_bench_pretrain_probes_every_encoder(tiny_data, tmp_path):
    from waypoint_vln.bench import pretrain as bench_pretrain
    from waypoint_vln.models.variants import variant
    from waypoint_vln.models.wpn import WaypointPolicy

    il = tmp_path / "il.pt"
    WaypointPolicy(variant("wpn-dc"), torch.zeros(5, 50)).save(il, trainer="il", seed=0)
    result = bench_pretrain.run(quick=True, data_dir=tiny_data, il_checkpoint=il)
    for encoder in ("pretrained", "random", "il"):
        assert 0.0 <= result[f"{encoder}/rgb/room_accuracy"] <= 1.0 and 0.0 <= result[f"{encoder}/depth/object_map"] <= 1.0
        assert f"{encoder}/rgb/color_map" in result and f"{encoder}/depth/color_map" not in result
    assert result["fit_frames"] == 2 * 2 * 12 and result["test_frames"] == 1 * 4 * 12 and "il_note" not in result
