"""The VLN-CE task's success rule and path-efficiency score (bottom level: imports nothing of the package).

One home for the success radius: `SUCCESS_DISTANCE` is the default of the env's
`EnvConfig.success_distance` (the success reward and the trainers' SR / SPL) and of the evaluator's
`EvalConfig.success_distance`. The evaluator builds its env from its own value, so the env's
success and the scored metrics always use one radius within a run; `summary.json` and `run.json`
record it. The benchmark generator writes it as each goal's `radius` and sizes its stop-room
instructions by it. Definitions follow VLN-CE (Krantz et al., ECCV 2020) and docs/metrics.md.
"""

from __future__ import annotations

SUCCESS_DISTANCE = 3.0
"""Success radius in metres: STOP counts as success when the geodesic distance to the goal is
strictly below it."""


def spl(success: float, start_distance: float, path_length: float) -> float:
    """Success weighted by path length: success * d0 / max(d0, TL).

    success: 1.0 / 0.0 (or a bool); start_distance: d0, geodesic start-goal distance (metres);
    path_length: TL, metres walked. An episode with d0 = TL = 0 scores `success`.
    """
    denominator = max(start_distance, path_length)
    return float(success) * (start_distance / denominator if denominator > 0 else 1.0)
