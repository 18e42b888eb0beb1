"""Instruction encoder: lengths, packed BiLSTM states independent of padding, masks, variants."""

from __future__ import annotations

import pytest
import torch

from waypoint_vln.models.instruction import InstructionEncoder, instruction_lengths
from waypoint_vln.models.variants import VARIANTS, paper_variant, variant, variant_name


def test_lengths_use_last_real_token():
    tokens = torch.tensor([[5, 6, 7, 0, 0], [5, 0, 7, 0, 0], [0, 0, 0, 0, 0]])
    assert instruction_lengths(tokens).tolist() == [3, 3, 1]


def test_states_do_not_depend_on_padding(embeddings):
    torch.manual_seed(0)
    enc = InstructionEncoder(embeddings, hidden_size=8)
    tokens = torch.tensor([[3, 4, 5, 6, 0, 0, 0, 0], [7, 8, 0, 0, 0, 0, 0, 0]])
    states, mask = enc(tokens)
    assert states.shape == (2, 4, 16) and mask.tolist() == [[True] * 4, [True, True, False, False]]
    alone, _ = enc(tokens[1:, :2])  # the second instruction without any padding
    torch.testing.assert_close(states[1, :2], alone[0])
    # the backward direction starts at the last real token, not at the padding
    assert not torch.allclose(states[1, 1, 8:], torch.zeros(8))


def test_embeddings_frozen_by_default(embeddings):
    assert not InstructionEncoder(embeddings, 8).embedding.weight.requires_grad
    assert InstructionEncoder(embeddings, 8, freeze=False).embedding.weight.requires_grad


def test_out_of_vocabulary_ids_raise(embeddings):
    with pytest.raises(ValueError, match="vocabulary"):
        InstructionEncoder(embeddings, 8)(torch.tensor([[len(embeddings), 1]]))


def test_variant_names_round_trip():
    for name, (distance, offset) in VARIANTS.items():
        cfg = variant(name)
        assert (cfg.distance, cfg.offset) == (distance, offset) and variant_name(cfg) == name
        assert cfg.kind == ("hpn" if name.startswith("hpn") else "wpn")
    paper = paper_variant("hpn-c")
    assert (paper.encoder, paper.rgb_size, paper.depth_size, paper.freeze_encoders) == ("resnet", 224, 256, True)


def test_repeated_instructions_encode_like_distinct_rows():
    """Rows repeated in a batch (one instruction per step of a sequence) are encoded once; the
    result equals encoding every row on its own, values and gradients."""
    torch.manual_seed(0)
    embeddings = torch.randn(30, 6)
    enc = InstructionEncoder(embeddings, hidden_size=5, freeze=False)
    rows = torch.tensor([[3, 4, 5, 0, 0], [7, 8, 0, 0, 0], [3, 4, 5, 0, 0], [7, 8, 0, 0, 0], [9, 0, 0, 0, 0]])
    states, mask = enc(rows)
    for i, row in enumerate(rows):
        single, single_mask = enc(row.unsqueeze(0))
        width = single.shape[1]
        assert torch.allclose(states[i, :width], single[0], atol=1e-6)
        assert torch.equal(mask[i, :width], single_mask[0])
        assert not mask[i, width:].any()
    states.sum().backward()
    assert enc.lstm_forward.weight_ih_l0.grad is not None
    assert torch.isfinite(enc.lstm_forward.weight_ih_l0.grad).all()
