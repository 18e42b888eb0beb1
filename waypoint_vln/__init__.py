"""waypoint-vln: waypoint agents for vision-and-language navigation in continuous environments."""

__version__ = "0.1.0"
