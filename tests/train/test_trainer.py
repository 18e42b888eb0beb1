"""The trainer skeleton shared by IL and DD-PPO: what a checkpoint records, init_checkpoint, and
the resume checks (trainer kind, resume state)."""

import pytest
import torch

from waypoint_vln.builtin.benchmark import BENCHMARK_VERSION
from waypoint_vln.config import ConfigError, to_dict
from waypoint_vln.fileio import DataFileError
from waypoint_vln.models.checkpoint import Checkpoint
from waypoint_vln.train.ddppo import PPORun
from waypoint_vln.train.il import ILTrainer

from .conftest import small_config

PPO = ("train.algorithm=ppo", "ppo.num_updates=1", "ppo.rollout_steps=2", "ppo.num_mini_batches=1")


def test_a_trainer_checkpoint_records_the_run(tiny_data, tmp_path):
    cfg = small_config(tiny_data, tmp_path, "seed=5")
    trainer = ILTrainer(cfg, progress=False)
    ckpt = Checkpoint.read(trainer.save("snapshot.pt"))
    assert ckpt.trainer == "il" and ckpt.seed == 5 and ckpt.experiment == to_dict(cfg)
    assert ckpt.model_config == ckpt.experiment["model"]
    identity = {k: v for k, v in ckpt.benchmark.items() if k != "profile"}
    assert identity == {"data_dir": str(tiny_data), "split": "train", "episodes": len(trainer.train_split.episodes), "seed": 0,
                        "version": BENCHMARK_VERSION}
    assert ckpt.benchmark["profile"]["name"] == "tiny"
    assert ckpt.counters == {"epochs": 0, "gradient_steps": 0, "samples": 0}
    assert ckpt.metrics == {"best_spl": -1.0, "best_success": 0.0, "best_step": -1}
    assert set(ckpt.resume) == {"optimizer", "position", "shards", "rng"} and len(ckpt.resume["rng"]) == 1


def test_ppo_starts_from_an_il_checkpoint_but_resumes_only_its_own(tiny_data, tmp_path):
    il = ILTrainer(small_config(tiny_data, tmp_path / "il"), progress=False)
    with torch.no_grad():
        for p in il.policy.parameters():
            p.add_(0.5)  # weights no fresh policy has
    il_ckpt = il.save("il.pt")
    run = PPORun(small_config(tiny_data, tmp_path / "ppo", *PPO, f"train.init_checkpoint={il_ckpt}"), progress=False)
    for (name, p), q in zip(il.policy.state_dict().items(), run.policy.state_dict().values(), strict=True):
        assert torch.equal(p, q), name

    ppo_cfg = small_config(tiny_data, tmp_path / "resume", *PPO)
    il.policy.save(tmp_path / "resume" / "latest.pt", trainer="il", experiment=to_dict(ppo_cfg), resume={"rng": []})
    with pytest.raises(ConfigError, match=r"latest\.pt: written by the 'il' trainer, cannot resume it with 'ppo'"):
        PPORun(ppo_cfg, progress=False).run(resume=True)
    il.policy.save(tmp_path / "resume" / "latest.pt", trainer="ppo", experiment=to_dict(ppo_cfg))
    with pytest.raises(DataFileError, match=r"latest\.pt: holds no resume state"):
        PPORun(ppo_cfg, progress=False).run(resume=True)


def test_init_checkpoint_names_a_shipped_agent_with_pkg(tiny_data, tmp_path):
    from waypoint_vln.models.encoders import SHIPPED_WEIGHTS_DIR

    with pytest.raises(FileNotFoundError, match=f"{SHIPPED_WEIGHTS_DIR / 'agents' / 'no-such-agent.pt'}: checkpoint not found"):
        ILTrainer(small_config(tiny_data, tmp_path / "a", "train.init_checkpoint=pkg:agents/no-such-agent.pt"), progress=False)


def test_init_checkpoint_of_another_architecture_is_a_one_line_error(tiny_data, tmp_path):
    other = ILTrainer(small_config(tiny_data, tmp_path / "a", "model.hidden_size=24"), progress=False).save("a.pt")
    with pytest.raises(DataFileError, match=r"a\.pt: its weights do not fit this model config"):
        ILTrainer(small_config(tiny_data, tmp_path / "b", f"train.init_checkpoint={other}"), progress=False)


def test_periodic_evaluation_plays_episodes_spread_over_the_eval_split_s_scenes(tiny_data, tmp_path, monkeypatch):
    from waypoint_vln.data.episodes import load_split, spread_sample
    from waypoint_vln.train import trainer as trainer_module

    played = []
    monkeypatch.setattr(trainer_module, "evaluate_policy", lambda policy, envs, ids, device: played.extend(ids) or {"spl": 0.0})
    ILTrainer(small_config(tiny_data, tmp_path, "train.eval_split=val_seen", "train.eval_episodes=3"), progress=False).evaluate()
    episodes = load_split(tiny_data, "val_seen", check=False).episodes
    assert played == [e.episode_id for e in spread_sample(episodes, 3)]
    scenes = {e.episode_id: e.scene_id for e in episodes}
    assert len({scenes[i] for i in played}) == len(set(scenes.values())) > 1   # not the first 3, one scene
