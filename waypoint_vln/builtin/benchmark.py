"""The built-in benchmark: procedural houses -> VLN-CE split files with grounded instructions.

Layout written under `out_dir` (the same as VLN-CE, so every loader works on either):
- `scenes/procgen/<name>/<name>.glb` (+ `.json` annotations, + `.navgrid.npz` walkable grid);
- `{split}/{split}.json.gz` and `{split}/{split}_gt.json.gz` for train, val_seen, val_unseen;
- `test/test.json.gz` without goals, reference paths or `info` (like VLN-CE), and the withheld
  answers as the ordinary split `test_withheld/` (same episodes with goals, plus ground truth), so
  the test split can still be scored locally;
- `benchmark.json`: benchmark version, profile, seed, scene lists per split and counts.

Every split file carries `BENCHMARK_VERSION` under `data.episodes.BENCHMARK_VERSION_KEY`
(VLN-CE readers ignore the extra key); checkpoints record it, and `eval --checkpoint` refuses data
of another version.

Splits: train / val_seen share the training scenes (val_seen paths are new: neither end within
1 m of a train path's); val_unseen and test use scenes of their own. Per path: start and goal in
different rooms on one island, geodesic distance in [5, 20] m (target drawn from 5 + Exp(4 m)),
goal near a landmark when possible, random start heading, three instructions (three episodes
sharing `trajectory_id`), `reference_path` = points about 2 m of path apart along the
shortest path, ground truth from a greedy follower of the geodesic
distance field (VLN-CE actions, stops within 0.5 m of the goal). Scene k's house seed and path RNG come from
`waypoint_vln.seeding` (seed, 3, k) / (seed, 4, k), so the output is the same for a seed
whatever the number of workers.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage
from trimesh.ray.ray_pyembree import RayMeshIntersector

from waypoint_vln import seeding
from waypoint_vln.builtin.instructions import check_vocabulary, generate_instructions, resample_path
from waypoint_vln.builtin.layout import generate_house, storey_count
from waypoint_vln.data.episodes import (
    Episode,
    Goal,
    GroundTruth,
    Instruction,
    load_split,
    write_split,
)
from waypoint_vln.data.vocab import r2r_vocab
from waypoint_vln.fileio import write_json
from waypoint_vln.sim.agent import AgentState, heading_to_quaternion, move_forward
from waypoint_vln.sim.simulator import Simulator
from waypoint_vln.task import FORWARD_STEP_M, NUM_TURN_HEADINGS, SUCCESS_DISTANCE, TURN_STEP_RAD

BENCHMARK_VERSION = "5"
"""Version of the generator's output. Bump it (and add the new `tiny` digest to
tests/builtin/test_benchmark_version.py) with every change that changes any generated file for
some profile and seed: houses, paths, instructions, ground truth or the file layout."""
SPLITS = ("train", "val_seen", "val_unseen", "test")
WITHHELD_SPLIT = "test_withheld"
AUGMENTED_SPLIT = "train_aug"
"""`data augment`'s split: the train episodes plus new paths in the train scenes (`augment_benchmark`)."""
MIN_GEODESIC, MAX_GEODESIC = 5.0, 20.0
"""Geodesic start-goal distance range of an episode, metres."""
GEODESIC_SCALE = 4.0
"""Target geodesic distance = MIN_GEODESIC + Exp(GEODESIC_SCALE) (clipped), metres."""
REFERENCE_SPACING = 2.0
"""Target distance (metres of path) between consecutive reference-path points."""
INSTRUCTIONS_PER_PATH = 3
FOLLOWER_STOP_RADIUS = 0.5
"""The ground-truth follower stops when this close (metres, 3-D) to the goal (VLN-CE)."""
TURN_PENALTY = 0.02
"""Metres of geodesic distance one 15 deg turn is worth to the follower (prefers straight on)."""
MAX_FOLLOWER_STEPS = 500
NEW_PATH_DISTANCE = 1.0
"""A val_seen path is new when its start or goal is farther than this (m) from every train path's."""
TRIES_PER_PATH = 40
TWO_STOREY_EVERY = 3
"""Scene i of a split (0-based, in scene order) is a two-storey house when i % TWO_STOREY_EVERY
== 1, so each split has a third of its houses with two storeys (R2R's Matterport3D houses have
one to four floors)."""
HOUSE_SEED_CANDIDATES = 64
"""Seeds drawn per scene until one gives a house of the wanted number of storeys."""
CROSS_FLOOR_PROBABILITY = 0.25
"""In a scene of several storeys, the chance that a path attempt draws its start on another
storey than its goal (start and goal more than STOREY_APART metres apart in height); the other
attempts keep both within STOREY_APART."""
STOREY_APART = 1.5
"""Metres of height between start and goal that put them on different storeys (R2R's measure)."""


