"""The sequence-to-sequence baseline of VLN-CE (Krantz et al., ECCV 2020, "Beyond the
Nav-Graph"), in the low-level action space: `model.architecture: seq2seq`.

VLN-CE's `Seq2SeqNet` (`vlnce_baselines/models/seq2seq_policy.py`): one GRU over the instruction's
final encoding and the forward frame's non-spatial visual features, a linear head over the 4
low-level actions (and the critic head). Per step and env:

    s       = [forward LSTM state at the last token, backward LSTM state at the first]   [Ds]
    v_in    = relu(W mean-pooled V),  d_in = relu(W flatten(D))   (as the CMA, `models/cma.py`)
    h       = GRU([s, d_in, v_in], h)                                                    [H]
    logits  = W_o h + b_o                                          [4];  value = w_v . h + b_v

Differences from VLN-CE: its instruction encoder is a unidirectional LSTM's final state (here the
final states of the shared BiLSTM's two directions), its encoders are the ResNet-50 pair (here
the project's, as for the CMA); its `use_prev_action` option (off in its Seq2Seq configs) and
progress monitor are not built. Recurrent state [N, H]; observations, actions, calls and
checkpoints as for `CMAPolicy` (`cma.LowLevelPolicy`).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor, nn

from waypoint_vln.models.cma import LowLevelPolicy, StepInputs
from waypoint_vln.models.recurrent import masked_gru
from waypoint_vln.models.wpn import ModelConfig


def instruction_final_state(states: Tensor, mask: Tensor) -> Tensor:
    """The BiLSTM's final encoding of each instruction: token states [.., L, 2 D] (forward half
    first, as `InstructionEncoder` returns them) and mask [.., L] -> [.., 2 D], the forward state
    at the last real token beside the backward state at the first token (each direction's state
    after reading the whole instruction)."""
    half = states.shape[-1] // 2
    last = (mask.sum(-1, keepdim=True) - 1).clamp(min=0)  # [.., 1]
    forward = states[..., :half].gather(-2, last.unsqueeze(-1).expand(*last.shape, half)).squeeze(-2)
    return torch.cat([forward, states[..., 0, half:]], dim=-1)


class Seq2SeqPolicy(LowLevelPolicy):
    """VLN-CE's Seq2Seq agent (see the module docstring)."""

    architecture = "seq2seq"

    def __init__(self, config: ModelConfig, embeddings: Tensor | np.ndarray, load_pretrained: bool = True):
        super().__init__(config, embeddings, load_pretrained)
        inputs = self.instruction_encoder.output_size + config.rgb_feature_size + config.depth_feature_size
        self.state_gru = nn.GRUCell(inputs, config.hidden_size)

    @property
    def state_size(self) -> int:
        """[h]: H."""
        return self.config.hidden_size

    def _recurrent(self, inputs: StepInputs, rnn_states: Tensor, masks: Tensor) -> tuple[Tensor, Tensor]:
        instruction = instruction_final_state(inputs.instruction, inputs.instruction_mask)
        x = torch.cat([instruction, inputs.depth, inputs.rgb], dim=-1)  # [T, N, Ds + rd + rv]
        return masked_gru(self.state_gru, x, rnn_states, masks)
