"""The env layer: the waypoint and low-level navigation envs on top of the simulator, their
navigators, actions, trajectory records and vectorised workers. Importing it registers the
gymnasium ids `waypoint_vln/WaypointNav-v0` and `waypoint_vln/LowLevelNav-v0` (`env.registration`).

What this layer may import: docs/design.md, section 1 (Layers).
"""

from waypoint_vln.env.registration import register_envs

register_envs()