def on_different_storeys(episode) -> bool:
    """Whether the start and goal of `episode` (any object with `start_position` and
    `goal_position`, metres, y up) are more than `STOREY_APART` apart in height."""
    return abs(float(episode.goal_position[1]) - float(episode.start_position[1])) > STOREY_APART
ON_FLOOR = 0.1
"""A path starts and ends within this many metres (height) of its storey's median floor height
(a rug, not a step of the stairs)."""


@dataclass(frozen=True)
class Profile:
    """Benchmark size: scenes per split and paths per scene (each path gives 3 episodes)."""

    name: str
    train_scenes: int
    val_unseen_scenes: int
    test_scenes: int
    train_paths: int
    """Paths per training scene."""
    val_seen_paths: int
    """Paths over all training scenes together (spread as evenly as possible)."""
    val_unseen_paths: int
    """Paths per val_unseen scene."""
    test_paths: int
    """Paths per test scene."""

    @property
    def scene_count(self) -> int:
        return self.train_scenes + self.val_unseen_scenes + self.test_scenes

    def scene_split(self, k: int) -> str:
        """The split whose scenes include scene index k (train, val_unseen or test)."""
        if k < self.train_scenes:
            return "train"
        return "val_unseen" if k < self.train_scenes + self.val_unseen_scenes else "test"

    def storeys_for(self, k: int) -> int:
        """Storeys (1 or 2) of scene k's house: 2 for every TWO_STOREY_EVERY-th scene of its split."""
        start = {"train": 0, "val_unseen": self.train_scenes,
                 "test": self.train_scenes + self.val_unseen_scenes}[self.scene_split(k)]
        return 2 if (k - start) % TWO_STOREY_EVERY == 1 else 1

    def paths_for(self, k: int) -> dict[str, int]:
        """{split: number of paths} to sample in scene k."""
        split = self.scene_split(k)
        if split == "train":
            base, extra = divmod(self.val_seen_paths, self.train_scenes)
            return {"train": self.train_paths, "val_seen": base + (k < extra)}
        return {split: self.val_unseen_paths if split == "val_unseen" else self.test_paths}


PROFILES = {
    "tiny": Profile("tiny", train_scenes=2, val_unseen_scenes=1, test_scenes=1,
                    train_paths=4, val_seen_paths=2, val_unseen_paths=3, test_paths=3),
    "standard": Profile("standard", train_scenes=61, val_unseen_scenes=11, test_scenes=18,
                        train_paths=59, val_seen_paths=267, val_unseen_paths=55, test_paths=63),
}
"""`standard` mirrors VLN-CE R2R: 61 / 11 / 18 scenes, about 10.6k / 800 / 1.8k / 3.4k instructions."""


class BenchmarkError(ValueError):
    """The benchmark cannot be generated as asked (the message says why and what to change)."""


@dataclass
class PathRecord:
    """One sampled path with everything its three episodes need (plain lists, picklable)."""

    start: list[float]
    heading: float
    goal: list[float]
    geodesic: float
    reference_path: list[list[float]]
    instructions: list[str]
    locations: list[list[float]]
    actions: list[int]


# ---------------------------------------------------------------- per-scene work


def house_seed(seed: int, k: int, storeys: int) -> int:
    """The `generate_house` seed of scene k: the first of HOUSE_SEED_CANDIDATES seeds from the
    seed tree whose house has `storeys` storeys (the first seed if none has)."""
    candidates = seeding.seed_sequence(seed, seeding.DataStream.HOUSE, k).generate_state(HOUSE_SEED_CANDIDATES)
    return int(next((c for c in candidates if storey_count(int(c)) == storeys), candidates[0]))


def scene_id_of(name: str) -> str:
    return f"procgen/{name}/{name}.glb"


