"""VLN-CE episodes: dataclasses, `{split}.json.gz` / `{split}_gt.json.gz` read / write / validate.

File layout (VLN-CE R2R v1-3): `data_dir/{split}/{split}.json.gz` holds
`{"episodes": [...], "instruction_vocab": {...}}` (the built-in benchmark adds
`"benchmark_version"`, `BENCHMARK_VERSION_KEY`; VLN-CE's files lack it); `data_dir/{split}/{split}_gt.json.gz` holds
`{str(episode_id): {"locations", "actions", "forward_steps"}}` (absent for the real train / test
splits); scenes live at `data_dir/scenes/<scene_id>`. Positions are [x, y, z] metres (y up),
rotations quaternions [x, y, z, w]. Reading then writing a file reproduces the same JSON value
(test episodes have no `goals`, `info` or `reference_path` keys, and none are written for them).

Errors are `EpisodeFormatError`s that name the file, the episode id and the field.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from waypoint_vln.data.vocab import MAX_INSTRUCTION_TOKENS, Vocab, VocabError
from waypoint_vln.fileio import DataFileError, read_json, write_json
from waypoint_vln.geometry import wrap_angle
from waypoint_vln.task import SUCCESS_DISTANCE

TEST_SPLIT = "test"
BENCHMARK_VERSION_KEY = "benchmark_version"
"""Top-level key of a split file written by a benchmark generator: the version of the generator's
output (a non-empty string). VLN-CE's R2R files have no such key; readers then see None."""
"""The split whose episodes carry no goals (VLN-CE's leaderboard split)."""
QUATERNION_TOLERANCE = 1e-3
"""Allowed | |q| - 1 | of `start_rotation`."""
ACTIONS = {0: "STOP", 1: "MOVE_FORWARD", 2: "TURN_LEFT", 3: "TURN_RIGHT"}


class EpisodeFormatError(DataFileError):
    """A split file violates the VLN-CE format; names the file, the episode id and the field."""

    def __init__(self, file: str | Path, episode_id: Any, field_name: str, problem: str) -> None:
        self.file, self.episode_id, self.field, self.problem = str(file), episode_id, field_name, problem
        where = f"episode {episode_id}" if episode_id is not None else "file"
        super().__init__(f"{file}: {where}: field {field_name!r}: {problem}")


@dataclass
class Goal:
    position: list[float]
    """[x, y, z] metres."""
    radius: float = SUCCESS_DISTANCE
    """Success radius in metres (the file's `radius`; default `waypoint_vln.task.SUCCESS_DISTANCE`)."""


@dataclass
class Instruction:
    instruction_text: str
    instruction_tokens: list[int]
    """Vocabulary ids of the text, padded with 0 to 200."""


@dataclass
class Episode:
    """One VLN-CE episode (fields mirror the JSON keys)."""

    episode_id: int
    trajectory_id: int
    scene_id: str
    """Path of the scene below `data_dir/scenes/`, e.g. `mp3d/<scan>/<scan>.glb`."""
    start_position: list[float]
    start_rotation: list[float]
    """Quaternion [x, y, z, w]."""
    instruction: Instruction
    goals: list[Goal] = field(default_factory=list)
    """Empty on the test split."""
    reference_path: list[list[float]] = field(default_factory=list)
    """Points along the expert path, start first, goal last (empty on test)."""
    info: dict = field(default_factory=dict)
    """`geodesic_distance` (metres, start to goal) outside test."""

    @property
    def goal_position(self) -> np.ndarray | None:
        """float64[3] position of the first goal, None on test episodes."""
        return np.asarray(self.goals[0].position, dtype=np.float64) if self.goals else None

    @property
    def start_heading(self) -> float:
        """Heading in radians in (-pi, pi] of `start_rotation` (rotation about +y, CCW positive)."""
        _, y, _, w = self.start_rotation
        return wrap_angle(2.0 * math.atan2(y, w))

    def to_json(self) -> dict:
        """The VLN-CE JSON object (key order of the real files)."""
        out: dict[str, Any] = {
            "episode_id": self.episode_id,
            "trajectory_id": self.trajectory_id,
            "scene_id": self.scene_id,
            "start_position": list(self.start_position),
            "start_rotation": list(self.start_rotation),
        }
        if self.info:
            out["info"] = dict(self.info)
        if self.goals:
            out["goals"] = [{"position": list(g.position), "radius": g.radius} for g in self.goals]
        out["instruction"] = {
            "instruction_text": self.instruction.instruction_text,
            "instruction_tokens": list(self.instruction.instruction_tokens),
        }
        if self.reference_path:
            out["reference_path"] = [list(p) for p in self.reference_path]
        return out


