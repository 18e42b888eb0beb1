"""Tokenizer, vocabulary and GloVe matrix against VLN-CE's own files."""

from __future__ import annotations

import numpy as np
import pytest

from waypoint_vln.data.vocab import (
    PAD_INDEX,
    UNK_INDEX,
    Vocab,
    VocabError,
    glove_matrix,
    r2r_vocab,
    tokenize,
)
from waypoint_vln.fileio import read_json


def test_tokenize_follows_habitat_rules():
    assert tokenize("Walk past the Man's chair, then stop?") == ["walk", "past", "the", "man", "'", "s", "chair", "then", "stop"]
    assert tokenize("Go up-stairs... wait.") == ["go", "up-stairs", "...", "wait", "."]
    assert tokenize("  ") == []


def test_encode_pads_truncates_and_maps_unknown_words():
    vocab = Vocab.from_words(["walk", "left"])
    assert vocab.encode("walk zzz left", pad_to=5) == [vocab.stoi["walk"], UNK_INDEX, vocab.stoi["left"], PAD_INDEX, PAD_INDEX]
    assert vocab.encode("walk " * 300) == [vocab.stoi["walk"]] * 200
    assert vocab.unknown_words("walk zzz") == ["zzz"]


def test_vocab_json_round_trip_and_errors():
    vocab = Vocab.from_words(["b", "a"])
    assert vocab.words == ("<pad>", "<unk>", "a", "b")
    assert Vocab.from_json(vocab.to_json()) == vocab
    broken = vocab.to_json() | {"num_vocab": 3}
    with pytest.raises(VocabError, match="num_vocab"):
        Vocab.from_json(broken)
    with pytest.raises(VocabError, match="missing"):
        Vocab.from_json({"word_list": ["<pad>", "<unk>"]})


def test_tokenizer_reproduces_every_real_instruction(real_raw):
    vocab = r2r_vocab()
    total = mismatched = 0
    for raw in real_raw.values():
        assert Vocab.from_json(raw["instruction_vocab"]) == vocab
        for ep in raw["episodes"]:
            total += 1
            mismatched += vocab.encode(ep["instruction"]["instruction_text"]) != ep["instruction"]["instruction_tokens"]
    assert total == 16844
    assert mismatched == 0


def test_glove_matrix_reproduces_vlnce_embeddings(r2r_ce_dir):
    expected = np.asarray(read_json(r2r_ce_dir / "embeddings.json.gz"), dtype=np.float64)
    matrix = glove_matrix(r2r_vocab())
    assert matrix.shape == (2504, 50) and matrix.dtype == np.float32
    assert not matrix[PAD_INDEX].any()
    np.testing.assert_array_equal(matrix.astype(np.float64), expected)


def test_glove_matrix_gives_unknown_words_the_unk_row():
    vocab = Vocab.from_words(["house", "qqxqzzv"])
    matrix = glove_matrix(vocab)
    np.testing.assert_array_equal(matrix[UNK_INDEX], matrix[vocab.stoi["house"]])
    np.testing.assert_array_equal(matrix[vocab.stoi["qqxqzzv"]], matrix[UNK_INDEX])
