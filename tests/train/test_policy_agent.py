"""A checkpoint as an evaluator agent: picklable factory, mode actions, same weights, deterministic."""

import pickle

import pytest
import torch

from waypoint_vln.agents.policy import policy_agent_factory
from waypoint_vln.train.il import ILTrainer

from .conftest import small_config


@pytest.fixture(scope="module")
def checkpoint(tiny_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("policy_ckpt")
    trainer = ILTrainer(small_config(tiny_data, out), progress=False)
    return trainer.save("snapshot.pt"), trainer


def test_factory_pickles_and_rebuilds_the_same_policy(checkpoint):
    path, trainer = checkpoint
    factory = pickle.loads(pickle.dumps(policy_agent_factory(path, "cn")))
    assert (factory.rgb_size, factory.depth_size) == (32, 32)
    agent = factory()
    for (name, p), q in zip(trainer.policy.state_dict().items(), agent.policy.state_dict().values(), strict=True):
        assert torch.equal(p, q), name
    with pytest.raises(ValueError, match="navigator"):
        policy_agent_factory(path, "xx")
    with pytest.raises(FileNotFoundError):
        policy_agent_factory(path.parent / "missing.pt")


def test_evaluator_runs_the_checkpoint_deterministically(checkpoint, tiny_data, tmp_path):
    from waypoint_vln.data.episodes import load_split
    from waypoint_vln.eval.evaluator import EvalConfig, evaluate

    path, _ = checkpoint
    split = load_split(tiny_data, "val_unseen")
    config = EvalConfig(navigator="cn", rgb_size=32, depth_size=32, compute_sct=False, max_waypoint_steps=10)
    runs = [evaluate(policy_agent_factory(path, "cn"), split, tmp_path / f"run{i}", config, workers=1,
                     max_episodes=2, progress=False) for i in range(2)]
    assert runs[0]["num_episodes"] == 2
    episodes = [(tmp_path / f"run{i}" / "episodes.jsonl").read_text() for i in range(2)]
    assert episodes[0] == episodes[1] and len(episodes[0].splitlines()) == 2


def test_the_factory_knows_the_success_radius_the_checkpoint_was_trained_with(tiny_data, tmp_path):
    trainer = ILTrainer(small_config(tiny_data, tmp_path, "env.success_distance=2.5"), progress=False)
    factory = pickle.loads(pickle.dumps(policy_agent_factory(trainer.save("snapshot.pt"), "cn")))
    assert factory.trained_success_distance == 2.5