@dataclass
class GroundTruth:
    """Dense expert trajectory of one episode (`{split}_gt.json.gz`)."""

    locations: list[list[float]]
    """[x, y, z] at the start and after every MOVE_FORWARD (0.25 m apart)."""
    actions: list[int]
    """Low-level actions (0 STOP, 1 MOVE_FORWARD 0.25 m, 2 TURN_LEFT 15 deg, 3 TURN_RIGHT), ending in STOP."""
    forward_steps: int
    """Number of MOVE_FORWARD actions."""

    def to_json(self) -> dict:
        return {"locations": [list(p) for p in self.locations], "actions": list(self.actions), "forward_steps": self.forward_steps}


@dataclass
class Split:
    """A loaded split: its episodes, vocabulary, ground truth (may be empty) and scene directory."""

    name: str
    episodes: list[Episode]
    vocab: Vocab
    ground_truth: dict[str, GroundTruth]
    scenes_dir: Path
    benchmark_version: str | None = None
    """The split file's `BENCHMARK_VERSION_KEY` (None for files without it, e.g. real R2R-CE)."""


@dataclass
class SplitFile:
    """The content of one `{split}.json.gz`."""

    episodes: list[Episode]
    vocab: Vocab
    benchmark_version: str | None


# ---------------------------------------------------------------- parsing


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _vector(file, eid, name: str, value: Any, size: int) -> list[float]:
    if not isinstance(value, list) or len(value) != size or not all(_is_number(v) for v in value):
        raise EpisodeFormatError(file, eid, name, f"expected a list of {size} finite numbers, got {_short(value)}")
    return value


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _typed(file, eid, obj: dict, key: str, kind: type | tuple, label: str) -> Any:
    if key not in obj:
        raise EpisodeFormatError(file, eid, key, "missing key")
    value = obj[key]
    if not isinstance(value, kind) or isinstance(value, bool):
        raise EpisodeFormatError(file, eid, key, f"expected {label}, got {type(value).__name__} {_short(value)}")
    return value


def episode_from_json(obj: Any, file: str | Path = "<episode>") -> Episode:
    """Parse one episode object; `EpisodeFormatError` on missing keys or wrong types."""
    if not isinstance(obj, dict):
        raise EpisodeFormatError(file, None, "episodes[]", f"expected an object, got {type(obj).__name__}")
    eid = obj.get("episode_id")
    eid = _typed(file, eid, obj, "episode_id", int, "an integer")
    trajectory_id = _typed(file, eid, obj, "trajectory_id", int, "an integer")
    scene_id = _typed(file, eid, obj, "scene_id", str, "a string")
    start_position = _vector(file, eid, "start_position", _typed(file, eid, obj, "start_position", list, "a list"), 3)
    start_rotation = _vector(file, eid, "start_rotation", _typed(file, eid, obj, "start_rotation", list, "a list"), 4)
    inst = _typed(file, eid, obj, "instruction", dict, "an object")
    text = _typed(file, eid, inst, "instruction_text", str, "a string")
    tokens = _typed(file, eid, inst, "instruction_tokens", list, "a list of integers")
    if not all(isinstance(t, int) and not isinstance(t, bool) for t in tokens):
        raise EpisodeFormatError(file, eid, "instruction_tokens", "expected a list of integers")
    goals = []
    for i, goal in enumerate(_typed(file, eid, obj, "goals", list, "a list") if "goals" in obj else []):
        if not isinstance(goal, dict):
            raise EpisodeFormatError(file, eid, f"goals[{i}]", "expected an object")
        position = _vector(file, eid, f"goals[{i}].position", goal.get("position"), 3)
        if "radius" in goal and not _is_number(goal["radius"]):
            raise EpisodeFormatError(file, eid, f"goals[{i}].radius", f"expected a number, got {_short(goal['radius'])}")
        goals.append(Goal(position, goal.get("radius", SUCCESS_DISTANCE)))
    path = _typed(file, eid, obj, "reference_path", list, "a list") if "reference_path" in obj else []
    for i, point in enumerate(path):
        _vector(file, eid, f"reference_path[{i}]", point, 3)
    info = _typed(file, eid, obj, "info", dict, "an object") if "info" in obj else {}
    if "geodesic_distance" in info and not _is_number(info["geodesic_distance"]):
        raise EpisodeFormatError(file, eid, "info.geodesic_distance", f"expected a number, got {_short(info['geodesic_distance'])}")
    return Episode(
        episode_id=eid,
        trajectory_id=trajectory_id,
        scene_id=scene_id,
        start_position=start_position,
        start_rotation=start_rotation,
        instruction=Instruction(text, tokens),
        goals=goals,
        reference_path=path,
        info=info,
    )


