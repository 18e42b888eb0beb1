"""The cross-modal attention (CMA) baseline of VLN-CE (Krantz et al., ECCV 2020, "Beyond the
Nav-Graph"), in the low-level action space: `model.architecture: cma`.

It sees one forward-facing RGB-D frame per step (frame 0 of the env's panorama, heading + 0 deg)
and emits one of the 4 low-level actions (logit i = the env's action id i: 0 STOP, 1 MOVE_FORWARD
0.25 m, 2 TURN_LEFT 15 deg, 3 TURN_RIGHT 15 deg; `env/actions.py`). Per step and env:

    V, D    = RGB / depth encoder maps of the forward frame      [Cv, i, j], [Cd, k, l]
    a       = W_a a_{t-1} + b_a                                   [32]  (previous action)
    v_in    = relu(W mean-pooled V)                               [rgb_feature_size]
    d_in    = relu(W flatten(D))                                  [depth_feature_size]
    h1      = GRU_1([v_in, d_in, a], h1)                          [H]
    S       = BiLSTM(GloVe(instruction))                          [L, Ds] (+ token mask)
    S_hat   = Attn(S, h1)                                         [Ds]  (padding masked with -inf)
    V_hat   = Attn(V positions, S_hat)                            [rgb_feature_size]
    D_hat   = Attn(D positions, S_hat)                            [depth_feature_size]
    x       = relu(W [h1, S_hat, V_hat, D_hat, a])                [H]
    h2      = GRU_2(x, h2)                                        [H]
    logits  = W_o h2 + b_o                                        [4];  value = w_v . h2 + b_v

This is VLN-CE's `CMANet` (`vlnce_baselines/models/cma_policy.py`): the same two GRUs, the same
inputs to each, attention of the first GRU's state over the instruction and of the attended
instruction over the visual grids (keys and values are 1x1 projections of the maps, attention size
`attention_size`, VLN-CE's hidden // 2), its `second_state_compress` and a linear action head
(its `CategoricalNet`), with its critic head. a_{t-1} is the env's `prev_action` observation: the
previous action as its equivalent waypoint [r m, sin, cos, offset rad] (zeros at the start);
its four values (start, FORWARD, LEFT, RIGHT) are affinely independent, so the affine map W_a is
exactly as expressive as VLN-CE's 4-row embedding table of 32-d vectors. Not built: VLN-CE's
progress monitor (an auxiliary loss of its "+PM" row).

Sizes come from `ModelConfig` (hidden_size H, instruction_hidden_size, attention_size,
rgb_feature_size, depth_feature_size; encoders as for the waypoint policies). Recurrent state: one
flat tensor [N, 2 H] = [h1, h2]; `masks` (0 at an episode's first step) zero it before use.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn import functional as F

from waypoint_vln.models.attention import Attention
from waypoint_vln.models.instruction import InstructionEncoder
from waypoint_vln.models.recurrent import masked_gru
from waypoint_vln.models.wpn import (
    PREV_ACTION_SIZE,
    ModelConfig,
    PolicyBase,
)

NUM_LOWLEVEL_ACTIONS = 4
"""Logits of the action head, indexed by the env's low-level action ids (0 STOP, 1 MOVE_FORWARD,
2 TURN_LEFT, 3 TURN_RIGHT)."""
PREV_ACTION_EMBEDDING_SIZE = 32
"""Size of the previous-action embedding a (VLN-CE's `prev_action_embedding`, 32)."""
FORWARD_FRAME = 0
"""The panorama frame the agent sees: frame 0 faces the agent's heading."""
OBS_KEYS = ("instruction", "prev_action")
"""Observations read besides the frames (or their `FEATURE_KEYS` maps)."""


class LowLevelDistribution:
    """Categorical distribution over the 4 low-level actions, batch [B] (`logits` [B, 4])."""

    def __init__(self, logits: Tensor):
        self.logits = logits
        self.log_probs = torch.log_softmax(logits, dim=-1)

    def mode(self) -> Tensor:
        """Most probable action id per row, int64 [B] (deterministic: the evaluation's action)."""
        return self.logits.argmax(dim=-1)

    def sample(self, generator: torch.Generator | None = None) -> Tensor:
        """Action ids int64 [B] drawn with `generator`."""
        return torch.multinomial(self.log_probs.exp(), 1, generator=generator).squeeze(-1)

    def log_prob(self, actions: Tensor) -> Tensor:
        """log p(action) [B] of action ids [B]."""
        return self.log_probs.gather(-1, actions.long().unsqueeze(-1)).squeeze(-1)


class LowLevelOutput(NamedTuple):
    distribution: LowLevelDistribution
    value: Tensor
    rnn_states: Tensor


class StepInputs(NamedTuple):
    """What `LowLevelPolicy.forward_sequence` computes for all T steps before the recurrent part
    (leading dims [T, N]): the encoder maps `rgb_maps` [.., Cv, i, j] / `depth_maps`, VLN-CE's
    visual inputs `rgb` [.., rgb_feature_size] / `depth` [.., depth_feature_size], the token states
    `instruction` [.., L, Ds] and `instruction_mask` [.., L], `prev_action` [.., 4]."""

    rgb_maps: Tensor
    depth_maps: Tensor
    rgb: Tensor
    depth: Tensor
    instruction: Tensor
    instruction_mask: Tensor
    prev_action: Tensor


class LowLevelPolicy(PolicyBase):
    """What VLN-CE's low-level baselines share (`CMAPolicy` here, `Seq2SeqPolicy` in
    `models/seq2seq.py`): the encoders of `build_encoders` run on the forward frame, the GloVe
    BiLSTM, VLN-CE's non-spatial visual inputs `rgb_linear` (relu(W mean-pooled V)) and
    `depth_linear` (relu(W flatten(D))), the action and critic heads on the last GRU state, and the
    calls of `WaypointPolicy` (`forward`, `forward_sequence`, `act`, `encode`, `initial_state`,
    the checkpoint record) with int64 action ids [N] as actions. A subclass sets `architecture`
    and `state_size` and implements `_recurrent(inputs, rnn_states, masks)`. `embeddings` [V, 50]:
    the GloVe matrix (row 0 = PAD); `load_pretrained` as for `WaypointPolicy`."""

    obs_keys = OBS_KEYS
    env_name = "LowLevelNavEnv"
    output_type = LowLevelOutput

    def __init__(self, config: ModelConfig, embeddings: Tensor | np.ndarray, load_pretrained: bool = True):
        super().__init__()
        self._set_up(config, load_pretrained)
        self.instruction_encoder = InstructionEncoder(embeddings, config.instruction_hidden_size, config.freeze_embeddings)
        with torch.no_grad():  # the depth map's flattened size (VLN-CE's depth_linear reads it all)
            depth_map = self.depth_encoder(torch.zeros(1, config.depth_size, config.depth_size, 1))
        self.rgb_linear = nn.Linear(self.rgb_encoder.out_channels, config.rgb_feature_size)
        self.depth_linear = nn.Linear(depth_map.numel(), config.depth_feature_size)
        self.action_head = nn.Linear(config.hidden_size, NUM_LOWLEVEL_ACTIONS)
        self.value_head = nn.Linear(config.hidden_size, 1)

    # ---- recurrent state -------------------------------------------------------------------
    state_size: int

    def initial_state(self, num_envs: int, device: torch.device | str = "cpu") -> Tensor:
        """Zero recurrent state [num_envs, state_size]."""
        return torch.zeros(num_envs, self.state_size, device=device)

    # ---- observations ------------------------------------------------------------------------
    def encode(self, obs: dict[str, Tensor]) -> dict[str, Tensor]:
        """Feature maps of the forward frame of `rgb` / `depth` [..., 12, H, W, c] (the env's
        panorama; frame `FORWARD_FRAME` is used) -> `rgb_features` [..., Cv, i, j] and
        `depth_features` [..., Cd, k, l]; with frozen encoders these can be stored and passed to
        `forward` in place of the frames."""
        for key in ("rgb", "depth"):
            if key not in obs:
                raise KeyError(f"observation {key!r} missing (needed unless {key}_features is given)")
        self._check_frames(obs, "rgb", self.config.rgb_size, 3)
        self._check_frames(obs, "depth", self.config.depth_size, 1)
        out = {}
        for key, encoder in (("rgb", self.rgb_encoder), ("depth", self.depth_encoder)):
            frame = obs[key][..., FORWARD_FRAME, :, :, :]
            maps = encoder(frame.reshape(-1, *frame.shape[-3:]))
            out[f"{key}_features"] = maps.view(*frame.shape[:-3], *maps.shape[1:])
        return out

    # ---- forward -----------------------------------------------------------------------------
    def forward_sequence(self, obs: dict[str, Tensor], rnn_states: Tensor, masks: Tensor) -> LowLevelOutput:
        """T steps for N envs: obs tensors [T, N, ...], rnn_states [N, state_size] before step 0,
        masks [T, N]. Identical to T calls of `forward`. Returns (LowLevelDistribution with batch
        [T * N] in time-major order, value [T, N], rnn_states after the last step)."""
        if masks.dim() != 2:
            raise ValueError(f"masks: expected [T, N], got {tuple(masks.shape)}")
        if rnn_states.dim() != 2 or rnn_states.shape[1] != self.state_size:
            raise ValueError(f"rnn_states: expected [N, {self.state_size}], got {tuple(rnn_states.shape)} (use initial_state(N))")
        t_len, n = masks.shape
        feats = self._features(obs)
        rgb_maps, depth_maps = feats["rgb_features"], feats["depth_features"]  # [T, N, C, h, w]
        tokens = obs["instruction"].reshape(t_len * n, -1)
        instr, instr_mask = self.instruction_encoder(tokens)
        inputs = StepInputs(
            rgb_maps=rgb_maps, depth_maps=depth_maps,
            rgb=F.relu(self.rgb_linear(rgb_maps.mean(dim=(-2, -1)))),
            depth=F.relu(self.depth_linear(depth_maps.flatten(-3))),
            instruction=instr.view(t_len, n, *instr.shape[1:]), instruction_mask=instr_mask.view(t_len, n, -1),
            prev_action=obs["prev_action"].to(rgb_maps.dtype))
        hidden, states = self._recurrent(inputs, rnn_states, masks.to(rgb_maps.dtype))  # [T*N, H]
        dist = LowLevelDistribution(self.action_head(hidden))
        value = self.value_head(hidden).view(t_len, n)
        return LowLevelOutput(dist, value, states)

    def _recurrent(self, inputs: StepInputs, rnn_states: Tensor, masks: Tensor) -> tuple[Tensor, Tensor]:
        """The architecture's recurrent part over T steps: (last GRU's state per step [T * N, H]
        time-major, rnn_states after the last step)."""
        raise NotImplementedError

    @torch.no_grad()
    def act(self, obs: dict[str, Tensor], rnn_states: Tensor, masks: Tensor, deterministic: bool = False,
            generator: torch.Generator | None = None) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Choose actions for N envs: (action ids int64 [N], log_prob [N], value [N], new
        rnn_states). `deterministic` takes the most probable action (evaluation)."""
        dist, value, states = self(obs, rnn_states, masks)
        action = dist.mode() if deterministic else dist.sample(generator)
        return action, dist.log_prob(action), value, states


class CMAPolicy(LowLevelPolicy):
    """VLN-CE's CMA agent (see the module docstring)."""

    architecture = "cma"

    def __init__(self, config: ModelConfig, embeddings: Tensor | np.ndarray, load_pretrained: bool = True):
        super().__init__(config, embeddings, load_pretrained)
        cv, cd = self.rgb_encoder.out_channels, self.depth_encoder.out_channels
        ds, h, a = self.instruction_encoder.output_size, config.hidden_size, config.attention_size
        rv, rd = config.rgb_feature_size, config.depth_feature_size
        self.prev_action_embedding = nn.Linear(PREV_ACTION_SIZE, PREV_ACTION_EMBEDDING_SIZE)
        self.state_gru = nn.GRUCell(rv + rd + PREV_ACTION_EMBEDDING_SIZE, h)
        self.instruction_attention = Attention(h, ds, a)
        self.rgb_attention = Attention(ds, cv, a, rv)
        self.depth_attention = Attention(ds, cd, a, rd)
        self.compress = nn.Linear(h + ds + rv + rd + PREV_ACTION_EMBEDDING_SIZE, h)
        self.action_gru = nn.GRUCell(h, h)

    @property
    def state_size(self) -> int:
        """[h1, h2]: 2 H."""
        return 2 * self.config.hidden_size

    def _recurrent(self, inputs: StepInputs, rnn_states: Tensor, masks: Tensor) -> tuple[Tensor, Tensor]:
        prev = self.prev_action_embedding(inputs.prev_action)  # [T, N, 32]
        state_inputs = torch.cat([inputs.rgb, inputs.depth, prev], dim=-1)
        rgb_positions = inputs.rgb_maps.flatten(-2).transpose(-1, -2)  # [T, N, ij, Cv]
        depth_positions = inputs.depth_maps.flatten(-2).transpose(-1, -2)
        instr, instr_mask = inputs.instruction, inputs.instruction_mask

        h1, h2 = rnn_states.split(self.config.hidden_size, dim=1)
        # The state GRU over all T steps, the attentions for all T * N rows, then the action GRU
        # (`models.recurrent.masked_gru`).
        h1_all, h1 = masked_gru(self.state_gru, state_inputs, h1, masks)  # [T*N, H]
        s_hat, _ = self.instruction_attention(h1_all, instr.flatten(0, 1), instr_mask.flatten(0, 1))
        v_hat, _ = self.rgb_attention(s_hat, rgb_positions.flatten(0, 1))
        d_hat, _ = self.depth_attention(s_hat, depth_positions.flatten(0, 1))
        x = F.relu(self.compress(torch.cat([h1_all, s_hat, v_hat, d_hat, prev.flatten(0, 1)], dim=-1)))
        hidden, h2 = masked_gru(self.action_gru, x.view(*masks.shape, -1), h2, masks)
        return hidden, torch.cat([h1, h2], dim=1)
