"""Scene = triangle mesh in the world frame + room and object annotations; .glb + .json files.

World frame (habitat's): y up, metres, forward at heading 0 is -z. A scene's mesh is always stored
in this frame; loading converts other frames (habitat stage configs, see `Scene.load`).

Appearance per face: `face_colors` (uint8 RGB, always present) and optionally a texture:
`face_texture[f]` indexes `textures` (-1 = untextured face) and `face_uv[f]` holds the UVs of the
face's three corners (trimesh / OpenGL convention: u right, v up, (0, 0) = bottom-left texel).
For a textured face `face_colors` is the mean colour of its texture (used by maps and fallbacks).

Ceiling: procedural houses have no ceiling triangles (the walkable grid casts rays downward from
above the scene, which a ceiling would block). Instead `ceiling_height` (metres above each
room's floor, or None) names a flat ceiling that only the renderer draws: a ray that leaves the
mesh upward is shaded as ceiling at that height.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

from waypoint_vln.fileio import atomic_write_bytes, atomic_write_text

SIDECAR_FORMAT = "waypoint-vln-scene"
SIDECAR_VERSION = 1
DEFAULT_FACE_COLOR = (160, 160, 160)
# habitat-sim's default frame for a .glb without a stage config (Matterport3D: gravity along -z)
MP3D_UP, MP3D_FRONT = (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)


class SceneError(ValueError):
    """A scene file is missing or cannot be used; the message names the file and the problem."""


@dataclass
class Room:
    """A room on one floor: `polygon` float[N, 2] of world (x, z) metres, counter-clockwise or not.

    `floor_y` is the floor height (metres) and `level` the storey index (0 = ground floor), so a
    multi-storey house can hold rooms with the same (x, z) on different levels.
    """

    id: int
    type: str
    polygon: np.ndarray
    floor_y: float = 0.0
    level: int = 0

    def __post_init__(self) -> None:
        self.polygon = np.asarray(self.polygon, dtype=np.float64).reshape(-1, 2)

    def contains(self, x: float, z: float) -> bool:
        """True when world point (x, z) lies inside the polygon (even-odd rule)."""
        px, pz = self.polygon[:, 0], self.polygon[:, 1]
        qx, qz = np.roll(px, -1), np.roll(pz, -1)
        crosses = (pz > z) != (qz > z)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = px + (z - pz) * (qx - px) / (qz - pz)
        return bool(np.count_nonzero(crosses & (x < x_at)) % 2)

    @property
    def area(self) -> float:
        """Polygon area in square metres."""
        x, z = self.polygon[:, 0], self.polygon[:, 1]
        return float(abs(np.dot(x, np.roll(z, -1)) - np.dot(z, np.roll(x, -1))) / 2.0)

    @property
    def centroid(self) -> np.ndarray:
        """Mean of the polygon's vertices, world (x, z) metres."""
        return self.polygon.mean(axis=0)

    def to_json(self) -> dict:
        return {"id": self.id, "type": self.type, "polygon": self.polygon.tolist(),
                "floor_y": self.floor_y, "level": self.level}


@dataclass
class SceneObject:
    """A piece of furniture: axis-aligned world box `bbox_min`..`bbox_max` (float[3], metres).

    `category` and `color` are words of the R2R vocabulary ("bed", "brown"); `room_id` is the id
    of the room it stands in (-1 when none).
    """

    id: int
    category: str
    color: str
    room_id: int
    bbox_min: np.ndarray
    bbox_max: np.ndarray

    def __post_init__(self) -> None:
        self.bbox_min = np.asarray(self.bbox_min, dtype=np.float64).reshape(3)
        self.bbox_max = np.asarray(self.bbox_max, dtype=np.float64).reshape(3)

    @property
    def center(self) -> np.ndarray:
        return (self.bbox_min + self.bbox_max) / 2.0

    def to_json(self) -> dict:
        return {"id": self.id, "category": self.category, "color": self.color,
                "room_id": self.room_id, "bbox_min": self.bbox_min.tolist(),
                "bbox_max": self.bbox_max.tolist()}


