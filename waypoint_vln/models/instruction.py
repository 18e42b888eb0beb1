"""Instruction encoder: GloVe word vectors -> BiLSTM -> per-token states S and a token mask.

Token ids follow VLN-CE: 0 = PAD, padded at the end to a fixed length (200). A sequence's
length is the position of its last non-PAD token + 1. The BiLSTM is two unidirectional LSTMs:
the forward one reads the padded batch left to right (a state never sees the padding after
it); the backward one reads each instruction reversed within its own length, so it starts at
the last real token. Padding thus never influences a real token's state (as with packed
sequences, which are ~2x slower on CPU for these sizes). An all-PAD instruction (e.g. the "no language" ablation) is
encoded as one PAD token so that attention over it stays defined.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor, nn

PAD_INDEX = 0


def instruction_lengths(tokens: Tensor) -> Tensor:
    """Per-row length: index of the last non-PAD token + 1, at least 1. int64 [N]."""
    positions = torch.arange(1, tokens.shape[1] + 1, device=tokens.device)
    return torch.clamp(((tokens != PAD_INDEX) * positions).amax(dim=1), min=1)


class InstructionEncoder(nn.Module):
    """tokens int64 [N, L] -> (states float [N, L', 2 * hidden_size], mask bool [N, L']).

    L' is the longest instruction in the batch (padding beyond it is dropped); mask is True at
    real tokens. Identical rows are encoded once. `embeddings` [V, E] (row 0 = PAD) initialises the embedding table, frozen
    when `freeze` (the paper uses fixed GloVe vectors).
    """

    def __init__(self, embeddings: Tensor | np.ndarray, hidden_size: int, freeze: bool = True):
        super().__init__()
        weights = torch.as_tensor(np.asarray(embeddings), dtype=torch.float32)
        if weights.dim() != 2:
            raise ValueError(f"InstructionEncoder: embeddings must be a [vocab, dim] matrix, got shape {tuple(weights.shape)}")
        self.embedding = nn.Embedding.from_pretrained(weights, freeze=freeze, padding_idx=PAD_INDEX)
        self.lstm_forward = nn.LSTM(weights.shape[1], hidden_size, batch_first=True)
        self.lstm_backward = nn.LSTM(weights.shape[1], hidden_size, batch_first=True)
        self.output_size = 2 * hidden_size

    def forward(self, tokens: Tensor) -> tuple[Tensor, Tensor]:
        if tokens.dim() != 2:
            raise ValueError(f"instruction: expected token ids [N, L], got shape {tuple(tokens.shape)}")
        tokens = tokens.long()
        if bool((tokens < 0).any()) or bool((tokens >= self.embedding.num_embeddings).any()):
            raise ValueError(f"instruction: token ids must lie in [0, {self.embedding.num_embeddings}) (the vocabulary of the embedding matrix)")
        # A rollout or teacher-forced sequence repeats each episode's instruction at every step:
        # encode each distinct row once and scatter the states back (exact: rows are independent).
        unique_tokens, inverse = torch.unique(tokens, dim=0, return_inverse=True)
        if unique_tokens.shape[0] < tokens.shape[0]:
            states, mask = self._encode(unique_tokens)
            return states[inverse], mask[inverse]
        return self._encode(tokens)

    def _encode(self, tokens: Tensor) -> tuple[Tensor, Tensor]:
        lengths = instruction_lengths(tokens)
        longest = int(lengths.max())
        positions = torch.arange(longest, device=tokens.device).unsqueeze(0)
        mask = positions < lengths.unsqueeze(1)
        # Reversal within each length: position i <-> length - 1 - i (padding stays at the end).
        reverse = torch.where(mask, lengths.unsqueeze(1) - 1 - positions, positions)
        embedded = self.embedding(tokens[:, :longest])
        forward, _ = self.lstm_forward(embedded)
        backward, _ = self.lstm_backward(embedded.gather(1, reverse.unsqueeze(-1).expand_as(embedded)))
        backward = backward.gather(1, reverse.unsqueeze(-1).expand_as(backward))
        states = torch.cat([forward, backward], dim=-1) * mask.unsqueeze(-1)
        return states, mask
