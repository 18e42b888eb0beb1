"""The progress monitor in IL (`il.progress_weight`): the label from the shards' goal distances
and the head's loss (the head itself: tests/models/test_progress_head.py)."""

import numpy as np
import pytest
import torch

from waypoint_vln.config import ConfigError
from waypoint_vln.train.builders import make_envs
from waypoint_vln.train.il import (
    GOAL_DISTANCE_KEY,
    ILTrainer,
    collect_round,
    episode_progress,
    load_sequences,
    read_shard,
)

from .conftest import small_config


def test_the_progress_label_is_the_covered_fraction_of_the_start_distance_clipped():
    got = episode_progress(torch.tensor([4.0, 3.0, 5.0, 1.0, 0.0]))
    assert got.tolist() == pytest.approx([0.0, 0.25, 0.0, 0.75, 1.0])   # a step away from the goal: 0, not negative
    assert episode_progress(torch.tensor([0.0, 0.0])).tolist() == [1.0, 1.0]


def test_a_progress_weight_without_the_head_is_refused(tiny_data, tmp_path):
    with pytest.raises(ConfigError, match="model.progress_monitor"):
        small_config(tiny_data, tmp_path, "il.progress_weight=0.5")
    with pytest.raises(ConfigError, match="il.progress_weight"):
        small_config(tiny_data, tmp_path, "il.progress_weight=-1", "model.progress_monitor=true")


def test_shards_store_goal_distances_and_training_fits_the_progress_head(tiny_data, tmp_path):
    cfg = small_config(tiny_data, tmp_path, "train.split_episodes=3", "train.num_envs=3", "il.mode=teacher_forcing",
                       "il.batch_episodes=3", "il.lr=3e-3", "model.progress_monitor=true", "il.progress_weight=1.0")
    trainer = ILTrainer(cfg, progress=False)
    envs = make_envs(cfg, "train", 3)
    paths = collect_round(cfg, envs, trainer.policy, 0, tmp_path / "data", torch.device("cpu"))
    for path in paths:
        distances = read_shard(path)[GOAL_DISTANCE_KEY].numpy()
        assert distances[0] > 3.0 and distances[-1] <= 0.5 + 1e-6     # the expert walks to the goal and stops
    batch = load_sequences(paths)
    assert batch.progress is not None and batch.progress.shape == batch.valid.shape
    last = batch.valid.sum(0) - 1
    assert np.allclose(batch.progress[last, torch.arange(3)].numpy(), 1.0, atol=0.2)
    query = trainer.policy.instruction_attention.query.weight.detach().clone()
    first = trainer.gradient_step(paths)["loss/progress_mse"]
    for _ in range(150):
        stats = trainer.gradient_step(paths)
    assert stats["loss/progress_mse"] < 0.5 * first
    assert not torch.equal(query, trainer.policy.instruction_attention.query.weight)


def test_shards_without_goal_distances_cannot_train_the_head(tiny_data, tmp_path):
    from waypoint_vln.fileio import DataFileError

    cfg = small_config(tiny_data, tmp_path, "train.split_episodes=2", "il.mode=teacher_forcing", "il.batch_episodes=2",
                       "model.progress_monitor=true", "il.progress_weight=1.0")
    trainer = ILTrainer(cfg, progress=False)
    paths = collect_round(cfg, make_envs(cfg, "train", 2), trainer.policy, 0, tmp_path / "data", torch.device("cpu"))
    batch = load_sequences(paths)
    with pytest.raises(DataFileError, match="goal distances"):
        trainer.update(batch._replace(progress=None))
