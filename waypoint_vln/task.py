"""The VLN-CE task's success rule, path-efficiency score and low-level step sizes (bottom level:
imports nothing of the package).

One home for the success radius: `SUCCESS_DISTANCE` is the default of the env's
`EnvConfig.success_distance` (the success reward and the trainers' SR / SPL) and of the evaluator's
`EvalConfig.success_distance`. The evaluator builds its env from its own value, so the env's
success and the scored metrics always use one radius within a run; `summary.json` and `run.json`
record it. The benchmark generator writes it as each goal's `radius` and sizes its stop-room
instructions by it. Definitions follow VLN-CE (Krantz et al., ECCV 2020) and docs/metrics.md.

The low-level actions' sizes (`FORWARD_STEP_M`, `TURN_STEP_RAD`) are read by the env's actions
and navigators, the oracles and the benchmark's ground-truth follower.
"""

from __future__ import annotations

import math

SUCCESS_DISTANCE = 3.0
"""Success radius in metres: STOP counts as success when the geodesic distance to the goal is
strictly below it."""
FORWARD_STEP_M = 0.25
"""Distance of one MOVE_FORWARD (metres)."""
TURN_STEP_RAD = math.radians(15.0)
"""Angle of one TURN_LEFT / TURN_RIGHT (radians; 15 degrees)."""
NUM_TURN_HEADINGS = round(2 * math.pi / TURN_STEP_RAD)
"""Headings reachable by whole turns (24, 15 degrees apart)."""


def spl(success: float, start_distance: float, path_length: float) -> float:
    """Success weighted by path length: success * d0 / max(d0, TL).

    success: 1.0 / 0.0 (or a bool); start_distance: d0, geodesic start-goal distance (metres);
    path_length: TL, metres walked. An episode with d0 = TL = 0 scores `success`.
    """
    denominator = max(start_distance, path_length)
    return float(success) * (start_distance / denominator if denominator > 0 else 1.0)
