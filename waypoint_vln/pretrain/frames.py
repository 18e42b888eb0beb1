"""Labelled frames for encoder pretraining and probing: renders of a benchmark's scenes at random
poses, each frame with the labels the scene annotations and ray casts give for free.

Scenes: `train_scene_ids(data_dir)` is the only source of pretraining scenes: the scene ids of
the `train` split's episodes. It refuses a benchmark whose train scenes also hold episodes of an
unseen split (`HELD_OUT_SPLITS`: val_unseen, test, test_withheld), so pretraining never renders a
house the agents are evaluated in unseen. (val_seen shares the train scenes by design, as in R2R.)
`split_scene_ids(data_dir, split)` gives any split's scenes (the probes read val_unseen's).

Labels of frame i of a panorama (frame i looks along heading + i * 30 deg; `sim.render`):
- `room`: index (in `LabelVocab.rooms`) of the room type at the surface the frame's optical
  axis hits, taken `ROOM_BACKOFF` m in front of the hit (so a wall belongs to the room seen),
  -1 when that point lies in no room;
- `objects` / `colors`: multi-hot over `LabelVocab.categories` / `.colors` of the objects whose
  box (grown by `OBJECT_MARGIN` m) holds the hit point of at least one of a `label_rays` x
  `label_rays` grid of the frame's rays (the object is seen, not merely in the frustum);
- `door`: 1 when the point `DOOR_PROBE_HEIGHT` m above some doorway's centre lies inside the
  frame's field of view and the ray toward it hits nothing nearer (an open doorway in view);
- `clearance`: free distance (m, clipped to `CLEARANCE_MAX`, divided by it) along
  `CLEARANCE_ANGLES_DEG` around the frame's axis, cast horizontally `CLEARANCE_HEIGHT` m above
  the floor: how far the agent could walk that way (what a waypoint predictor needs).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from waypoint_vln import seeding
from waypoint_vln.data.episodes import load_split, scene_file, split_paths
from waypoint_vln.fileio import DataFileError
from waypoint_vln.geometry import FRAME_SPACING_DEG, NUM_FRAMES
from waypoint_vln.progress import ProgressBar
from waypoint_vln.sim.render import camera_directions
from waypoint_vln.sim.scene import Scene
from waypoint_vln.sim.simulator import SimConfig, Simulator

HELD_OUT_SPLITS = ("val_unseen", "test", "test_withheld")
"""Splits whose scenes pretraining must never render."""
ROOM_BACKOFF = 0.1
"""Metres back from the optical-axis hit toward the camera where the room is looked up."""
OBJECT_MARGIN = 0.03
"""Metres an object's box is grown by when testing whether a ray hit lies on it."""
DOOR_PROBE_HEIGHT = 1.0
"""Metres above a doorway's floor centre of the point tested for `door` (inside every opening)."""
CLEARANCE_HEIGHT = 0.3
"""Metres above the floor of the horizontal clearance rays (below furniture tops, above the floor)."""
CLEARANCE_MAX = 5.0
"""Metres; clearance beyond this reads 1.0."""
CLEARANCE_ANGLES_DEG = (-30.0, -15.0, 0.0, 15.0, 30.0)
"""Clearance directions relative to the frame's optical axis (positive = counter-clockwise)."""
_MISS = 1e30


class PretrainDataError(DataFileError):
    """The benchmark cannot give pretraining frames (held-out scene in train, no scenes); names the file."""


def split_scene_ids(data_dir: str | Path, split: str) -> list[str]:
    """Sorted unique scene ids of `split`'s episodes ([] when the split has no file)."""
    if not split_paths(data_dir, split)[0].is_file():
        return []
    return sorted({ep.scene_id for ep in load_split(data_dir, split, check=False).episodes})


def train_scene_ids(data_dir: str | Path) -> list[str]:
    """The pretraining scenes: the train split's, refused when one also serves a held-out split."""
    scenes = split_scene_ids(data_dir, "train")
    if not scenes:
        raise PretrainDataError(f"{split_paths(data_dir, 'train')[0]}: no train episodes, so no scenes to pretrain on")
    for split in HELD_OUT_SPLITS:
        shared = sorted(set(scenes) & set(split_scene_ids(data_dir, split)))
        if shared:
            raise PretrainDataError(f"{split_paths(data_dir, split)[0]}: scene {shared[0]} (and {len(shared) - 1} more) "
                                    f"is also a train scene; pretraining must not see {split} scenes")
    return scenes