def _room_raster(scene, grid) -> np.ndarray:
    """int32[grid.shape] room id of each grid cell (every level of the stacked grid), as
    `Scene.room_at`: the room containing the cell centre with the highest floor at most 0.5 m
    above the cell's floor (the level's median floor height where the cell has none); -1
    outside every room."""
    from matplotlib.path import Path as PolygonPath  # lazy: matplotlib costs ~0.4 s to import

    rows, cols = np.indices(grid.shape)
    points = grid.cell_to_world(rows.ravel(), cols.ravel())
    heights = grid.level_heights[grid.level_of(rows.ravel())]
    y = np.where(np.isfinite(points[:, 1]), points[:, 1], np.nan_to_num(heights))
    out = np.full(len(points), -1, dtype=np.int32)
    for room in sorted(scene.rooms, key=lambda r: r.floor_y):  # higher floors overwrite lower ones
        out[PolygonPath(room.polygon).contains_points(points[:, [0, 2]]) & (room.floor_y <= y + 0.5)] = room.id
    return out.reshape(grid.shape)


def _landmark_cells(scene, grid) -> np.ndarray:
    """Flat indices of walkable cells within 1 m of some object's footprint (goal candidates),
    on the level of the object's base."""
    near = np.zeros(grid.shape, dtype=bool)
    for obj in scene.objects:
        r0, c0 = grid.world_to_cell(obj.bbox_min)
        r1, c1 = grid.world_to_cell([obj.bbox_max[0], obj.bbox_min[1], obj.bbox_max[2]])
        start = int(grid.level_of(r0)) * grid.level_rows  # the first row of the base's level
        r0, r1 = r0 % grid.level_rows, r1 % grid.level_rows
        near[start + r0:start + r1 + 1, max(c0, 0):max(c1 + 1, 0)] = True
    per_level = near.reshape(grid.levels, grid.level_rows, -1)
    within = np.zeros((3, 3, 3), dtype=bool)
    within[1] = ndimage.generate_binary_structure(2, 1)  # grow on each level, never across
    near = ndimage.binary_dilation(per_level, structure=within, iterations=int(round(0.9 / grid.cell)))
    return np.flatnonzero(near.reshape(grid.shape) & grid.walkable)


def make_visibility(mesh) -> Callable[[np.ndarray, object], bool]:
    """Line-of-sight test by ray casting (Embree): an object is visible from an eye point when
    the first surface hit toward its box centre is not nearer than the box itself."""
    caster = RayMeshIntersector(mesh)

    def visible(eye: np.ndarray, obj) -> bool:
        target = obj.center
        direction = target - eye
        dist = float(np.linalg.norm(direction))
        if dist < 1e-6:
            return True
        direction = direction / dist
        with np.errstate(divide="ignore", invalid="ignore"):
            t0 = (obj.bbox_min - eye) / direction
            t1 = (obj.bbox_max - eye) / direction
        entry = float(np.nanmax(np.minimum(t0, t1)))
        _, _, hits = caster.intersects_id(eye[None], direction[None], multiple_hits=False, return_locations=True)
        if len(hits) == 0:
            return True
        return float(np.linalg.norm(hits[0] - eye)) >= max(0.0, entry) - 0.05

    return visible


def reference_points(path: np.ndarray) -> list[list[float]]:
    """round(length / REFERENCE_SPACING) + 1 points (at least 2) at equal arc length along the
    path, start and goal included (like R2R's viewpoints, the legs may cut corners)."""
    dense, s = resample_path(path, 0.05)
    legs = max(1, round(float(s[-1]) / REFERENCE_SPACING))
    index = np.searchsorted(s, np.linspace(0.0, s[-1], legs + 1))
    return [[float(v) for v in dense[min(i, len(dense) - 1)]] for i in index]