def read_episodes(path: str | Path, problems: list[EpisodeFormatError] | None = None) -> tuple[list[Episode], Vocab]:
    """Episodes and vocabulary of a `{split}.json.gz` (`read_split_file` without the version)."""
    content = read_split_file(path, problems)
    return content.episodes, content.vocab


def read_split_file(path: str | Path, problems: list[EpisodeFormatError] | None = None) -> SplitFile:
    """Episodes, vocabulary and benchmark version of a `{split}.json.gz`.

    Raises the first `EpisodeFormatError`; when `problems` is a list, malformed episodes are
    appended to it and skipped instead (file-level problems still raise).
    """
    path = Path(path)
    obj = read_json(path)
    if not isinstance(obj, dict):
        raise EpisodeFormatError(path, None, "<root>", "expected an object with 'episodes' and 'instruction_vocab'")
    for key in ("episodes", "instruction_vocab"):
        if key not in obj:
            raise EpisodeFormatError(path, None, key, "missing key")
    if not isinstance(obj["episodes"], list):
        raise EpisodeFormatError(path, None, "episodes", "expected a list")
    try:
        vocab = Vocab.from_json(obj["instruction_vocab"], source=f"{path}: instruction_vocab")
    except VocabError as e:
        raise EpisodeFormatError(path, None, "instruction_vocab", str(e)) from e
    version = obj.get(BENCHMARK_VERSION_KEY)
    if version is not None and (not isinstance(version, str) or not version):
        raise EpisodeFormatError(path, None, BENCHMARK_VERSION_KEY, f"expected a non-empty string, got {version!r}")
    episodes = []
    for raw in obj["episodes"]:
        try:
            episodes.append(episode_from_json(raw, path))
        except EpisodeFormatError as e:
            if problems is None:
                raise
            problems.append(e)
    return SplitFile(episodes, vocab, version)


def write_episodes(path: str | Path, episodes: list[Episode], vocab: Vocab, benchmark_version: str | None = None) -> Path:
    """Write a VLN-CE `{split}.json.gz` atomically (with `BENCHMARK_VERSION_KEY` when a version is given)."""
    content: dict[str, Any] = {"episodes": [e.to_json() for e in episodes], "instruction_vocab": vocab.to_json()}
    if benchmark_version is not None:
        content[BENCHMARK_VERSION_KEY] = benchmark_version
    return write_json(path, content)


def read_ground_truth(path: str | Path) -> dict[str, GroundTruth]:
    """`{str(episode_id): GroundTruth}` of a `{split}_gt.json.gz`."""
    path = Path(path)
    obj = read_json(path)
    if not isinstance(obj, dict):
        raise EpisodeFormatError(path, None, "<root>", "expected an object keyed by episode id")
    out = {}
    for key, value in obj.items():
        if not isinstance(value, dict):
            raise EpisodeFormatError(path, key, "<entry>", "expected an object")
        locations = _typed(path, key, value, "locations", list, "a list")
        for i, p in enumerate(locations):
            _vector(path, key, f"locations[{i}]", p, 3)
        actions = _typed(path, key, value, "actions", list, "a list")
        if not all(isinstance(a, int) and a in ACTIONS for a in actions):
            raise EpisodeFormatError(path, key, "actions", f"expected action ids in {sorted(ACTIONS)}")
        forward_steps = _typed(path, key, value, "forward_steps", int, "an integer")
        out[key] = GroundTruth(locations, actions, forward_steps)
    return out


