"""IL with frozen encoders: shards store feature maps, the update never re-encodes or
back-propagates into the encoders, and truncated BPTT (`il.bptt_steps`) keeps the loss."""

import pytest
import torch

from waypoint_vln.fileio import DataFileError
from waypoint_vln.train.builders import make_envs
from waypoint_vln.train.il import ILTrainer, collect_round, load_sequences, read_shard

from .conftest import small_config

FROZEN = ("model.freeze_encoders=true", "model.allow_random_frozen_encoders=true", "il.mode=teacher_forcing",
          "train.split_episodes=4", "train.num_envs=2")


def _trainer_and_shards(tiny_data, out, *overrides, round_index=0):
    cfg = small_config(tiny_data, out, *FROZEN, *overrides)
    torch.manual_seed(0)
    trainer = ILTrainer(cfg, progress=False)
    envs = make_envs(cfg, "train", 2)
    for env in envs:
        env.episodes = env.episodes[:4]
    paths = collect_round(cfg, envs, trainer.policy, round_index, out / "il_data", torch.device("cpu"))
    return trainer, paths


def _encoder_params(trainer):
    return [p.detach().clone() for m in (trainer.policy.rgb_encoder, trainer.policy.depth_encoder) for p in m.parameters()]


def test_stored_features_give_the_loss_of_encoded_frames(tiny_data, tmp_path):
    frames, frame_paths = _trainer_and_shards(tiny_data, tmp_path / "frames", "il.store_features=false")
    feats, feat_paths = _trainer_and_shards(tiny_data, tmp_path / "features")
    for p, q in zip(frames.policy.state_dict().values(), feats.policy.state_dict().values(), strict=True):
        assert torch.equal(p, q)  # same weights
    shard = read_shard(feat_paths[0])
    assert "rgb" not in shard and shard["rgb_features"].dtype == torch.float16
    assert "rgb_features" not in read_shard(frame_paths[0])
    obs, _, valid, _ = load_sequences(feat_paths, feats.stored_encoder())
    assert obs["rgb_features"].shape[:3] == (valid.shape[0], len(feat_paths), 12) and "rgb" not in obs
    a, b = frames.gradient_step(frame_paths), feats.gradient_step(feat_paths)
    # float16 storage of the maps is the only difference
    assert b["loss/total"] == pytest.approx(a["loss/total"], rel=2e-4)
    assert b["il/grad_norm"] == pytest.approx(a["il/grad_norm"], rel=2e-3)


@pytest.mark.parametrize("store", ["true", "false"])
def test_a_frozen_encoder_gets_no_gradient_and_does_not_change(tiny_data, tmp_path, store):
    trainer, paths = _trainer_and_shards(tiny_data, tmp_path, f"il.store_features={store}")
    before, heads = _encoder_params(trainer), trainer.policy.stop_logit.weight.detach().clone()
    trainer.gradient_step(paths)
    for module in (trainer.policy.rgb_encoder, trainer.policy.depth_encoder):
        assert all(p.grad is None and not p.requires_grad for p in module.parameters())
    assert all(torch.equal(p, q) for p, q in zip(before, _encoder_params(trainer), strict=True))
    assert not torch.equal(heads, trainer.policy.stop_logit.weight)  # the rest of the policy learns


def test_truncated_bptt_keeps_the_loss_and_a_long_chunk_is_the_full_step(tiny_data, tmp_path):
    def step(bptt):
        trainer, paths = _trainer_and_shards(tiny_data, tmp_path / str(bptt), f"il.bptt_steps={bptt}")
        stats = trainer.gradient_step(paths[:4])
        return stats, [p.detach().clone() for p in trainer.policy.parameters()], load_sequences(paths[:4], trainer.stored_encoder())[1].shape[0]

    full, full_params, longest = step(0)
    long, long_params, _ = step(longest)
    assert long == full and all(torch.equal(p, q) for p, q in zip(full_params, long_params, strict=True))
    short, short_params, _ = step(2)
    assert longest > 2
    assert short["loss/total"] == pytest.approx(full["loss/total"], rel=1e-5)  # same forward values
    assert short["il/pano_accuracy"] == pytest.approx(full["il/pano_accuracy"], rel=1e-6)
    assert short["il/grad_norm"] != pytest.approx(full["il/grad_norm"], rel=1e-4)  # gradients cut at chunk ends
    assert any(not torch.equal(p, q) for p, q in zip(full_params, short_params, strict=True))


def test_features_of_other_encoder_weights_are_refused(tiny_data, tmp_path):
    trainer, paths = _trainer_and_shards(tiny_data, tmp_path, "il.mode=dagger", "il.beta=0.5", round_index=1)
    with torch.no_grad():
        next(trainer.policy.rgb_encoder.parameters()).add_(0.01)
    trainer._encoder_fingerprint = None
    with pytest.raises(DataFileError, match=r"other encoder weights.*recollect"):
        trainer.gradient_step(paths)


def test_a_data_dir_mixing_frames_and_features_is_refused(tiny_data, tmp_path):
    frames, frame_paths = _trainer_and_shards(tiny_data, tmp_path / "frames", "il.store_features=false")
    feats, feat_paths = _trainer_and_shards(tiny_data, tmp_path / "features")
    with pytest.raises(DataFileError, match="one IL data dir holds one kind"):
        load_sequences([feat_paths[0], frame_paths[0]], feats.stored_encoder())
