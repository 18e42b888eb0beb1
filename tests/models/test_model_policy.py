"""WaypointPolicy: action spaces of the variants, padding masks, recurrent consistency, freezing."""

from __future__ import annotations

import math

import pytest
import torch

from waypoint_vln.models.attention import scaled_dot_attention
from waypoint_vln.models.variants import VARIANTS, variant
from waypoint_vln.models.wpn import (
    ModelConfig,
    ModelConfigError,
    WaypointPolicy,
    batch_observations,
)

SMALL = dict(rgb_size=16, depth_size=16, compact_channels=[4, 8], compact_patch=2, hidden_size=32, instruction_hidden_size=16,
             attention_size=16, rgb_feature_size=16, depth_feature_size=8, summary_size=16, context_size=16)
OFFSET_BINS = [math.radians(d) for d in range(-15, 16, 5)]
DISTANCE_BINS = [0.25, 0.75, 1.25, 1.75, 2.25, 2.75]


def _policy(name, embeddings, seed=0, **overrides):
    torch.manual_seed(seed)
    return WaypointPolicy(variant(name, **{**SMALL, **overrides}), embeddings)


def _near_any(x, values):
    return torch.stack([(x - v).abs() < 1e-5 for v in values]).any(0)


@pytest.mark.parametrize("name", list(VARIANTS))
def test_actions_lie_in_the_variants_action_space(name, embeddings, obs_factory):
    policy = _policy(name, embeddings)
    obs = obs_factory((64,), size=16, seed=1)
    dist, value, states = policy(obs, policy.initial_state(64), torch.ones(64))
    assert value.shape == (64,) and states.shape == (64, policy.state_size)
    distance_kind, offset_kind = VARIANTS[name]
    for action in (dist.sample(torch.Generator().manual_seed(2)), dist.mode()):
        go = ~action.stop
        off, r = action.offset[go], action.distance[go]
        assert ((action.frame[go] >= 0) & (action.frame[go] < 12)).all() and (action.frame[action.stop] == -1).all()
        if offset_kind == "continuous":
            assert (off.abs() <= math.radians(15) + 1e-6).all()
        elif offset_kind == "discrete":
            assert _near_any(off, OFFSET_BINS).all()
        else:
            assert (off == 0).all()
        if distance_kind == "continuous":
            assert ((r >= 0.25 - 1e-6) & (r <= 4.0 + 1e-6)).all()
        elif distance_kind == "discrete":
            assert _near_any(r, DISTANCE_BINS).all()
        else:
            assert (r == 0.25).all()
        if name == "hpn--":  # only 0.25 m steps at the 12 frame headings
            frame_headings = [((f * math.pi / 6 + math.pi) % (2 * math.pi)) - math.pi for f in range(12)] + [math.pi]
            assert _near_any(action.theta[go], frame_headings).all()
        assert torch.isfinite(dist.log_prob(action)).all()


def test_padding_is_masked_everywhere(embeddings, obs_factory):
    policy = _policy("wpn-cc", embeddings)
    obs = obs_factory((4,), size=16, seed=3)
    obs["instruction"][:, 12:] = 0
    state, masks = policy.initial_state(4), torch.ones(4)
    with torch.no_grad():
        ref = policy(obs, state, masks)
        # 1. the PAD embedding vector is never read
        policy.instruction_encoder.embedding.weight[0] = 5.0
        changed_pad = policy(obs, state, masks)
        # 2. how much padding follows the instruction does not matter
        short = {**obs, "instruction": obs["instruction"][:, :20]}
        changed_len = policy(short, state, masks)
    for out in (changed_pad, changed_len):
        torch.testing.assert_close(out.distribution.pano_logits, ref.distribution.pano_logits)
        torch.testing.assert_close(out.value, ref.value)


def test_masked_attention_gives_zero_weight_and_ignores_values():
    g = torch.Generator().manual_seed(0)
    q, k, v = torch.randn(3, 8, generator=g), torch.randn(3, 5, 8, generator=g), torch.randn(3, 5, 4, generator=g)
    mask = torch.tensor([[1, 1, 0, 0, 0], [1, 1, 1, 1, 1], [1, 0, 0, 0, 0]], dtype=torch.bool)
    out, w = scaled_dot_attention(q, k, v, mask)
    assert (w[~mask] == 0).all()
    torch.testing.assert_close(w.sum(-1), torch.ones(3))
    k2, v2 = k.clone(), v.clone()
    k2[~mask], v2[~mask] = 100.0, -100.0
    torch.testing.assert_close(scaled_dot_attention(q, k2, v2, mask)[0], out)


def test_all_padding_instruction_is_defined(embeddings, obs_factory):
    policy = _policy("wpn-dc", embeddings)
    obs = obs_factory((2,), size=16)
    obs["instruction"][:] = 0
    dist, value, _ = policy(obs, policy.initial_state(2), torch.ones(2))
    assert torch.isfinite(dist.pano_logits).all() and torch.isfinite(value).all()