def follow_path(grid, field: np.ndarray, start: np.ndarray, heading: float,
                goal: np.ndarray) -> tuple[list[list[float]], list[int]] | None:
    """Greedy VLN-CE follower of a geodesic distance field (metres to the goal, per grid cell):
    of the 24 headings reachable by 15 deg turns, take the one whose free 0.25 m step lands on
    the lowest field value (+ TURN_PENALTY per turn), turn there the short way, step; STOP within
    FOLLOWER_STOP_RADIUS of the goal (3-D distance, so a goal on the storey above is no stop). Returns (locations at the start and after
    every forward step, actions), or None when it does not arrive within MAX_FOLLOWER_STEPS."""
    turns = np.arange(NUM_TURN_HEADINGS)
    turn_count = np.minimum(turns, NUM_TURN_HEADINGS - turns)
    fractions = np.array([0.5, 1.0])[:, None, None]
    state = AgentState(start, heading)
    locations = [[float(v) for v in state.position]]
    actions: list[int] = []
    while len(actions) < MAX_FOLLOWER_STEPS:
        here = state.position
        if np.linalg.norm(here - goal) < FOLLOWER_STOP_RADIUS:
            actions.append(0)
            return locations, actions
        headings = state.heading + turns * TURN_STEP_RAD
        step = np.stack([-np.sin(headings), np.zeros(NUM_TURN_HEADINGS), -np.cos(headings)], 1) * FORWARD_STEP_M
        probe_rows, probe_cols = grid.world_to_cell(here + fractions * step)
        free = grid.is_navigable_cell(probe_rows, probe_cols).all(axis=0)
        rows, cols = probe_rows[-1], probe_cols[-1]
        inside = (rows >= 0) & (rows < field.shape[0]) & (cols >= 0) & (cols < field.shape[1])
        value = np.full(NUM_TURN_HEADINGS, np.inf)
        value[inside] = field[rows[inside], cols[inside]]
        cost = np.where(free, value + TURN_PENALTY * turn_count, np.inf)
        best = int(np.argmin(cost))
        if not np.isfinite(cost[best]):
            return None
        half = NUM_TURN_HEADINGS // 2
        actions.extend([2] * best if best <= half else [3] * (NUM_TURN_HEADINGS - best))
        state, _ = move_forward(grid, AgentState(here, headings[best]), FORWARD_STEP_M, allow_sliding=True)
        actions.append(1)
        locations.append([float(v) for v in state.position])
    return None


def _endpoint_cells(grid) -> np.ndarray:
    """bool[rows * cols]: cells where a path may start or end: on a storey's floor, within
    ON_FLOOR metres of its level's median floor height (not on the steps between storeys)."""
    rows = np.arange(grid.shape[0]).repeat(grid.shape[1])
    with np.errstate(invalid="ignore"):
        return np.abs(grid.floor_y.ravel() - grid.level_heights[grid.level_of(rows)]) <= ON_FLOOR


def _sample_path(scene, sim, rooms: np.ndarray, landmark_cells: np.ndarray, ends: np.ndarray, rng, visible,
                 avoid: list[tuple[np.ndarray, np.ndarray]]) -> PathRecord | None:
    """One attempt at a path in the largest island between two `ends` cells (None when this
    attempt fails)."""
    grid = sim.grid
    island = grid.largest_island
    near_landmark = landmark_cells[(grid.islands.ravel()[landmark_cells] == island) & ends[landmark_cells]]
    if len(near_landmark) and rng.random() < 0.85:
        goal_cell = int(near_landmark[rng.integers(len(near_landmark))])
    else:
        cells = np.flatnonzero((grid.islands.ravel() == island) & ends)
        goal_cell = int(cells[rng.integers(len(cells))])
    goal_room = int(rooms.ravel()[goal_cell])
    if goal_room < 0:
        return None
    goal = grid.cell_to_world(*np.unravel_index(goal_cell, grid.shape))
    field = sim.geodesic.distance_field(goal).ravel()
    target = min(MIN_GEODESIC + rng.exponential(GEODESIC_SCALE), MAX_GEODESIC)
    ok = (field >= MIN_GEODESIC) & (field <= MAX_GEODESIC) & (rooms.ravel() >= 0) & (rooms.ravel() != goal_room) & ends
    if grid.levels > 1:
        with np.errstate(invalid="ignore"):
            apart = np.abs(grid.floor_y.ravel() - goal[1]) > STOREY_APART
        ok &= apart if rng.random() < CROSS_FLOOR_PROBABILITY else ~apart
    candidates = np.flatnonzero(ok & (np.abs(field - target) < 0.5))
    if len(candidates) == 0:
        candidates = np.flatnonzero(ok)
    if len(candidates) == 0:
        return None
    start = grid.cell_to_world(*np.unravel_index(int(candidates[rng.integers(len(candidates))]), grid.shape))
    for a, b in avoid:
        if np.linalg.norm(a - start) < NEW_PATH_DISTANCE and np.linalg.norm(b - goal) < NEW_PATH_DISTANCE:
            return None
    geodesic = float(sim.geodesic_distance(start, goal))
    if not MIN_GEODESIC <= geodesic <= MAX_GEODESIC:
        return None
    path = sim.shortest_path(start, goal)
    if len(path) < 2:
        return None
    heading = float(rng.uniform(-math.pi, math.pi))
    def room_of(points: np.ndarray) -> np.ndarray:
        r, c = grid.world_to_cell(points)
        inside = (r >= 0) & (r < grid.shape[0]) & (c >= 0) & (c < grid.shape[1])
        return np.where(inside, rooms[np.clip(r, 0, grid.shape[0] - 1), np.clip(c, 0, grid.shape[1] - 1)], -1)

    texts = generate_instructions(scene, path, heading, rng, count=INSTRUCTIONS_PER_PATH, is_visible=visible, room_of=room_of)
    if texts is None:
        return None
    followed = follow_path(grid, sim.geodesic.distance_field(goal), start, heading, goal)
    if followed is None:
        return None
    locations, actions = followed
    return PathRecord([float(v) for v in start], heading, [float(v) for v in goal], geodesic,
                      reference_points(path), texts, locations, actions)