def write_ground_truth(path: str | Path, ground_truth: dict[str, GroundTruth]) -> Path:
    return write_json(path, {str(k): v.to_json() for k, v in ground_truth.items()})


# ---------------------------------------------------------------- validation

PlacementCheck = Callable[[Episode], list[tuple[str, str]]]
"""`episode -> [(field, problem)]` for a start or goal off its scene's walkable surface or a goal
the start cannot reach (`data.placement.ScenePlacement`); raises `ValueError` / `OSError` when the
episode's scene cannot be loaded."""
SAME_POSITION_TOLERANCE = 0.01
"""A goal closer than this to the start (metres) coincides with it."""


def scene_path_problem(scene_id: str) -> str | None:
    """Why `scene_id` is not a path below `data_dir/scenes/` (None when it is one).

    Relative, `/`-separated, without `..`, empty or absolute parts, so that the scene and the
    caches written beside it stay inside the data directory.
    """
    parts = scene_id.replace("\\", "/").split("/")
    if not scene_id.strip() or "\x00" in scene_id:
        return "empty scene path"
    if scene_id.startswith(("/", "\\", "~")) or ":" in parts[0]:
        return f"{scene_id!r} is absolute; expected a path relative to data_dir/scenes/"
    if any(part in ("", ".", "..") for part in parts):
        return f"{scene_id!r} has an empty, '.' or '..' part; expected a path below data_dir/scenes/"
    return None


def scene_file(scenes_dir: str | Path, scene_id: str) -> Path:
    """`scenes_dir / scene_id`; `ValueError` when `scene_id` would leave `scenes_dir`."""
    problem = scene_path_problem(scene_id)
    if problem is not None:
        raise ValueError(f"scene_id: {problem}")
    return Path(scenes_dir) / scene_id


def content_problems(episodes: list[Episode], vocab: Vocab, *, file: str | Path, split: str) -> list[EpisodeFormatError]:
    """Every problem of parsed episodes that the split file alone shows (empty list: none).

    Checks: unique episode ids; scene ids below the scenes folder (`scene_path_problem`); unit
    quaternions; goals present (with a reference path and `info.geodesic_distance`) outside the
    test split; goal radii > 0; `info.geodesic_distance` > 0; reference paths of at least two
    points (start and goal); goals apart from the start; 200 tokens within the vocabulary range.
    """
    problems: list[EpisodeFormatError] = []
    seen: set[int] = set()
    for ep in episodes:
        def bad(field_name: str, problem: str, ep: Episode = ep) -> None:
            problems.append(EpisodeFormatError(file, ep.episode_id, field_name, problem))

        if ep.episode_id in seen:
            bad("episode_id", "duplicate episode id (each id must appear once in a split)")
        seen.add(ep.episode_id)
        scene_problem = scene_path_problem(ep.scene_id)
        if scene_problem is not None:
            bad("scene_id", scene_problem)
        norm = math.sqrt(sum(q * q for q in ep.start_rotation))
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            bad("start_rotation", f"quaternion [x, y, z, w] has norm {norm:.4f}, expected 1")
        if split != TEST_SPLIT:
            if not ep.goals:
                bad("goals", f"missing: only the {TEST_SPLIT!r} split may omit goals")
            if not ep.reference_path:
                bad("reference_path", f"missing: only the {TEST_SPLIT!r} split may omit it")
            if "geodesic_distance" not in ep.info:
                bad("info.geodesic_distance", f"missing: only the {TEST_SPLIT!r} split may omit it")
        for i, goal in enumerate(ep.goals):
            if not goal.radius > 0:
                bad(f"goals[{i}].radius", f"{goal.radius!r}: the goal radius must be > 0 metres")
            gap = math.dist(goal.position, ep.start_position)
            if gap < SAME_POSITION_TOLERANCE:
                bad(f"goals[{i}].position", f"{goal.position} coincides with start_position ({gap:.3f} m apart)")
        if "geodesic_distance" in ep.info and not ep.info["geodesic_distance"] > 0:
            bad("info.geodesic_distance", f"{ep.info['geodesic_distance']!r}: must be > 0 metres")
        if len(ep.reference_path) == 1:
            bad("reference_path", "one point; a reference path runs from the start to the goal (>= 2 points)")
        tokens = ep.instruction.instruction_tokens
        if len(tokens) != MAX_INSTRUCTION_TOKENS:
            bad("instruction_tokens", f"{len(tokens)} tokens, VLN-CE pads to {MAX_INSTRUCTION_TOKENS}")
        out_of_range = sorted({t for t in tokens if not 0 <= t < len(vocab)})
        if out_of_range:
            bad("instruction_tokens", f"ids {out_of_range[:5]} outside the vocabulary range [0, {len(vocab)})")
    return problems


