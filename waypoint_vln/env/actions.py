"""Actions: the waypoint action of the WPN / HPN agents and VLN-CE's four low-level actions.

Units: r in metres, every angle in radians, counter-clockwise (left) positive, relative to the
agent's heading. A waypoint action's target is `position + r * forward(heading + theta)`.
`theta` decomposes as `frame * 30 deg + offset` (panorama frame i faces heading + i * 30 deg; the
frame count, spacing and `wrap_angle` live in `waypoint_vln.geometry`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from waypoint_vln.geometry import FRAME_SPACING_RAD, NUM_FRAMES, wrap_angle

# VLN-CE low-level actions.
STOP = 0
MOVE_FORWARD = 1
TURN_LEFT = 2
TURN_RIGHT = 3
LOWLEVEL_ACTION_NAMES = ("STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT")
# Their sizes: `waypoint_vln.task.FORWARD_STEP_M` (metres) and `TURN_STEP_RAD` (radians).

def decompose_theta(theta: float) -> tuple[int, float]:
    """(frame, offset): the panorama frame nearest to `theta` and the remainder in [-15, 15) deg.

    frame = floor((theta + 15 deg) / 30 deg) mod 12; offset = wrap(theta - frame * 30 deg), radians.
    """
    frame = math.floor((theta + FRAME_SPACING_RAD / 2.0) / FRAME_SPACING_RAD) % NUM_FRAMES
    offset = wrap_angle(theta - frame * FRAME_SPACING_RAD)
    return int(frame), float(offset)


@dataclass(frozen=True)
class WaypointAction:
    """STOP, or a waypoint at polar coordinates (r metres, theta radians CCW) relative to the agent.

    `frame` (0..11, or -1 when unknown) and `offset` (radians, within [-15, 15] deg) are the model's
    decomposition theta = frame * 30 deg + offset; the env derives them from theta when frame is -1.
    """

    stop: bool
    r: float = 0.0
    theta: float = 0.0
    frame: int = -1
    offset: float = 0.0

    def __post_init__(self) -> None:
        if not self.stop:
            if not (math.isfinite(self.r) and self.r >= 0.0):
                raise ValueError(f"WaypointAction: r must be a finite distance >= 0 metres, got {self.r!r}")
            if not math.isfinite(self.theta):
                raise ValueError(f"WaypointAction: theta must be a finite angle in radians, got {self.theta!r}")
        if not -1 <= int(self.frame) < NUM_FRAMES:
            raise ValueError(f"WaypointAction: frame must be -1 (unknown) or 0..11, got {self.frame!r}")

    @classmethod
    def stop_action(cls) -> WaypointAction:
        return cls(stop=True)

    @classmethod
    def from_polar(cls, r: float, theta: float) -> WaypointAction:
        """A waypoint with frame/offset derived from theta (see `decompose_theta`)."""
        frame, offset = decompose_theta(theta)
        return cls(stop=False, r=float(r), theta=float(theta), frame=frame, offset=offset)

    @classmethod
    def from_frame(cls, frame: int, offset: float, r: float) -> WaypointAction:
        """A waypoint given as the model predicts it: frame index, offset (radians), distance (m).

        theta = wrap_angle(frame * 30 deg + offset), in (-pi, pi]."""
        theta = wrap_angle(frame * FRAME_SPACING_RAD + offset)
        return cls(stop=False, r=float(r), theta=theta, frame=int(frame), offset=float(offset))

    def decomposed(self) -> tuple[int, float]:
        """(frame, offset) of this waypoint: the stored ones, or derived from theta when frame is -1."""
        if self.frame >= 0:
            return self.frame, self.offset
        return decompose_theta(self.theta)

    def snapped(self, distance_bins: Sequence[float] | None = None, offset_bins: Sequence[float] | None = None) -> WaypointAction:
        """This waypoint with r and/or offset replaced by the nearest bin value (for discrete heads).

        `distance_bins` in metres, `offset_bins` in radians; None leaves that component unchanged.
        STOP is returned unchanged.
        """
        if self.stop:
            return self
        frame, offset = self.decomposed()
        r = self.r if distance_bins is None else float(distance_bins[nearest_bin(self.r, distance_bins)])
        if offset_bins is not None:
            offset = float(offset_bins[nearest_bin(offset, offset_bins)])
        return WaypointAction.from_frame(frame, offset, r)


def nearest_bin(value: float, bins: Sequence[float]) -> int:
    """Index of the bin value closest to `value` (ties: the lower index)."""
    if len(bins) == 0:
        raise ValueError("nearest_bin: bins is empty")
    return min(range(len(bins)), key=lambda i: (abs(bins[i] - value), i))
