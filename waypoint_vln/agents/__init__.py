"""The agents layer: everything that acts in an env (trained policy, waypoint expert, oracles,
random and forward-only baselines) behind one `Agent` protocol.

What this layer may import: docs/design.md, section 1 (Layers).
"""
