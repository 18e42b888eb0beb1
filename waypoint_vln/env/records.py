"""What an episode leaves behind: the executed motion commands and the pose trajectory.

The env only records; metrics (TL, NE, nDTW, EET, ...) are computed from these records by
`waypoint_vln.eval`. EET recording rule (docs/env.md): the continuous navigator records one
rotation and one translation per waypoint; the discrete navigator and low-level agents record
each executed action as a command, consecutive turns in the same direction merged into one
rotation. Zero-angle / zero-distance commands are recorded (they cost nothing).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np


@dataclass(frozen=True)
class MotionCommand:
    """One robot command. rotate: signed degrees (CCW / left positive); translate: metres travelled."""

    kind: Literal["rotate", "translate"]
    amount: float

    def __post_init__(self) -> None:
        if self.kind not in ("rotate", "translate"):
            raise ValueError(f"MotionCommand: kind must be 'rotate' or 'translate', got {self.kind!r}")

    def to_dict(self) -> dict:
        return {"kind": self.kind, "amount": float(self.amount)}


@dataclass
class Trajectory:
    """The record of one episode.

    positions / headings: the pose after reset and after every low-level motion (a rotation or a
    translation), world metres / radians; continuous-navigator translations also add the poses
    passed along them, at most 0.25 m apart (`env.navigators.TRACE_SPACING_M`). actions: low-level action ids executed (discrete
    navigator, low-level env; empty for the continuous navigator; STOP is not included).
    waypoints: one dict per waypoint step {r (m), theta (rad), frame, offset (rad), target: [x, y, z],
    position: [x, y, z] and heading (rad) of the pose the waypoint was chosen at, first_command:
    index in `commands` of its first executed command}.
    commands: executed `MotionCommand`s. stopped: the agent called STOP. collisions: number of
    motions that hit an obstacle.
    """

    positions: list[list[float]] = field(default_factory=list)
    headings: list[float] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)
    waypoints: list[dict] = field(default_factory=list)
    commands: list[MotionCommand] = field(default_factory=list)
    stopped: bool = False
    collisions: int = 0

    def add_pose(self, position, heading: float) -> None:
        self.positions.append([float(v) for v in np.asarray(position, dtype=np.float64).reshape(3)])
        self.headings.append(float(heading))

    def add_rotation(self, degrees: float, merge: bool) -> None:
        """Record a rotation; with `merge`, fold it into the previous command if that is a
        rotation in the same direction (the discrete / low-level rule)."""
        last = self.commands[-1] if self.commands else None
        if merge and last is not None and last.kind == "rotate" and last.amount * degrees > 0.0:
            self.commands[-1] = MotionCommand("rotate", last.amount + float(degrees))
        else:
            self.commands.append(MotionCommand("rotate", float(degrees)))

    def add_translation(self, metres: float) -> None:
        self.commands.append(MotionCommand("translate", float(metres)))

    @property
    def path_length(self) -> float:
        """Sum of Euclidean distances between consecutive recorded positions (metres)."""
        if len(self.positions) < 2:
            return 0.0
        p = np.asarray(self.positions)
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())

    def to_dict(self) -> dict:
        """JSON-able dict (inverse of `from_dict`)."""
        return {
            "positions": self.positions,
            "headings": self.headings,
            "actions": self.actions,
            "waypoints": self.waypoints,
            "commands": [c.to_dict() for c in self.commands],
            "stopped": self.stopped,
            "collisions": self.collisions,
        }

    @classmethod
    def from_dict(cls, d: dict) -> Trajectory:
        try:
            return cls(
                positions=[list(map(float, p)) for p in d["positions"]],
                headings=[float(h) for h in d["headings"]],
                actions=[int(a) for a in d["actions"]],
                waypoints=list(d["waypoints"]),
                commands=[MotionCommand(c["kind"], float(c["amount"])) for c in d["commands"]],
                stopped=bool(d["stopped"]),
                collisions=int(d["collisions"]),
            )
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"Trajectory.from_dict: malformed trajectory record ({e!r})") from e
