"""The sim layer: scenes, the walkable grid, geodesic distances, agent motion and panoramic
rendering; it knows nothing of episodes, language or learning.

What this layer may import: docs/design.md, section 1 (Layers).
"""
