"""The progress head of `model.progress_monitor` (models/wpn.py): where the instruction
attention sits along the words, and the head's presence and output."""

import pytest
import torch

from waypoint_vln.models.variants import variant
from waypoint_vln.models.wpn import WaypointPolicy, attention_position


def test_the_attention_position_is_the_centroid_and_spread_over_the_words():
    mask = torch.tensor([[True] * 5 + [False] * 3, [True] * 3 + [False] * 5, [True] + [False] * 7])
    weights = torch.zeros(3, 8)
    weights[0, 4] = 1.0                    # all on the last of 5 words
    weights[1, :3] = 1 / 3                 # uniform over 3 words: positions 0, 0.5, 1
    weights[2, 0] = 1.0                    # a one-word instruction
    where = attention_position(weights, mask)
    assert where[:, 0].tolist() == pytest.approx([1.0, 0.5, 0.0])
    assert where[:, 1].tolist() == pytest.approx([0.0, (1 / 6) ** 0.5, 0.0], abs=1e-3)


def test_the_head_exists_only_when_asked_and_predicts_a_fraction_per_step(embeddings, obs_factory):
    sizes = {"hidden_size": 16, "instruction_hidden_size": 8, "attention_size": 8, "rgb_feature_size": 8,
             "depth_feature_size": 8, "summary_size": 8, "context_size": 8, "rgb_size": 16, "depth_size": 16}
    plain = WaypointPolicy(variant("wpn-dc", **sizes), embeddings)
    monitored = WaypointPolicy(variant("wpn-dc", **sizes, progress_monitor=True), embeddings)
    assert not any(k.startswith("progress_head") for k in plain.state_dict())
    obs = obs_factory((3, 2), size=16, seed=1)
    with pytest.raises(ValueError, match="no progress head"):
        plain.forward_sequence(obs, plain.initial_state(2), torch.ones(3, 2), progress=True)
    out, progress = monitored.forward_sequence(obs, monitored.initial_state(2), torch.ones(3, 2), progress=True)
    assert progress.shape == (3, 2) and bool(((progress > 0) & (progress < 1)).all())
    same = monitored.forward_sequence(obs, monitored.initial_state(2), torch.ones(3, 2))
    assert torch.equal(same.distribution.pano_logits, out.distribution.pano_logits)   # the head changes no action
    with pytest.raises(ValueError, match="progress_monitor"):
        variant("cma", progress_monitor=True).validate()
