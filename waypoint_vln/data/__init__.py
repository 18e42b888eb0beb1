"""The data layer: VLN-CE episodes and splits, the tokenizer, vocabulary and GloVe matrix, and
the built-in benchmark generator.

What this layer may import: docs/design.md, section 1 (Layers).
"""