@dataclass
class Door:
    """A doorway between rooms `room_ids` (a, b): opening `width` metres wide centred at world
    `center` float[3] (on the floor); `normal` float[2] is the unit (x, z) direction from a to b."""

    id: int
    room_ids: tuple[int, int]
    center: np.ndarray
    width: float
    normal: np.ndarray

    def __post_init__(self) -> None:
        self.room_ids = (int(self.room_ids[0]), int(self.room_ids[1]))
        self.center = np.asarray(self.center, dtype=np.float64).reshape(3)
        self.normal = np.asarray(self.normal, dtype=np.float64).reshape(2)

    def to_json(self) -> dict:
        return {"id": self.id, "room_ids": list(self.room_ids), "center": self.center.tolist(),
                "width": self.width, "normal": self.normal.tolist()}


@dataclass
class Scene:
    """A navigable world: `mesh` (trimesh.Trimesh, y-up world metres) plus its annotations
    (`rooms`, `objects`, `doors`; all empty for a plain mesh).

    `face_colors` uint8[F, 3]; `textures` list of uint8[H, W, 3] images; `face_texture` int32[F]
    (-1 = untextured); `face_uv` float32[F, 3, 2]. Both texture arrays are None for untextured
    scenes. `ceiling_height`: see the module docstring.
    """

    name: str
    mesh: trimesh.Trimesh
    face_colors: np.ndarray | None = None
    rooms: list[Room] = field(default_factory=list)
    objects: list[SceneObject] = field(default_factory=list)
    doors: list[Door] = field(default_factory=list)
    textures: list[np.ndarray] = field(default_factory=list)
    face_uv: np.ndarray | None = None
    face_texture: np.ndarray | None = None
    ceiling_height: float | None = None

    def __post_init__(self) -> None:
        n_faces = len(self.mesh.faces)
        if self.face_colors is None:
            self.face_colors = np.tile(np.array(DEFAULT_FACE_COLOR, np.uint8), (n_faces, 1))
        self.face_colors = np.ascontiguousarray(self.face_colors, dtype=np.uint8)
        if self.face_colors.shape != (n_faces, 3):
            raise SceneError(f"scene {self.name!r}: face_colors has shape {self.face_colors.shape}, "
                             f"expected ({n_faces}, 3)")
        if (self.face_uv is None) != (self.face_texture is None):
            raise SceneError(f"scene {self.name!r}: give both face_uv and face_texture or neither")
        if self.face_texture is not None:
            self.face_texture = np.asarray(self.face_texture, dtype=np.int32).reshape(n_faces)
            self.face_uv = np.asarray(self.face_uv, dtype=np.float32).reshape(n_faces, 3, 2)
            self.textures = [np.ascontiguousarray(t, dtype=np.uint8)[..., :3] for t in self.textures]
            if self.face_texture.max(initial=-1) >= len(self.textures):
                raise SceneError(f"scene {self.name!r}: face_texture refers to texture "
                                 f"{self.face_texture.max()} but only {len(self.textures)} exist")

    # -- queries ---------------------------------------------------------------------------

    @property
    def bounds(self) -> np.ndarray:
        """float[2, 3]: world min and max corner of the mesh (metres)."""
        return np.asarray(self.mesh.bounds, dtype=np.float64)

    @property
    def is_textured(self) -> bool:
        return self.face_texture is not None and bool(np.any(self.face_texture >= 0))

    def room_at(self, x: float, z: float, y: float | None = None) -> Room | None:
        """The room containing world (x, z); with `y`, the highest room whose floor is <= y + 0.5 m."""
        hits = [r for r in self.rooms if r.contains(x, z)]
        if y is not None:
            hits = [r for r in hits if r.floor_y <= y + 0.5]
        return max(hits, key=lambda r: r.floor_y) if hits else None

    def room(self, room_id: int) -> Room:
        for room in self.rooms:
            if room.id == room_id:
                return room
        raise KeyError(f"scene {self.name!r} has no room with id {room_id}")

    def objects_in(self, room_id: int) -> list[SceneObject]:
        return [o for o in self.objects if o.room_id == room_id]

    # -- files -----------------------------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        """Write `path` (.glb, world frame) and its sidecar `path.with_suffix('.json')` atomically."""
        path = Path(path)
        if path.suffix.lower() != ".glb":
            raise SceneError(f"{path}: a scene is saved as .glb (plus a .json sidecar)")
        atomic_write_bytes(path, _export_glb(self))
        sidecar = {"format": SIDECAR_FORMAT, "version": SIDECAR_VERSION, "name": self.name,
                   "ceiling_height": self.ceiling_height,
                   "rooms": [r.to_json() for r in self.rooms],
                   "objects": [o.to_json() for o in self.objects],
                   "doors": [d.to_json() for d in self.doors]}
        atomic_write_text(path.with_suffix(".json"), json.dumps(sidecar, indent=1))
        return path

    @classmethod
    def load(cls, path: str | Path) -> Scene:
        """Load a .glb (any glTF scene graph is flattened with its node transforms).

        With a sidecar `<name>.json` (written by `save`) the mesh is already in the world frame
        and the annotations are read from it. Without one, a habitat `<name>.stage_config.json`
        beside the mesh gives its frame (`up`, `front`, `scale`; `origin` is ignored); else a
        Matterport3D mesh (`.../mp3d/<scan>/<scan>.glb`) gets habitat's MP3D frame (z up, +y
        front); else the glTF default (y up, -z front, metres) is used. Such scenes have no
        rooms, objects or doors.
        """
        path = Path(path)
        if not path.exists():
            raise SceneError(f"{path}: scene file not found")
        try:
            graph = trimesh.load(str(path), force="scene", process=False)
        except Exception as e:  # trimesh raises many types for corrupt files
            raise SceneError(f"{path}: cannot read the mesh ({type(e).__name__}: {e})") from e
        parts = _flatten(graph, path)
        sidecar_path = path.with_suffix(".json")
        meta = _read_sidecar(sidecar_path) if sidecar_path.exists() else None
        if meta is None:
            stage = path.with_name(path.stem + ".stage_config.json")
            if stage.exists():
                parts.transform(_stage_transform(stage))
            elif _is_mp3d_mesh(path):
                parts.transform(_frame_matrix(MP3D_UP, MP3D_FRONT, np.ones(3), path))
        scene = parts.to_scene(name=meta["name"] if meta else path.stem)
        if meta is not None:
            _apply_sidecar(scene, meta, sidecar_path)
        return scene