def validate(
    episodes: list[Episode],
    vocab: Vocab,
    *,
    file: str | Path,
    split: str,
    ground_truth: dict[str, GroundTruth] | None = None,
    scenes_dir: str | Path | None = None,
    placement: PlacementCheck | None = None,
) -> list[EpisodeFormatError]:
    """Every semantic problem of parsed episodes (empty list: valid).

    `content_problems`, plus: scene files exist (when `scenes_dir` is given); starts and goals on
    the walkable surface and goals reachable from the start (when `placement` is given; a scene
    that cannot be loaded is reported once, on its first episode); ground truth (when given)
    consistent with the episodes.
    """
    problems = content_problems(episodes, vocab, file=file, split=split)
    missing: dict[str, str | None] = {}
    unloadable: set[str] = set()
    for ep in episodes:
        if ep.scene_id not in missing:
            missing[ep.scene_id] = _missing_scene(ep.scene_id, scenes_dir)
        if missing[ep.scene_id] is not None:
            problems.append(EpisodeFormatError(file, ep.episode_id, "scene_id", missing[ep.scene_id]))
            continue
        if placement is None or ep.scene_id in unloadable or scene_path_problem(ep.scene_id) is not None:
            continue
        try:
            found = placement(ep)
        except (ValueError, OSError) as e:
            unloadable.add(ep.scene_id)
            problems.append(EpisodeFormatError(file, ep.episode_id, "scene_id", f"scene cannot be loaded ({e})"))
            continue
        problems.extend(EpisodeFormatError(file, ep.episode_id, name, problem) for name, problem in found)
    if ground_truth:
        problems.extend(_validate_ground_truth(ground_truth, {ep.episode_id for ep in episodes}, file))
    return problems


def _missing_scene(scene_id: str, scenes_dir: str | Path | None) -> str | None:
    """"scene file ... not found" when a safe `scene_id` has no file below `scenes_dir`."""
    if scenes_dir is None or scene_path_problem(scene_id) is not None:
        return None
    path = scene_file(scenes_dir, scene_id)
    return None if path.is_file() else f"scene file {path} not found"


def _validate_ground_truth(ground_truth: dict[str, GroundTruth], episode_ids: set[int], file) -> list[EpisodeFormatError]:
    problems = []
    known = {str(i) for i in episode_ids}
    for key, gt in ground_truth.items():
        if key not in known:
            problems.append(EpisodeFormatError(file, key, "<gt entry>", "ground truth for an episode id the split lacks"))
        if gt.forward_steps != gt.actions.count(1):
            problems.append(EpisodeFormatError(file, key, "forward_steps", f"{gt.forward_steps} but {gt.actions.count(1)} MOVE_FORWARD actions"))
        if len(gt.locations) != gt.forward_steps + 1:
            problems.append(EpisodeFormatError(file, key, "locations", f"{len(gt.locations)} locations, expected forward_steps + 1 = {gt.forward_steps + 1}"))
        if not gt.actions or gt.actions[-1] != 0:
            problems.append(EpisodeFormatError(file, key, "actions", "must end with STOP (0)"))
    return problems


