"""The data layer: VLN-CE episodes and splits (their format and checks), the tokenizer,
vocabulary and GloVe matrix.

What this layer may import: docs/design.md, section 1 (Layers).
"""
