"""Colour words of scene object annotations (`SceneObject.color`) and their RGB: the built-in
houses colour their furniture with them, and maps draw an object in the RGB of its colour word."""

from __future__ import annotations

PALETTE: dict[str, tuple[int, int, int]] = {
    "white": (236, 236, 232), "black": (35, 35, 38), "gray": (128, 128, 132),
    "silver": (192, 192, 200), "brown": (115, 75, 45), "wooden": (165, 115, 65),
    "beige": (214, 198, 165), "red": (175, 40, 40), "blue": (45, 85, 170),
    "green": (60, 135, 65), "yellow": (225, 200, 60), "orange": (220, 125, 40),
    "pink": (225, 150, 170), "purple": (115, 70, 140),
}
"""Colour word (every one in the R2R instruction vocabulary) -> RGB, 0-255."""