@pytest.mark.parametrize("name", ["wpn-cc", "wpn-dd", "hpn--"])
def test_rollout_equals_batched_update_with_random_done_masks(name, embeddings, obs_factory):
    policy = _policy(name, embeddings)
    t_len, n = 7, 3
    obs = obs_factory((t_len, n), size=16, seed=4)
    g = torch.Generator().manual_seed(5)
    masks = (torch.rand(t_len, n, generator=g) > 0.3).float()
    masks[0, 0] = 0.0
    obs["prev_frame"] = torch.where(masks > 0, obs["prev_frame"], torch.full_like(obs["prev_frame"], -1))
    start = torch.randn(n, policy.state_size, generator=g)

    with torch.no_grad():
        state, logits, values = start, [], []
        for t in range(t_len):
            step = {k: v[t] for k, v in obs.items()}
            out = policy(step, state, masks[t])
            state = out.rnn_states
            logits.append(out.distribution.pano_logits)
            values.append(out.value)
        seq = policy.forward_sequence(obs, start, masks)
    torch.testing.assert_close(seq.distribution.pano_logits, torch.cat(logits), atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(seq.value, torch.stack(values), atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(seq.rnn_states, state, atol=1e-5, rtol=1e-5)
    # a reset really resets: the state before a mask-0 step does not matter
    with torch.no_grad():
        a = policy({k: v[0] for k, v in obs.items()}, start, torch.zeros(n))
        b = policy({k: v[0] for k, v in obs.items()}, torch.randn(n, policy.state_size, generator=g), torch.zeros(n))
    torch.testing.assert_close(a.distribution.pano_logits, b.distribution.pano_logits)


def test_context_uses_previous_chosen_frame(embeddings, obs_factory):
    policy = _policy("wpn-cc", embeddings)
    obs = obs_factory((2, 1), size=16, seed=6)
    obs["prev_frame"][1] = 3
    masks = torch.ones(2, 1)
    with torch.no_grad():
        base = policy.forward_sequence(obs, policy.initial_state(1), masks).value[1]
        obs["prev_frame"][1] = 7
        other = policy.forward_sequence(obs, policy.initial_state(1), masks).value[1]
    assert not torch.allclose(base, other)


def test_cached_features_equal_images(embeddings, obs_factory):
    policy = _policy("wpn-dc", embeddings)
    obs = obs_factory((3,), size=16, seed=7)
    with torch.no_grad():
        ref = policy(obs, policy.initial_state(3), torch.ones(3))
        feats = policy.encode(obs)
        cached = {k: v for k, v in obs.items() if k not in ("rgb", "depth")} | feats
        out = policy(cached, policy.initial_state(3), torch.ones(3))
    torch.testing.assert_close(out.distribution.pano_logits, ref.distribution.pano_logits)


def test_gradients_reach_every_trainable_parameter(embeddings, obs_factory):
    policy = _policy("wpn-cc", embeddings)
    obs = obs_factory((2, 2), size=16, seed=8)
    dist, value, _ = policy.forward_sequence(obs, policy.initial_state(2), torch.ones(2, 2))
    action = dist.sample(torch.Generator().manual_seed(0))
    ent = dist.entropy(action)
    loss = -dist.log_prob(action).sum() + value.sum() - sum(e.sum() for e in ent.values()) + dist.offset_magnitude(action).sum()
    loss.backward()
    missing = [n for n, p in policy.named_parameters() if p.requires_grad and (p.grad is None or not p.grad.abs().sum() > 0)]
    assert missing == []
    assert not policy.instruction_encoder.embedding.weight.requires_grad


def test_frozen_encoders_get_no_gradients_and_stay_in_eval(embeddings):
    policy = _policy("wpn-cc", embeddings, freeze_encoders=True)
    policy.train()
    assert not policy.rgb_encoder.training and not policy.depth_encoder.training and policy.visual_gru.training
    assert not any(p.requires_grad for p in policy.rgb_encoder.parameters())


def test_act_mode_is_deterministic(embeddings, obs_factory):
    policy = _policy("wpn-cc", embeddings)
    obs = obs_factory((4,), size=16, seed=9)
    a1, lp1, _, _ = policy.act(obs, policy.initial_state(4), torch.ones(4), deterministic=True)
    a2, lp2, _, _ = policy.act(obs, policy.initial_state(4), torch.ones(4), deterministic=True)
    assert torch.equal(a1.frame, a2.frame) and torch.equal(a1.offset, a2.offset) and torch.equal(lp1, lp2)


def test_wrong_resolution_and_missing_keys_raise_clear_errors(embeddings, obs_factory):
    policy = _policy("wpn-cc", embeddings)
    obs = obs_factory((1,), size=24)
    with pytest.raises(ValueError, match="rgb_size is 16"):
        policy(obs, policy.initial_state(1), torch.ones(1))
    obs = obs_factory((1,), size=16)
    del obs["prev_action"]
    with pytest.raises(KeyError, match="prev_action"):
        policy(obs, policy.initial_state(1), torch.ones(1))
    with pytest.raises(ValueError, match="rnn_states"):
        policy(obs_factory((1,), size=16), torch.zeros(1, 3), torch.ones(1))


def test_invalid_configs_raise():
    with pytest.raises(ModelConfigError, match="model.offset"):
        ModelConfig(offset="gaussian").validate()
    with pytest.raises(ModelConfigError, match="fixes offset"):
        variant("wpn-cc", offset="discrete")
    with pytest.raises(ModelConfigError, match="unknown model variant"):
        variant("wpn-xx")
    # compact encoders take weight files too (`waypoint-vln pretrain` writes them)
    assert variant("wpn-cc", rgb_weights="/tmp/x.pth").rgb_weights == "/tmp/x.pth"


def test_batch_observations_stacks_numpy_env_observations(embeddings, obs_factory):
    policy = _policy("hpn-c", embeddings)
    batched = obs_factory((3,), size=16, seed=10)
    per_env = [{k: v[i].numpy() for k, v in batched.items()} for i in range(3)]
    stacked = batch_observations(per_env)
    for key, value in batched.items():
        assert torch.equal(stacked[key], value), key
    out = policy(stacked, policy.initial_state(3), torch.ones(3))
    assert out.value.shape == (3,)
