"""The models layer: torch modules of the WPN / HPN family and their action distributions (torch
and numpy only; no simulator, data or env imports).

What this layer may import: docs/design.md, section 1 (Layers).
"""
