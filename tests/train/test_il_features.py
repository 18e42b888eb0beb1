"""Frozen encoders: IL shards and the PPO rollout store feature maps, the updates never re-encode
or back-propagate into the encoders, and truncated BPTT (`il.bptt_steps`) keeps the IL loss."""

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
    obs, _, valid, _, _ = load_sequences(feat_paths, feats.stored_encoder())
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


def test_batches_read_ahead_are_the_batches(tiny_data, tmp_path):
    trainer, paths = _trainer_and_shards(tiny_data, tmp_path)
    batches = [paths[:2], paths[2:4], paths[:1]]
    ahead = list(trainer.loaded_ahead(batches))
    assert len(ahead) == 3
    for got, paths_of in zip(ahead, batches, strict=True):
        want = trainer.load_batch(paths_of)
        assert torch.equal(got.masks, want.masks) and all(torch.equal(got.obs[k], want.obs[k]) for k in want.obs)
    reader = trainer.loaded_ahead(batches)
    next(reader)
    reader.close()  # a stop request leaves the loop early: the pending read is dropped
    assert list(trainer.loaded_ahead([])) == []


def test_ppo_update_with_stored_features_never_runs_the_encoders(tiny_data, tmp_path):
    from waypoint_vln.data.episodes import load_split
    from waypoint_vln.env.vector import SyncVectorEnv
    from waypoint_vln.train.actor_critic import WaypointActorCritic
    from waypoint_vln.train.builders import build_policy, env_factories
    from waypoint_vln.train.ddppo import PPOTrainer
    from waypoint_vln.train.distributed import DistributedContext

    cfg = small_config(tiny_data, tmp_path, "train.algorithm=ppo", "ppo.rollout_steps=4", "ppo.num_mini_batches=2",
                       "model.freeze_encoders=true", "model.allow_random_frozen_encoders=true")
    policy = build_policy(cfg.model, load_split(cfg.data_dir, "train", check=False))
    envs = SyncVectorEnv(env_factories(cfg, "train", 0, 2))
    trainer = PPOTrainer(cfg.ppo, WaypointActorCritic(policy, "cpu", True, torch.Generator().manual_seed(0)),
                         envs, DistributedContext())
    trainer.collect()
    calls = []
    hooks = [m.register_forward_hook(lambda *_: calls.append(1)) for m in (policy.rgb_encoder, policy.depth_encoder)]
    before = [p.detach().clone() for m in (policy.rgb_encoder, policy.depth_encoder) for p in m.parameters()]
    head = policy.stop_logit.weight.detach().clone()
    trainer.update()
    for hook in hooks:
        hook.remove()
    envs.close()
    assert calls == []
    assert all(torch.equal(p, q) for p, q in zip(before, [p for m in (policy.rgb_encoder, policy.depth_encoder)
                                                          for p in m.parameters()], strict=True))
    assert not torch.equal(head, policy.stop_logit.weight)
