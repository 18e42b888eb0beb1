"""Corpus statistics of instructions (`data.language`): words, sentences, openings, n-grams, JSD."""

from __future__ import annotations

import math
from collections import Counter

import pytest

from waypoint_vln.data.language import CorpusCounts, jensen_shannon_bits, sentences, words


def test_words_and_sentences_follow_the_vlnce_tokenizer():
    assert words("Walk past the man's sofa, then STOP.") == ["walk", "past", "the", "man", "s", "sofa", "then", "stop"]
    assert sentences("Turn left. Walk down the hall!  Stop; wait... ") == [
        ["turn", "left"], ["walk", "down", "the", "hall"], ["stop"], ["wait"]]


def test_counts_openings_and_phrases_within_sentences():
    counts = CorpusCounts.of(["Turn left. Walk down the hall.", "Turn left and stop."])
    assert counts.openings == Counter({"turn left": 2, "walk down": 1})
    assert counts.sentence_count == 3
    assert ("left", "walk") not in counts.bigrams  # no n-gram across a sentence end
    assert counts.trigrams == Counter({("walk", "down", "the"): 1, ("down", "the", "hall"): 1,
                                       ("turn", "left", "and"): 1, ("left", "and", "stop"): 1})
    assert counts.distinct_trigram_share() == 1.0
    assert counts.top_opening_share(1) == pytest.approx(2 / 3)
    assert counts.top_opening_share() == 1.0
    empty = CorpusCounts.of([])
    assert empty.top_opening_share() is None and empty.distinct_trigram_share() is None


def test_jensen_shannon_divergence_in_bits():
    p, q = Counter(a=2, b=2), Counter(a=1, b=1)
    assert jensen_shannon_bits(p, q) == 0.0  # counts are normalised
    assert jensen_shannon_bits(Counter(a=1), Counter(b=5)) == pytest.approx(1.0)
    r = Counter(a=3, b=1)
    assert jensen_shannon_bits(p, r) == pytest.approx(jensen_shannon_bits(r, p))
    # p = (1/2, 1/2), r = (3/4, 1/4), m = (5/8, 3/8)
    m = (0.625, 0.375)
    expected = 0.5 * (0.5 * math.log2(0.5 / m[0]) + 0.5 * math.log2(0.5 / m[1])) \
        + 0.5 * (0.75 * math.log2(0.75 / m[0]) + 0.25 * math.log2(0.25 / m[1]))
    assert jensen_shannon_bits(p, r) == pytest.approx(expected)
    assert jensen_shannon_bits(Counter(), p) is None