# ---------------------------------------------------------------- splits


def split_paths(data_dir: str | Path, split: str) -> tuple[Path, Path]:
    """(`{split}.json.gz`, `{split}_gt.json.gz`) paths of a split below `data_dir`; `ValueError`
    when `split` is not a plain name (a path would leave `data_dir`)."""
    if not split or any(c in split for c in "/\\\x00") or split in (".", ".."):
        raise ValueError(f"split {split!r}: expected a split name such as val_unseen, not a path")
    folder = Path(data_dir) / split
    return folder / f"{split}.json.gz", folder / f"{split}_gt.json.gz"


def load_split(data_dir: str | Path, split: str, check: bool = True) -> Split:
    """Load `data_dir/{split}` (ground truth when present) and raise the first problem found.

    The problems the split file alone shows (`content_problems`: duplicate ids, scene paths that
    leave the data directory, impossible values, ...) are always refused; with `check`, so are
    missing scene files (when `data_dir/scenes` exists) and inconsistent ground truth (`validate`).
    """
    episodes_path, gt_path = split_paths(data_dir, split)
    if not episodes_path.is_file():
        raise FileNotFoundError(f"{episodes_path}: split file not found (expected data_dir/{split}/{split}.json.gz)")
    content = read_split_file(episodes_path)
    episodes, vocab = content.episodes, content.vocab
    ground_truth = read_ground_truth(gt_path) if gt_path.is_file() else {}
    scenes_dir = Path(data_dir) / "scenes"
    if check:
        problems = validate(
            episodes, vocab, file=episodes_path, split=split, ground_truth=ground_truth,
            scenes_dir=scenes_dir if scenes_dir.is_dir() else None,
        )
    else:
        problems = content_problems(episodes, vocab, file=episodes_path, split=split)
    raise_first(problems, episodes_path)
    return Split(split, episodes, vocab, ground_truth, scenes_dir, content.benchmark_version)


def raise_first(problems: list[EpisodeFormatError], file: str | Path) -> None:
    """Raise the first of `problems` (with how many more there are), if any."""
    if problems:
        first = problems[0]
        more = f" (and {len(problems) - 1} more; run `waypoint-vln data check {file}`)" if len(problems) > 1 else ""
        raise EpisodeFormatError(first.file, first.episode_id, first.field, first.problem + more)


def write_split(data_dir: str | Path, split: str, episodes: list[Episode], vocab: Vocab,
                ground_truth: dict[str, GroundTruth] | None = None,
                benchmark_version: str | None = None) -> tuple[Path, Path | None]:
    """Write `data_dir/{split}/{split}.json.gz` (+ `_gt.json.gz` when ground truth is given; the
    benchmark version, when given, goes into the split file)."""
    episodes_path, gt_path = split_paths(data_dir, split)
    write_episodes(episodes_path, episodes, vocab, benchmark_version)
    if ground_truth is None:
        return episodes_path, None
    return episodes_path, write_ground_truth(gt_path, ground_truth)


def spread_sample(episodes: Sequence, k: int) -> list:
    """`k` of `episodes` spread over their scenes, without randomness: the episodes grouped by
    scene (scenes in order of first appearance, each scene's episodes in their order) are cut into
    `k` equal stretches and the middle episode of each is taken. A scene with m of the n episodes
    gives m * k / n of them, rounded either way, so every scene with at least n / k episodes is in
    the sample. Returned in the order of `episodes`; all of them when k >= n; ValueError for k < 1."""
    if k < 1:
        raise ValueError(f"sample of {k} episodes: must be >= 1")
    by_scene: dict[str, list[int]] = {}
    for i, episode in enumerate(episodes):
        by_scene.setdefault(episode.scene_id, []).append(i)
    grouped = [i for indices in by_scene.values() for i in indices]
    n = len(grouped)
    chosen = set(grouped) if k >= n else {grouped[(2 * j + 1) * n // (2 * k)] for j in range(k)}
    return [e for i, e in enumerate(episodes) if i in chosen]
