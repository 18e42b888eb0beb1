"""What the report shows, as JSON-able data (pure functions of run records, episodes and a motion
model; `eval.report` writes them as JavaScript files the pages load with `<script>` tags).

- `table_row`: one row of the episode browser (raw numbers; fractions in [0, 1], lengths in metres,
  times in seconds; the page formats them).
- `waypoint_steps`: per waypoint step the decision pose, target, r (m), theta / offset (degrees),
  chosen frame, and the executed motion commands with their motion-model seconds.
- `summary_rows`: the summary table (every `evaluator.METRICS` entry, formatted).
Map coordinates are world (x, z) metres rounded to `MAP_DECIMALS`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from waypoint_vln.eval.evaluator import METRICS, format_metric
from waypoint_vln.eval.motion_model import MotionModel

MAP_DECIMALS = 3
"""Decimals of map coordinates in the data files (millimetres)."""

TABLE_COLUMNS = (
    ("id", "episode", "id"),
    ("scene", "scene", "scene"),
    ("instruction", "instruction", "text"),
    ("success", "success", "flag"),
    ("distance_to_goal", "NE", "m"),
    ("spl", "SPL", "fraction"),
    ("ndtw", "nDTW", "fraction"),
    ("eet", "EET", "s"),
    ("sct", "SCT", "fraction"),
    ("steps_taken", "steps", "count"),
    ("path_length", "TL", "m"),
)
"""(row key, column title, kind) of the episode browser's columns, in order (kind: how the page
shows a value: id and text as they are, scene as its file name without extension, flag yes / no,
fraction in %, m and s with 2 decimals, count as an integer)."""

PAPER_TABLE = ("path_length", "distance_to_goal", "oracle_success", "success", "spl", "eet", "sct")
"""The metric keys of the paper's Table 1 (TL, NE, OS, SR, SPL, EET, SCT), the comparison table's rows."""


def xz(points, decimals: int = MAP_DECIMALS) -> list[list[float]]:
    """World [x, y, z] points -> [[x, z], ...] rounded for the map."""
    return [[round(float(p[0]), decimals), round(float(p[2]), decimals)] for p in points]


def table_row(index: int, record: dict) -> dict:
    """The browser row of the run's `index`-th record: id, scene, instruction, and the metrics of
    `TABLE_COLUMNS` (None where undefined, e.g. SCT without RRT*, success on the test split)."""
    metrics = record.get("metrics", {})
    row = {"n": index, "id": str(record["episode_id"]), "scene": str(record.get("scene_id", "")),
           "instruction": record.get("instruction", "")}
    for key, _, kind in TABLE_COLUMNS[3:]:
        value = metrics.get(key)
        row[key] = None if value is None else (int(value) if kind in ("flag", "count") else round(float(value), 4))
    return row


def summary_rows(summary: dict, keys: Sequence[str] | None = None) -> list[list[str]]:
    """[[short name, unit shown, formatted value], ...] of `summary` (all METRICS, or `keys`)."""
    chosen = [m for m in METRICS if keys is None or m[0] in keys]
    if keys is not None:
        chosen.sort(key=lambda m: list(keys).index(m[0]))
    return [[short, "%" if unit == "fraction" else unit, format_metric(summary.get(key), unit)] for key, short, unit in chosen]


def waypoint_steps(record: dict, model: MotionModel) -> list[dict]:
    """One dict per waypoint step of `record` (module docstring). A waypoint's commands are those
    from its `first_command` to the next waypoint's; records written before the evaluator kept
    `first_command` get none (`commands: None`). `seconds` sums its commands' motion-model times;
    with the discrete navigator consecutive same-direction turns across two waypoints are one
    command, counted in the waypoint where it began."""
    waypoints = record.get("waypoints", [])
    commands = record.get("commands", [])
    firsts = [w.get("first_command") for w in waypoints]
    split = all(isinstance(f, int) for f in firsts)
    steps = []
    for k, w in enumerate(waypoints):
        step = {"k": k + 1, "target": xz([w["target"]])[0], "r": round(float(w["r"]), 3),
                "theta_deg": round(math.degrees(float(w["theta"])), 1), "frame": int(w["frame"]),
                "offset_deg": round(math.degrees(float(w["offset"])), 1),
                "position": xz([w["position"]])[0] if "position" in w else None,
                "has_pose": "position" in w and "heading" in w, "commands": None, "seconds": None}
        if split:
            end = firsts[k + 1] if k + 1 < len(firsts) else len(commands)
            step["commands"] = command_list(commands[firsts[k]:end], model)
            step["seconds"] = round(sum(c["seconds"] for c in step["commands"]), 2)
        steps.append(step)
    return steps


def command_list(commands: Sequence[dict], model: MotionModel) -> list[dict]:
    """[{kind, amount (degrees or metres), seconds}] of recorded commands under `model`."""
    return [{"kind": c["kind"], "amount": round(float(c["amount"]), 3),
             "seconds": round(float(model.command_time(c["kind"], float(c["amount"]))), 2)} for c in commands]


def phase_distances(records: Sequence[dict], phases: int = 4) -> list[list[float]]:
    """Predicted waypoint distances r (m) grouped by episode phase: waypoint k (0-based) of an
    episode with K waypoints falls in phase floor(phases * k / K) (quarters by default, as the
    paper's 'first quarter' / 'last quarter' figures)."""
    out: list[list[float]] = [[] for _ in range(phases)]
    for record in records:
        waypoints = record.get("waypoints", [])
        for k, w in enumerate(waypoints):
            out[phases * k // len(waypoints)].append(float(w["r"]))
    return out


def speeds_cm_per_s(records: Sequence[dict]) -> list[float]:
    """TL / EET of each episode in cm/s (episodes with EET > 0), the paper's execution speed."""
    out = []
    for record in records:
        m = record.get("metrics", {})
        if m.get("eet") and m.get("path_length") is not None and m["eet"] > 0:
            out.append(100.0 * m["path_length"] / m["eet"])
    return out
