"""The checkpoint record: WaypointPolicy.save / load round trip, trainer fields, format checks."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from waypoint_vln.fileio import DataFileError
from waypoint_vln.models.checkpoint import CHECKPOINT_FORMAT, FORMAT_VERSION, Checkpoint
from waypoint_vln.models.wpn import ModelConfig, WaypointPolicy

SMALL = ModelConfig(rgb_size=32, depth_size=32, compact_channels=[4, 8], hidden_size=16, instruction_hidden_size=8,
                    attention_size=8, rgb_feature_size=8, depth_feature_size=8, summary_size=8, context_size=8)


@pytest.fixture
def policy(embeddings) -> WaypointPolicy:
    torch.manual_seed(0)
    return WaypointPolicy(SMALL, embeddings)


def _same_actions(a: WaypointPolicy, b: WaypointPolicy, make_obs) -> bool:
    obs = make_obs((2,), size=32)
    masks = torch.zeros(2)
    out_a = a.act(obs, a.initial_state(2), masks, deterministic=True)[0]
    out_b = b.act(obs, b.initial_state(2), masks, deterministic=True)[0]
    return all(torch.equal(getattr(out_a, k), getattr(out_b, k)) for k in ("stop", "frame", "offset", "distance"))


def test_save_and_load_round_trip_the_policy_and_the_trainer_fields(policy, tmp_path, obs_factory):
    path = policy.save(tmp_path / "p.pt", trainer="il", seed=3, counters={"epochs": 2}, metrics={"best_spl": 0.5},
                       resume={"position": {"round": 1}})
    loaded = WaypointPolicy.load(path)
    assert not loaded.training and loaded.config == SMALL and loaded.vocab_size == policy.vocab_size
    for (name, p), q in zip(policy.state_dict().items(), loaded.state_dict().values(), strict=True):
        assert torch.equal(p, q), name
    assert _same_actions(policy.eval(), loaded, obs_factory)
    ckpt = Checkpoint.read(path)
    assert (ckpt.trainer, ckpt.seed, ckpt.counters, ckpt.metrics) == ("il", 3, {"epochs": 2}, {"best_spl": 0.5})
    assert ckpt.resume == {"position": {"round": 1}} and ckpt.embedding_dim == 50
    raw = torch.load(path, weights_only=True)  # plain data only
    assert raw["format"] == CHECKPOINT_FORMAT and raw["format_version"] == FORMAT_VERSION


def test_foreign_files_and_unknown_versions_are_one_line_errors_naming_the_file(policy, tmp_path):
    junk = tmp_path / "junk.pt"
    junk.write_text("not a checkpoint")
    with pytest.raises(DataFileError, match=r"junk\.pt: not a readable torch checkpoint"):
        Checkpoint.read(junk)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(2)}, other)
    with pytest.raises(DataFileError, match=r"other\.pt: not a waypoint-vln checkpoint"):
        WaypointPolicy.load(other)
    future = tmp_path / "future.pt"
    torch.save({**policy.checkpoint().to_dict(), "format_version": FORMAT_VERSION + 1}, future)
    with pytest.raises(DataFileError, match=rf"future\.pt: checkpoint format version {FORMAT_VERSION + 1} is not supported"):
        Checkpoint.read(future)
    extra = tmp_path / "extra.pt"
    torch.save({**policy.checkpoint().to_dict(), "surprise": 1}, extra)
    with pytest.raises(DataFileError, match=r"extra\.pt: checkpoint has unknown field\(s\) surprise"):
        Checkpoint.read(extra)
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        Checkpoint.read(tmp_path / "missing.pt")


def test_version_1_files_load_as_policies_without_resume_state(policy, tmp_path, obs_factory):
    v1 = tmp_path / "v1.pt"
    torch.save({"format": "waypoint-vln-checkpoint-1", "config": {"model": dataclasses.asdict(SMALL), "seed": 4},
                "trainer": "il", "model": policy.state_dict(), "vocab_size": policy.vocab_size,
                "optimizer": {}, "counters": {"epochs": 1}, "data": {}, "rng": [], "metrics": {}}, v1)
    ckpt = Checkpoint.read(v1)
    assert ckpt.trainer == "il" and ckpt.seed == 4 and ckpt.counters == {"epochs": 1} and ckpt.resume == {}
    assert _same_actions(policy.eval(), WaypointPolicy.load(v1), obs_factory)


def test_load_weights_refuses_another_vocabulary_or_architecture(policy, tmp_path, embeddings):
    ckpt = policy.checkpoint()
    smaller = WaypointPolicy(SMALL, embeddings[:10])
    with pytest.raises(DataFileError, match="init.pt: its vocabulary has 40 words, this policy's 10"):
        smaller.load_weights(ckpt, "init.pt")
    wider = WaypointPolicy(dataclasses.replace(SMALL, hidden_size=24), embeddings)
    with pytest.raises(DataFileError, match="init.pt: its weights do not fit this model config"):
        wider.load_weights(ckpt, "init.pt")
    bad = tmp_path / "bad_config.pt"
    Checkpoint(**{**dataclasses.asdict(ckpt), "model_config": {**ckpt.model_config, "colour": "red"}}).write(bad)
    with pytest.raises(DataFileError, match=r"bad_config\.pt: model config: unknown key\(s\) colour"):
        WaypointPolicy.load(bad)
