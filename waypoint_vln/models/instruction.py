"""Instruction encoder: GloVe word vectors -> BiLSTM -> per-token states S and a token mask.

Token ids follow VLN-CE: 0 = PAD, padded at the end to a fixed length (200). A sequence's
length is the position of its last non-PAD token + 1; the LSTM runs on packed sequences, so
padding never influences a state. An all-PAD instruction (e.g. the "no language" ablation) is
encoded as one PAD token so that attention over it stays defined.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence

PAD_INDEX = 0


def instruction_lengths(tokens: Tensor) -> Tensor:
    """Per-row length: index of the last non-PAD token + 1, at least 1. int64 [N]."""
    positions = torch.arange(1, tokens.shape[1] + 1, device=tokens.device)
    return torch.clamp(((tokens != PAD_INDEX) * positions).amax(dim=1), min=1)


class InstructionEncoder(nn.Module):
    """tokens int64 [N, L] -> (states float [N, L', 2 * hidden_size], mask bool [N, L']).

    L' is the longest instruction in the batch (padding beyond it is dropped); mask is True at
    real tokens. `embeddings` [V, E] (row 0 = PAD) initialises the embedding table, frozen
    when `freeze` (the paper uses fixed GloVe vectors).
    """

    def __init__(self, embeddings: Tensor | np.ndarray, hidden_size: int, freeze: bool = True):
        super().__init__()
        weights = torch.as_tensor(np.asarray(embeddings), dtype=torch.float32)
        if weights.dim() != 2:
            raise ValueError(f"InstructionEncoder: embeddings must be a [vocab, dim] matrix, got shape {tuple(weights.shape)}")
        self.embedding = nn.Embedding.from_pretrained(weights, freeze=freeze, padding_idx=PAD_INDEX)
        self.lstm = nn.LSTM(weights.shape[1], hidden_size, batch_first=True, bidirectional=True)
        self.output_size = 2 * hidden_size

    def forward(self, tokens: Tensor) -> tuple[Tensor, Tensor]:
        if tokens.dim() != 2:
            raise ValueError(f"instruction: expected token ids [N, L], got shape {tuple(tokens.shape)}")
        tokens = tokens.long()
        if bool((tokens < 0).any()) or bool((tokens >= self.embedding.num_embeddings).any()):
            raise ValueError(f"instruction: token ids must lie in [0, {self.embedding.num_embeddings}) (the vocabulary of the embedding matrix)")
        lengths = instruction_lengths(tokens)
        longest = int(lengths.max())
        tokens = tokens[:, :longest]
        packed = pack_padded_sequence(self.embedding(tokens), lengths.cpu(), batch_first=True, enforce_sorted=False)
        states, _ = pad_packed_sequence(self.lstm(packed)[0], batch_first=True, total_length=longest)
        mask = torch.arange(longest, device=tokens.device).unsqueeze(0) < lengths.unsqueeze(1)
        return states, mask
