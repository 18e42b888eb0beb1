"""The env layer: the waypoint and low-level navigation envs on top of the simulator, their
navigators, actions, trajectory records and vectorised workers.

What this layer may import: docs/design.md, section 1 (Layers).
"""

from waypoint_vln.env.registration import register_envs

register_envs()
