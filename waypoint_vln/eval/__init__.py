"""The eval layer: episode metrics, execution time (EET), SCT, the parallel evaluator, maps and
the HTML report.

What this layer may import: docs/design.md, section 1 (Layers).
"""
