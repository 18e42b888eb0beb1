"""PPO loss pieces by hand on a tiny batch."""

import math

import torch

from waypoint_vln.train.config import PPOConfig
from waypoint_vln.train.ppo import PolicyEvaluation, ppo_loss
from waypoint_vln.train.rollout import MiniBatch


def _batch():
    return MiniBatch(
        observations={},
        rnn_states=torch.zeros(1, 1),
        masks=torch.ones(2),
        actions={},
        old_log_probs=torch.tensor([0.0, 0.0]),
        old_values=torch.tensor([1.0, 0.0]),
        returns=torch.tensor([2.0, -1.0]),
        advantages=torch.tensor([1.0, -1.0]),
    )


def test_ppo_loss_pieces_by_hand():
    cfg = PPOConfig()
    ev = PolicyEvaluation(
        log_probs=torch.tensor([math.log(1.5), math.log(0.5)]),  # ratios 1.5 and 0.5
        values=torch.tensor([1.5, -0.1]),
        entropies={"pano": torch.tensor([1.0, 2.0]), "offset": torch.tensor([0.5, 0.5]), "distance": torch.tensor([0.2, 0.4])},
        offset_regulariser=torch.tensor([0.1, 0.3]),
    )
    loss, stats = ppo_loss(ev, _batch(), cfg)
    # surrogate: sample 0 clipped to 1.2 * 1 ; sample 1 min(0.5*-1, 0.8*-1) = -0.8
    action = -(1.2 + -0.8) / 2
    # value: sample 0 unclipped (1.5-2)^2=.25, clipped 1.2 -> (1.2-2)^2=.64 -> max .64;
    #        sample 1 (-0.1+1)^2=.81, clipped -0.1 within clip -> .81
    value = 0.5 * (0.64 + 0.81) / 2
    entropy = 1.5 * 1.5 + 1.0 * 0.5 + 1.0 * 0.3
    offset = 0.2
    expected = action + 0.5 * value - 0.1 * entropy + 0.1146 * offset
    assert math.isclose(stats["loss/action"], action, rel_tol=1e-6)
    assert math.isclose(stats["loss/value"], value, rel_tol=1e-6)
    assert math.isclose(stats["loss/entropy_term"], entropy, rel_tol=1e-6)
    assert math.isclose(loss.item(), expected, rel_tol=1e-6)
    assert math.isclose(stats["ppo/clip_fraction"], 1.0)


def test_unclipped_value_loss_and_gradient_flows_to_offset_regulariser():
    cfg = PPOConfig(clip_value_loss=False, entropy_coef=0.0)
    mean_offset = torch.tensor([0.2, -0.4], requires_grad=True)
    ev = PolicyEvaluation(
        log_probs=torch.zeros(2),
        values=torch.tensor([1.5, -0.1]),
        entropies={"pano": torch.zeros(2)},
        offset_regulariser=mean_offset.abs(),
    )
    loss, stats = ppo_loss(ev, _batch(), cfg)
    assert math.isclose(stats["loss/value"], 0.5 * (0.25 + 0.81) / 2, rel_tol=1e-6)
    loss.backward()
    torch.testing.assert_close(mean_offset.grad, torch.tensor([0.1146 / 2, -0.1146 / 2]))
