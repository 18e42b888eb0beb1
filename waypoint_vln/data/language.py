"""Corpus statistics of instruction text: n-gram counts, sentence openings, Jensen-Shannon divergence.

Definitions (docs/data.md, section 6, lists them with the table rows):
- words: the tokens of `vocab.tokenize(text)` (VLN-CE's tokenizer, lower-case) that hold a letter
  or a digit, so "." and "'" are not words;
- sentences: the pieces of an instruction between sentence ends (".", "!", "?", ";"), each with
  at least one word; n-grams are counted inside sentences, never across their ends;
- opening: the first `OPENING_WORDS` (2) words of a sentence joined by a space ("turn left",
  "walk past"; a one-word sentence opens with its one word);
- `jensen_shannon_bits(p, q)`: JSD of two count tables after normalising each to a distribution,
  base 2, so 0 <= JSD <= 1 bit (0: same distribution, 1: no type in common).
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field

from waypoint_vln.data.vocab import tokenize

OPENING_WORDS = 2
"""Words of a sentence that make its opening."""
TOP_OPENINGS = 10
"""The opening share counts the sentences taken by this many most frequent openings."""
_SENTENCE_END = re.compile(r"[.!?;]+")
_WORD = re.compile(r"[a-z0-9]")


def words(text: str) -> list[str]:
    """The words of a text (tokens with a letter or digit; see the module docstring)."""
    return [t for t in tokenize(text) if _WORD.search(t)]


def sentences(text: str) -> list[list[str]]:
    """The words of each sentence of an instruction (empty sentences dropped)."""
    return [w for w in (words(piece) for piece in _SENTENCE_END.split(text)) if w]


def ngrams(sequence: list[str], n: int) -> list[tuple[str, ...]]:
    """The n-word windows of a word sequence, in order."""
    return [tuple(sequence[i:i + n]) for i in range(len(sequence) - n + 1)]


@dataclass
class CorpusCounts:
    """Counts over a set of instructions: words, bigrams, trigrams (within sentences), openings."""

    unigrams: Counter = field(default_factory=Counter)
    bigrams: Counter = field(default_factory=Counter)
    trigrams: Counter = field(default_factory=Counter)
    openings: Counter = field(default_factory=Counter)

    @classmethod
    def of(cls, texts: Iterable[str]) -> CorpusCounts:
        counts = cls()
        for text in texts:
            for sentence in sentences(text):
                counts.unigrams.update(sentence)
                counts.bigrams.update(ngrams(sentence, 2))
                counts.trigrams.update(ngrams(sentence, 3))
                counts.openings[" ".join(sentence[:OPENING_WORDS])] += 1
        return counts

    @property
    def sentence_count(self) -> int:
        return sum(self.openings.values())

    def top_opening_share(self, k: int = TOP_OPENINGS) -> float | None:
        """Share of sentences whose opening is one of the k most frequent openings (None: no sentence)."""
        total = self.sentence_count
        return sum(c for _, c in self.openings.most_common(k)) / total if total else None

    def distinct_trigram_share(self) -> float | None:
        """Distinct three-word phrases / all three-word phrases (None: no sentence of 3 words)."""
        total = sum(self.trigrams.values())
        return len(self.trigrams) / total if total else None


def jensen_shannon_bits(p: Counter, q: Counter) -> float | None:
    """Jensen-Shannon divergence (bits, base 2, in [0, 1]) of two count tables over the union of
    their keys; None when either table is empty."""
    p_total, q_total = sum(p.values()), sum(q.values())
    if not p_total or not q_total:
        return None
    divergence = 0.0
    for key in p.keys() | q.keys():
        a, b = p.get(key, 0) / p_total, q.get(key, 0) / q_total
        m = (a + b) / 2
        if a:
            divergence += 0.5 * a * math.log2(a / m)
        if b:
            divergence += 0.5 * b * math.log2(b / m)
    return max(0.0, min(1.0, divergence))