# -- glTF flattening --------------------------------------------------------------------------


@dataclass
class _Parts:
    """Faces gathered from all glTF nodes, in world order, before becoming a Scene."""

    triangles: list[np.ndarray] = field(default_factory=list)
    colors: list[np.ndarray] = field(default_factory=list)
    uvs: list[np.ndarray] = field(default_factory=list)
    texture_ids: list[np.ndarray] = field(default_factory=list)
    textures: list[np.ndarray] = field(default_factory=list)

    def transform(self, matrix: np.ndarray) -> None:
        self.triangles = [t @ matrix[:3, :3].T + matrix[:3, 3] for t in self.triangles]

    def to_scene(self, name: str) -> Scene:
        tris = np.concatenate(self.triangles) if self.triangles else np.zeros((0, 3, 3))
        mesh = trimesh.Trimesh(vertices=tris.reshape(-1, 3),
                               faces=np.arange(len(tris) * 3).reshape(-1, 3), process=False)
        colors = np.concatenate(self.colors) if self.colors else np.zeros((0, 3), np.uint8)
        textured = bool(self.textures)
        return Scene(name=name, mesh=mesh, face_colors=colors,
                     textures=self.textures if textured else [],
                     face_uv=np.concatenate(self.uvs) if textured else None,
                     face_texture=np.concatenate(self.texture_ids) if textured else None)


