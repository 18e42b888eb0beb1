"""Angles and the panorama layout that every layer shares (bottom level: imports nothing of the package).

Headings are radians, counter-clockwise positive seen from above, 0 = facing -z. The panorama has
`NUM_FRAMES` frames; frame i looks along heading + i * `FRAME_SPACING_RAD`. The simulator renders
these frames, the env builds its angle features and waypoint actions from them, and the model has
one Pano logit per frame (docs/design.md). `FRAME_SIZE` is the default frame side of the model,
env, simulator and evaluator configs.
"""

from __future__ import annotations

import math
from numbers import Real
from typing import TypeVar

NUM_FRAMES = 12
"""Frames of the panorama (paper: 12 frames of 30 degrees)."""
FRAME_SPACING_DEG = 360.0 / NUM_FRAMES
"""Angle between consecutive panorama frames, degrees (30)."""
FRAME_SPACING_RAD = 2.0 * math.pi / NUM_FRAMES
"""Angle between consecutive panorama frames, radians (pi / 6)."""
FRAME_SIZE = 48
"""Default side (pixels) of each square RGB and depth frame: the CPU scale of the compact encoders
(paper: 224 RGB, 256 depth). In a training run `model.rgb_size` / `model.depth_size` declare the
sizes and the env and its simulators render at them; the evaluator takes them from the checkpoint."""

Angle = TypeVar("Angle")


def wrap_angle(angle: Angle) -> Angle:
    """`angle` (radians) wrapped into (-pi, pi]: -pi maps to pi.

    A Python / numpy float gives a float (exact, by the IEEE remainder); a numpy array or a torch
    tensor gives the same type, element-wise (pi - ((pi - angle) mod 2 pi)).
    """
    if isinstance(angle, Real):
        wrapped = math.remainder(float(angle), 2.0 * math.pi)
        return math.pi if wrapped == -math.pi else wrapped  # type: ignore[return-value]
    return math.pi - (math.pi - angle) % (2.0 * math.pi)  # type: ignore[operator]