class _PathSampler:
    """What `_sample_path` needs of one saved scene (its simulator, room raster, landmark and
    endpoint cells, visibility test), built once per scene."""

    def __init__(self, scene_file: Path):
        self.sim = Simulator.from_scene_file(scene_file)
        self.scene = self.sim.scene
        self.rooms = _room_raster(self.scene, self.sim.grid)
        self.landmarks = _landmark_cells(self.scene, self.sim.grid)
        self.ends = _endpoint_cells(self.sim.grid)
        self.visible = make_visibility(self.scene.mesh)

    def sample(self, wanted: int, rng, avoid: list[tuple[np.ndarray, np.ndarray]]) -> list[PathRecord]:
        """Up to `wanted` paths in TRIES_PER_PATH attempts per path; `avoid`: (start, goal) pairs a
        new path must not repeat (both ends within NEW_PATH_DISTANCE)."""
        records: list[PathRecord] = []
        for _ in range(wanted * TRIES_PER_PATH):
            if len(records) == wanted:
                break
            record = _sample_path(self.scene, self.sim, self.rooms, self.landmarks, self.ends, rng, self.visible, avoid)
            if record is not None:
                records.append(record)
        return records


def generate_scene(out_dir: str, seed: int, k: int, counts: dict[str, int],
                   storeys: int) -> tuple[int, str, dict[str, list[PathRecord]]]:
    """Build scene k (a house of `storeys` storeys), save it under `out_dir/scenes`, and sample
    its paths: (k, scene_id, {split: paths}).

    A scene that yields fewer paths than asked within TRIES_PER_PATH attempts per path returns
    what it found; `generate_benchmark` reports the shortfall."""
    scene = generate_house(house_seed(seed, k, storeys))
    missing = check_vocabulary(scene)
    if missing:
        raise BenchmarkError(f"scene {scene.name}: words {missing} are not in the R2R vocabulary; "
                             "the instruction generator can only use R2R words")
    scene_id = scene_id_of(scene.name)
    path = Path(out_dir) / "scenes" / scene_id
    scene.save(path)
    sampler = _PathSampler(path)
    rng = seeding.rng(seed, seeding.DataStream.SCENE_PATHS, k)
    out: dict[str, list[PathRecord]] = {}
    taken: list[tuple[np.ndarray, np.ndarray]] = []
    for split, wanted in counts.items():
        out[split] = sampler.sample(wanted, rng, taken if split == "val_seen" else [])
        taken.extend((np.array(r.start), np.array(r.goal)) for r in out[split])
    return k, scene_id, out


def _generate_scene_star(args) -> tuple[int, str, dict[str, list[PathRecord]]]:
    return generate_scene(*args)


# ---------------------------------------------------------------- assembly