def _flatten(graph: trimesh.Scene, path: Path) -> _Parts:
    parts = _Parts()
    texture_index: dict[int, int] = {}
    for node in sorted(graph.graph.nodes_geometry):
        matrix, geom_name = graph.graph[node]
        geom = graph.geometry.get(geom_name)
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        vertices = np.asarray(geom.vertices, dtype=np.float64) @ matrix[:3, :3].T + matrix[:3, 3]
        faces = np.asarray(geom.faces)
        parts.triangles.append(vertices[faces])
        colors, uv, image = _face_appearance(geom)
        n = len(faces)
        if image is not None:
            key = id(image)
            if key not in texture_index:
                texture_index[key] = len(parts.textures)
                parts.textures.append(image)
            parts.uvs.append(uv[faces].astype(np.float32))
            parts.texture_ids.append(np.full(n, texture_index[key], np.int32))
        else:
            parts.uvs.append(np.zeros((n, 3, 2), np.float32))
            parts.texture_ids.append(np.full(n, -1, np.int32))
        parts.colors.append(colors)
    if not parts.triangles:
        raise SceneError(f"{path}: the file holds no triangle geometry")
    return parts


def _face_appearance(geom: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(face colours uint8[F, 3], per-vertex uv or None, texture uint8[H, W, 3] or None)."""
    n = len(geom.faces)
    visual = geom.visual
    if isinstance(visual, trimesh.visual.ColorVisuals):
        if visual.kind == "vertex":
            vc = np.asarray(visual.vertex_colors)[:, :3].astype(np.float64)
            return np.round(vc[geom.faces].mean(axis=1)).astype(np.uint8), None, None
        if visual.kind == "face":
            return np.asarray(visual.face_colors)[:, :3].astype(np.uint8), None, None
        return np.tile(np.array(DEFAULT_FACE_COLOR, np.uint8), (n, 1)), None, None
    material = getattr(visual, "material", None)
    factor = np.ones(3)
    base = np.array(DEFAULT_FACE_COLOR, np.float64)
    image = None
    if isinstance(material, trimesh.visual.material.PBRMaterial):
        if material.baseColorFactor is not None:
            factor = np.asarray(material.baseColorFactor, np.float64)[:3]
            factor = factor / 255.0 if factor.max() > 1.0 else factor
            base = 255.0 * factor
        image = material.baseColorTexture
    elif material is not None:
        image = getattr(material, "image", None)
        diffuse = getattr(material, "diffuse", None)
        if diffuse is not None:
            base = np.asarray(diffuse, np.float64)[:3]
    uv = getattr(visual, "uv", None)
    if image is not None and uv is not None and len(uv) == len(geom.vertices):
        texels = np.asarray(image.convert("RGB"), dtype=np.float64) * factor
        texture = np.clip(np.round(texels), 0, 255).astype(np.uint8)
        mean = texture.reshape(-1, 3).mean(axis=0)
        return np.tile(np.round(mean).astype(np.uint8), (n, 1)), np.asarray(uv, np.float64), texture
    return np.tile(np.clip(np.round(base), 0, 255).astype(np.uint8), (n, 1)), None, None


def _export_glb(scene: Scene) -> bytes:
    """One glTF node per appearance group: vertex-coloured faces, then one per texture."""
    tris = np.asarray(scene.mesh.triangles, dtype=np.float64)
    groups = scene.face_texture if scene.face_texture is not None else np.full(len(tris), -1)
    out = trimesh.Scene()
    for group in np.unique(groups):
        sel = np.flatnonzero(groups == group)
        vertices = tris[sel].reshape(-1, 3)
        faces = np.arange(len(vertices)).reshape(-1, 3)
        if group < 0:
            colors = np.repeat(scene.face_colors[sel], 3, axis=0)
            rgba = np.concatenate([colors, np.full((len(colors), 1), 255, np.uint8)], axis=1)
            part = trimesh.Trimesh(vertices, faces, vertex_colors=rgba, process=False)
        else:
            material = trimesh.visual.material.PBRMaterial(
                baseColorTexture=Image.fromarray(scene.textures[group]),
                baseColorFactor=[255, 255, 255, 255], metallicFactor=0.0, roughnessFactor=1.0)
            visual = trimesh.visual.TextureVisuals(uv=scene.face_uv[sel].reshape(-1, 2), material=material)
            part = trimesh.Trimesh(vertices, faces, visual=visual, process=False)
        name = "colors" if group < 0 else f"texture_{group:04d}"
        out.add_geometry(part, geom_name=name, node_name=name)
    buffer = io.BytesIO()
    out.export(buffer, file_type="glb")
    return buffer.getvalue()


# -- sidecar and stage config --------------------------------------------------------------


def _read_json_file(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise SceneError(f"{path}: not valid JSON ({e})") from e
    if not isinstance(data, dict):
        raise SceneError(f"{path}: expected a JSON object at the top level")
    return data


def _read_sidecar(path: Path) -> dict:
    meta = _read_json_file(path)
    if meta.get("format") != SIDECAR_FORMAT:
        raise SceneError(f"{path}: not a waypoint-vln scene sidecar (field 'format' should be "
                         f"{SIDECAR_FORMAT!r}); move or rename it to load the .glb alone")
    for key in ("name", "rooms", "objects"):
        if key not in meta:
            raise SceneError(f"{path}: missing field {key!r}")
    return meta


def _apply_sidecar(scene: Scene, meta: dict, path: Path) -> None:
    try:
        scene.rooms = [Room(id=int(r["id"]), type=str(r["type"]), polygon=r["polygon"],
                            floor_y=float(r.get("floor_y", 0.0)), level=int(r.get("level", 0)))
                       for r in meta["rooms"]]
        scene.objects = [SceneObject(id=int(o["id"]), category=str(o["category"]),
                                     color=str(o["color"]), room_id=int(o["room_id"]),
                                     bbox_min=o["bbox_min"], bbox_max=o["bbox_max"])
                         for o in meta["objects"]]
        scene.doors = [Door(id=int(d["id"]), room_ids=d["room_ids"], center=d["center"],
                            width=float(d["width"]), normal=d["normal"])
                       for d in meta.get("doors", [])]
    except (KeyError, TypeError, ValueError) as e:
        raise SceneError(f"{path}: bad room or object entry ({type(e).__name__}: {e})") from e
    height = meta.get("ceiling_height")
    scene.ceiling_height = None if height is None else float(height)


def _is_mp3d_mesh(path: Path) -> bool:
    """True for `.../mp3d/<scan>/<scan>.glb` (VLN-CE's `scene_id` layout)."""
    return path.parent.parent.name == "mp3d" and path.parent.name == path.stem


def _stage_transform(path: Path) -> np.ndarray:
    """4x4 matrix taking the stage's frame (`up`, `front`, `scale`) to ours (y up, -z front)."""
    config = _read_json_file(path)
    try:
        up = np.asarray(config.get("up", [0, 1, 0]), np.float64).reshape(3)
        front = np.asarray(config.get("front", [0, 0, -1]), np.float64).reshape(3)
        scale = np.asarray(config.get("scale", [1, 1, 1]), np.float64).reshape(-1)
        scale = np.broadcast_to(scale, (3,)) * float(config.get("units_to_meters", 1.0))
    except (TypeError, ValueError) as e:
        raise SceneError(f"{path}: 'up', 'front' and 'scale' must be 3-vectors ({e})") from e
    return _frame_matrix(up, front, scale, path)


def _frame_matrix(up, front, scale, path: Path) -> np.ndarray:
    """4x4 matrix: scale per source axis, then rotate source `up` to +y and `front` to -z."""
    up, front = np.asarray(up, np.float64), np.asarray(front, np.float64)
    up_norm = np.linalg.norm(up)
    front = front - up * np.dot(front, up) / max(up_norm**2, 1e-12)
    if up_norm < 1e-9 or np.linalg.norm(front) < 1e-9:
        raise SceneError(f"{path}: 'up' and 'front' must be non-zero and not parallel")
    up, front = up / up_norm, front / np.linalg.norm(front)
    source = np.stack([np.cross(front, up), up, front], axis=1)  # columns: right, up, front
    target = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, -1]]).T
    matrix = np.eye(4)
    matrix[:3, :3] = target @ source.T @ np.diag(scale)
    return matrix
