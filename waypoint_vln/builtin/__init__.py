"""The builtin layer: the built-in benchmark. Procedural houses (`layout`, with `furniture` built
from `primitives`), grounded R2R-style instructions (`instructions`) and the benchmark definition
that writes VLN-CE split files (`benchmark`). Above sim and data, below env: nothing under it
imports it.

What this layer may import: docs/design.md, section 1 (Layers).
"""