def scenes_digest(scene_ids: list[str]) -> str:
    """sha256 (hex, first 16) of the sorted scene id list: the scene identity in weight sidecars."""
    return hashlib.sha256("\n".join(sorted(scene_ids)).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class LabelVocab:
    """The label names (sorted) of the pretraining heads: room types, object categories, colours."""

    rooms: tuple[str, ...]
    categories: tuple[str, ...]
    colors: tuple[str, ...]

    @classmethod
    def of_scenes(cls, scenes) -> LabelVocab:
        return cls(tuple(sorted({r.type for s in scenes for r in s.rooms})),
                   tuple(sorted({o.category for s in scenes for o in s.objects})),
                   tuple(sorted({o.color for s in scenes for o in s.objects})))

    @classmethod
    def from_dict(cls, values: dict) -> LabelVocab:
        return cls(*(tuple(values[k]) for k in ("rooms", "categories", "colors")))

    def to_dict(self) -> dict:
        return {"rooms": list(self.rooms), "categories": list(self.categories), "colors": list(self.colors)}


@dataclass
class FrameSet:
    """N labelled frames: `rgb` uint8[N, H, W, 3], `depth` float16[N, H', W', 1] in [0, 1],
    `room` int64[N] (-1 = none), `objects` float32[N, C], `colors` float32[N, K], `door`
    float32[N], `clearance` float32[N, len(CLEARANCE_ANGLES_DEG)], `scene` int64[N] (index in
    `scene_ids`)."""

    rgb: np.ndarray
    depth: np.ndarray
    room: np.ndarray
    objects: np.ndarray
    colors: np.ndarray
    door: np.ndarray
    clearance: np.ndarray
    scene: np.ndarray
    scene_ids: list[str]

    def __len__(self) -> int:
        return int(self.rgb.shape[0])


def _centre_directions(hfov_deg: float, heading: float) -> np.ndarray:
    """float32[12, 3] unit optical axes of the 12 frames at `heading`."""
    return camera_directions((1, 1), hfov_deg, heading)


class _Labeller:
    """Casts the label rays of one scene through its renderer's Embree scene."""

    def __init__(self, sim: Simulator, vocab: LabelVocab, label_rays: int):
        self.sim, self.renderer, self.scene = sim, sim.renderer, sim.scene
        self.label_rays = label_rays
        self.room_types = np.array([vocab.rooms.index(r.type) if r.type in vocab.rooms else -1 for r in self.scene.rooms])
        lo = np.array([o.bbox_min for o in self.scene.objects]).reshape(-1, 3) - OBJECT_MARGIN
        hi = np.array([o.bbox_max for o in self.scene.objects]).reshape(-1, 3) + OBJECT_MARGIN
        self.boxes = lo, hi
        self.object_category = np.array([vocab.categories.index(o.category) if o.category in vocab.categories else -1
                                         for o in self.scene.objects], dtype=np.int64)
        self.object_color = np.array([vocab.colors.index(o.color) if o.color in vocab.colors else -1
                                      for o in self.scene.objects], dtype=np.int64)
        self.vocab = vocab
        self.half_fov = math.radians(sim.config.hfov_deg) / 2

    def _cast(self, origin: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """Distance along each direction (in units of its length) to the first hit; inf on a miss."""
        origins = np.ascontiguousarray(np.broadcast_to(origin.astype(np.float32), directions.shape))
        t = self.renderer.embree.run(origins, np.ascontiguousarray(directions, np.float32), query="DISTANCE").astype(np.float64)
        t[t > _MISS] = np.inf
        return t

    def labels(self, position: np.ndarray, heading: float) -> dict[str, np.ndarray]:
        origin = self.renderer.camera_origin(position).astype(np.float64)
        hfov = self.sim.config.hfov_deg
        # room type under each frame's centre
        axes = _centre_directions(hfov, heading).astype(np.float64)
        t = self._cast(origin, axes)
        room = np.full(NUM_FRAMES, -1, np.int64)
        for i in np.flatnonzero(np.isfinite(t)):
            p = origin + max(t[i] - ROOM_BACKOFF, 0.0) * axes[i]
            hit = self.scene.room_at(p[0], p[2], float(position[1]))
            if hit is not None:
                room[i] = self.room_types[[r.id for r in self.scene.rooms].index(hit.id)]
        # objects and colours seen by the label ray grid
        g = self.label_rays
        dirs = camera_directions((g, g), hfov, heading).astype(np.float64)
        t = self._cast(origin, dirs)
        points = (origin + np.where(np.isfinite(t), t, 0.0)[:, None] * dirs).reshape(NUM_FRAMES, g * g, 3)
        seen_rays = np.isfinite(t).reshape(NUM_FRAMES, g * g)
        objects = np.zeros((NUM_FRAMES, len(self.vocab.categories)), np.float32)
        colors = np.zeros((NUM_FRAMES, len(self.vocab.colors)), np.float32)
        lo, hi = self.boxes
        for k in range(len(lo)):
            inside = np.all((points >= lo[k]) & (points <= hi[k]), axis=2) & seen_rays
            frames = np.flatnonzero(inside.any(axis=1))
            if self.object_category[k] >= 0:
                objects[frames, self.object_category[k]] = 1.0
            if self.object_color[k] >= 0:
                colors[frames, self.object_color[k]] = 1.0
        return {"room": room, "objects": objects, "colors": colors,
                "door": self._doors(origin, heading), "clearance": self._clearance(position, heading)}

    def _doors(self, origin: np.ndarray, heading: float) -> np.ndarray:
        door = np.zeros(NUM_FRAMES, np.float32)
        frame_angles = heading + np.radians(FRAME_SPACING_DEG) * np.arange(NUM_FRAMES)
        for d in self.scene.doors:
            target = d.center + np.array([0.0, DOOR_PROBE_HEIGHT, 0.0])
            v = target - origin
            dist = float(np.linalg.norm(v))
            if dist < 1e-6 or self._cast(origin, (v / dist)[None])[0] < dist - 0.05:
                continue
            # heading of v: forward at heading 0 is -z, counter-clockwise seen from above
            yaw = math.atan2(-v[0], -v[2])
            horizontal = math.hypot(v[0], v[2])
            rel = (yaw - frame_angles + math.pi) % (2 * math.pi) - math.pi
            in_view = np.abs(rel) < self.half_fov
            # vertical: inside the frame's square field of view (tan of the elevation over the
            # distance along the frame's axis)
            along = horizontal * np.cos(rel)
            with np.errstate(divide="ignore", invalid="ignore"):
                in_view &= np.abs(v[1] / np.where(along > 0, along, np.nan)) < math.tan(self.half_fov)
            door[in_view] = 1.0
        return door

    def _clearance(self, position: np.ndarray, heading: float) -> np.ndarray:
        origin = np.asarray(position, np.float64) + np.array([0.0, CLEARANCE_HEIGHT, 0.0])
        dirs = np.stack([_centre_directions(self.sim.config.hfov_deg, heading + math.radians(a))
                         for a in CLEARANCE_ANGLES_DEG], axis=1).reshape(-1, 3).astype(np.float64)
        dirs[:, 1] = 0.0
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        t = np.minimum(self._cast(origin, dirs), CLEARANCE_MAX) / CLEARANCE_MAX
        return t.reshape(NUM_FRAMES, len(CLEARANCE_ANGLES_DEG)).astype(np.float32)


def render_frames(data_dir: str | Path, scene_ids: list[str], sim_config: SimConfig, poses_per_scene: int,
                  seed: int, stream: seeding.RunStream, vocab: LabelVocab | None = None, label_rays: int = 16,
                  progress: bool = False) -> tuple[FrameSet, LabelVocab]:
    """`poses_per_scene` panoramas (12 frames each) per scene of `scene_ids`, at walkable poses of
    each scene's largest island with uniform headings, drawn from `seed` / `stream` / scene index
    (the same arguments give the same frames). `vocab` defaults to the scenes' own labels."""
    scenes_dir = Path(data_dir) / "scenes"
    paths = [scene_file(scenes_dir, scene_id) for scene_id in scene_ids]
    if vocab is None:
        vocab = LabelVocab.of_scenes([Scene.load(path) for path in paths])
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("rgb", "depth", "room", "objects", "colors", "door", "clearance", "scene")}
    with ProgressBar(len(paths) * poses_per_scene, "frames", progress) as bar:
        for index, path in enumerate(paths):
            sim = Simulator.from_scene_file(path, sim_config)
            try:
                rng = seeding.rng(seed, stream, index)
                labeller = _Labeller(sim, vocab, label_rays)
                for _ in range(poses_per_scene):
                    position = sim.grid.sample_navigable_point(rng)
                    heading = float(rng.uniform(-math.pi, math.pi))
                    obs = sim.renderer.render(position, heading)
                    parts["rgb"].append(obs["rgb"])
                    parts["depth"].append(obs["depth"].astype(np.float16))
                    for key, value in labeller.labels(position, heading).items():
                        parts[key].append(value)
                    parts["scene"].append(np.full(NUM_FRAMES, index, np.int64))
                    bar.advance(1)
            finally:
                sim.close()
    arrays = {k: np.concatenate(v) for k, v in parts.items()}
    return FrameSet(**arrays, scene_ids=list(scene_ids)), vocab