def _episodes(split: str, scene_paths: list[tuple[str, list[PathRecord]]], next_trajectory: int,
              with_goals: bool, first_episode_id: int = 1) -> tuple[list[Episode], dict[str, GroundTruth], int]:
    """The episodes of `scene_paths` (three per path, ids from `first_episode_id`, trajectory ids
    from `next_trajectory`), their ground truth, and the next free trajectory id."""
    vocab = r2r_vocab()
    episodes: list[Episode] = []
    ground_truth: dict[str, GroundTruth] = {}
    for scene_id, records in scene_paths:
        for record in records:
            for text in record.instructions:
                ep = Episode(
                    episode_id=first_episode_id + len(episodes),
                    trajectory_id=next_trajectory,
                    scene_id=scene_id,
                    start_position=list(record.start),
                    start_rotation=heading_to_quaternion(record.heading),
                    instruction=Instruction(text, vocab.encode(text)),
                )
                if with_goals:
                    ep.goals = [Goal(list(record.goal), SUCCESS_DISTANCE)]
                    ep.reference_path = record.reference_path
                    ep.info = {"geodesic_distance": record.geodesic}
                episodes.append(ep)
                ground_truth[str(ep.episode_id)] = GroundTruth(record.locations, record.actions, record.actions.count(1))
            next_trajectory += 1
    return episodes, ground_truth, next_trajectory


def _per_scene(work: Callable, jobs: list[tuple], workers: int, progress: Callable[[int, int], None] | None) -> list:
    """`work(job)` for every job (a scene), in `workers` forked processes when > 1, sorted by
    the scene index each result starts with; `progress(done, total)` after every scene."""
    results = []
    if workers <= 1:
        for i, job in enumerate(jobs):
            results.append(work(job))
            if progress:
                progress(i + 1, len(jobs))
    else:
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            for i, result in enumerate(pool.imap_unordered(work, jobs)):
                results.append(result)
                if progress:
                    progress(i + 1, len(jobs))
    return sorted(results, key=lambda r: r[0])


def generate_benchmark(out_dir: str | Path, profile: str | Profile = "tiny", seed: int = 0, workers: int = 2,
                       progress: Callable[[int, int], None] | None = None) -> dict:
    """Generate the benchmark into `out_dir` (see the module docstring); returns the summary
    written to `out_dir/benchmark.json` (`benchmark_version`, `profile`, `seed`, and per split:
    scene ids, episodes, paths and `paths_short`,
    the paths the profile asked for but the scenes did not yield). `progress(done, total)` is
    called after every scene."""
    profile = PROFILES[profile] if isinstance(profile, str) else profile
    out_dir = Path(out_dir)
    started = time.perf_counter()
    jobs = [(str(out_dir), seed, k, profile.paths_for(k), profile.storeys_for(k)) for k in range(profile.scene_count)]
    results = _per_scene(_generate_scene_star, jobs, workers, progress)
    vocab = r2r_vocab()
    summary: dict = {"benchmark_version": BENCHMARK_VERSION, "profile": asdict(profile), "seed": seed, "splits": {}}
    trajectory = 1
    for split in SPLITS:
        scene_paths = [(scene_id, paths[split]) for _, scene_id, paths in results if split in paths]
        episodes, gt, trajectory_after = _episodes(split, scene_paths, trajectory, with_goals=split != "test")
        if split == "test":
            write_split(out_dir, split, episodes, vocab, benchmark_version=BENCHMARK_VERSION)
            withheld, withheld_gt, _ = _episodes(split, scene_paths, trajectory, with_goals=True)
            write_split(out_dir, WITHHELD_SPLIT, withheld, vocab, withheld_gt, BENCHMARK_VERSION)
        else:
            write_split(out_dir, split, episodes, vocab, gt, BENCHMARK_VERSION)
        trajectory = trajectory_after
        wanted = sum(profile.paths_for(k).get(split, 0) for k in range(profile.scene_count))
        found = sum(len(p) for _, p in scene_paths)
        summary["splits"][split] = {"scenes": [s for s, _ in scene_paths], "episodes": len(episodes),
                                    "paths": found, "paths_short": wanted - found}
    summary["seconds"] = time.perf_counter() - started
    write_json(out_dir / "benchmark.json", summary, indent=1)
    return summary


# ---------------------------------------------------------------- augmentation


