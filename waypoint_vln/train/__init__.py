"""The train layer: imitation learning (teacher forcing, DAgger) and DD-PPO, their configs,
checkpoints and resume.

What this layer may import: docs/design.md, section 1 (Layers).
"""