def augment_scene(data_dir: str, seed: int, k: int, scene_id: str, wanted: int,
                  avoid: list[tuple[list[float], list[float]]]) -> tuple[int, str, list[PathRecord]]:
    """`wanted` new paths in the saved train scene `scene_id` (index k of the train split's
    scenes), none repeating a (start, goal) pair of `avoid`: (k, scene_id, paths)."""
    sampler = _PathSampler(Path(data_dir) / "scenes" / scene_id)
    rng = seeding.rng(seed, seeding.DataStream.AUGMENT_PATHS, k)
    return k, scene_id, sampler.sample(wanted, rng, [(np.array(a), np.array(b)) for a, b in avoid])


def _augment_scene_star(args) -> tuple[int, str, list[PathRecord]]:
    return augment_scene(*args)


def augment_benchmark(data_dir: str | Path, paths_per_scene: int, seed: int = 0, workers: int = 2,
                      progress: Callable[[int, int], None] | None = None) -> dict:
    """Write the split AUGMENTED_SPLIT of a generated benchmark: every `train` episode, then
    `paths_per_scene` new paths per train scene (three episodes each, sampled like the train
    paths from the stream (seed, DataStream.AUGMENT_PATHS, k) of train scene k), none within
    NEW_PATH_DISTANCE at both ends of a train or val_seen path, so val_seen stays new paths in
    seen houses. The val and test splits and the benchmark version are unchanged: an agent
    trained on it is evaluated on the same benchmark. Episode and trajectory ids continue after
    every split's. Returns the summary written to `data_dir/AUGMENTED_SPLIT/augmentation.json`.
    Raises BenchmarkError when `data_dir` is no built-in benchmark of this version."""
    data_dir = Path(data_dir)
    if paths_per_scene < 1:
        raise BenchmarkError(f"augmentation: paths per scene must be >= 1, got {paths_per_scene}")
    info_path = data_dir / "benchmark.json"
    try:
        info = json.loads(info_path.read_text())
        train_scenes = list(info["splits"]["train"]["scenes"])
        version = str(info["benchmark_version"])
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise BenchmarkError(f"{info_path}: not the summary of a built-in benchmark ({e}); "
                             f"generate one with `waypoint-vln data generate`") from e
    if version != BENCHMARK_VERSION:
        raise BenchmarkError(f"{info_path}: benchmark version {version}, this generator writes {BENCHMARK_VERSION}; "
                             f"regenerate the benchmark first")
    started = time.perf_counter()
    splits = {name: load_split(data_dir, name, check=False) for name in ("train", "val_seen", "val_unseen", WITHHELD_SPLIT)}
    avoid: dict[str, list] = {scene: [] for scene in train_scenes}
    for name in ("train", "val_seen"):
        for episode in splits[name].episodes:
            if episode.scene_id in avoid and episode.goals:
                avoid[episode.scene_id].append((list(episode.start_position), list(episode.goals[0].position)))
    jobs = [(str(data_dir), seed, k, scene, paths_per_scene, avoid[scene]) for k, scene in enumerate(train_scenes)]
    results = _per_scene(_augment_scene_star, jobs, workers, progress)
    train = splits["train"]
    every = [e for split in splits.values() for e in split.episodes]
    new_episodes, new_gt, _ = _episodes(AUGMENTED_SPLIT, [(scene, records) for _, scene, records in results],
                                        max(e.trajectory_id for e in every) + 1, with_goals=True,
                                        first_episode_id=max(e.episode_id for e in every) + 1)
    write_split(data_dir, AUGMENTED_SPLIT, train.episodes + new_episodes, r2r_vocab(),
                {**train.ground_truth, **new_gt}, BENCHMARK_VERSION)
    found = sum(len(records) for _, _, records in results)
    summary = {"benchmark_version": BENCHMARK_VERSION, "seed": seed, "paths_per_scene": paths_per_scene,
               "train_episodes": len(train.episodes), "new_paths": found, "new_episodes": len(new_episodes),
               "episodes": len(train.episodes) + len(new_episodes),
               "paths_short": paths_per_scene * len(train_scenes) - found, "seconds": time.perf_counter() - started}
    write_json(data_dir / AUGMENTED_SPLIT / "augmentation.json", summary, indent=1)
    return summary
