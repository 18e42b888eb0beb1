"""R2R-style instructions grounded in a path and the scene's room and object annotations.

Two stages:
1. `plan_route(scene, path, start_heading)` turns the geometry into an ordered list of events
   (deterministic): the initial turn (from the start heading to the first 0.5 m of path), the
   room the path leaves, the rooms it crosses and enters, its turns (slight 35-60 deg, plain
   60-135 deg, around > 135 deg), landmarks it passes (objects within 1.5 m of the path,
   visible from it) and the stop landmark (an object within 1.0 m of the
   goal). Every room and object is named so that it is unambiguous at that point: an object by
   category, or colour + category when its room holds another object of that category; a room
   entered next to another room of the same type by its side as seen from 1 m before the door
   ("the bedroom on the left": its centre lies left of every rival's) or by an object category
   only it holds ("the bedroom with the desk"). When the goal or a room on the way cannot
   be identified, `plan_route` returns None and the caller picks another path.
2. `realize(plan, rng)` words the events with random templates and synonyms (of verbs, room
   types and object categories); all words are in the R2R vocabulary (`check_vocabulary`). `generate_instructions` gives `count` distinct texts.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from waypoint_vln.data.vocab import Vocab, r2r_vocab, tokenize
from waypoint_vln.geometry import wrap_angle
from waypoint_vln.task import SUCCESS_DISTANCE

SAMPLE_STEP = 0.1
"""Metres between the path samples used to find rooms and landmarks."""
MIN_ROOM_STRETCH = 0.3
"""A room visited for less than this many metres of path (a doorway) is ignored."""
TURN_CLUSTER = 1.0
"""Path corners closer than this (metres of arc) form one turn."""
SLIGHT_TURN_DEG, TURN_DEG, AROUND_DEG = 35.0, 60.0, 135.0
FLOOR_CATEGORIES = ("rug",)
"""Flat objects one walks over: never a passed landmark (still a stop landmark)."""
MAX_PASSED = 2
"""At most this many passed landmarks are mentioned in one instruction."""
PASS_DISTANCE = 1.5
"""Max horizontal distance (m) between a passed landmark's box and the path."""
STOP_DISTANCE = 1.0
"""Max horizontal distance (m) between the stop landmark's box and the goal."""
STOP_LANDMARK_SIZE = 2.5
"""Max horizontal extent (m) of a stop landmark (so stopping by it lands near the goal)."""
ADJACENT_GAP = 0.3
"""Rooms whose polygons are closer than this (m) count as neighbours."""
EYE_HEIGHT = 1.25
"""Metres above the floor from which landmarks must be visible (the camera height)."""

Visibility = Callable[[np.ndarray, object], bool]
"""`(eye float[3], SceneObject) -> bool`: True when the object can be seen from the eye point."""
RoomLookup = Callable[[np.ndarray], np.ndarray]
"""`(points float[N, 3]) -> int[N]`: the room id at each point, -1 outside every room."""


@dataclass(frozen=True)
class Event:
    """One thing the instruction says, at arc length `at` (m) along the path.

    kind: "start_turn" | "exit" | "turn" | "through" | "enter" | "pass" | "stop" | "stop_room";
    `turn` is ("left" | "right" | "around", "slight" | "plain"); `room` a room phrase
    ("bedroom", "bedroom on the left") and `room_type` the words of its type ("bedroom");
    `thing` an object category and
    `color` its colour, `color_needed` when the colour is required to identify it; `side` the
    side ("left" / "right") on which a passed landmark lies.
    """

    kind: str
    at: float
    turn: tuple[str, str] | None = None
    room: str | None = None
    room_type: str | None = None
    thing: str | None = None
    color: str | None = None
    color_needed: bool = False
    side: str | None = None


@dataclass(frozen=True)
class RoutePlan:
    events: tuple[Event, ...]
    length: float
    """Path length in metres."""


# ---------------------------------------------------------------- geometry helpers


def _heading(d: np.ndarray) -> float:
    """Heading (rad, CCW positive, 0 = -z) of a horizontal direction (dx, dz)."""
    return math.atan2(-d[0], -d[1])


def resample_path(path: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every `step` metres along a polyline and their arc lengths."""
    seg = np.linalg.norm(np.diff(path[:, [0, 2]], axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.append(np.arange(0.0, cum[-1], step), cum[-1])
    points = np.stack([np.interp(s, cum, path[:, k]) for k in range(3)], axis=1)
    return points, s


def _box_distance(obj, xz: np.ndarray) -> np.ndarray:
    """Horizontal distance (m) from points xz[..., 2] to an object's box footprint."""
    lo, hi = obj.bbox_min[[0, 2]], obj.bbox_max[[0, 2]]
    return np.linalg.norm(np.maximum(np.maximum(lo - xz, xz - hi), 0.0), axis=-1)


def room_words(room_type: str) -> str:
    """The words of a room type ("living_room" -> "living room")."""
    return room_type.replace("_", " ")


# ---------------------------------------------------------------- planning


def scene_room_lookup(scene) -> RoomLookup:
    """A `RoomLookup` from `scene.room_at` (exact but slow: one polygon test per room and point)."""
    def lookup(points: np.ndarray) -> np.ndarray:
        rooms = [scene.room_at(p[0], p[2], p[1]) for p in points]
        return np.array([-1 if r is None else r.id for r in rooms], dtype=np.int64)

    return lookup


def _room_visits(scene, points: np.ndarray, s: np.ndarray, room_of: RoomLookup) -> list[tuple[object, float, float]]:
    """(room, s_in, s_out) of the rooms along the samples, doorway flicker removed."""
    runs: list[list] = []
    for i, rid in enumerate(room_of(points).tolist()):
        if rid < 0:
            continue
        if runs and runs[-1][0] == rid:
            runs[-1][2] = s[i]
        else:
            runs.append([rid, s[i], s[i]])
    runs = [r for k, r in enumerate(runs) if r[2] - r[1] >= MIN_ROOM_STRETCH or k in (0, len(runs) - 1)]
    merged: list[list] = []
    for r in runs:
        if merged and merged[-1][0] == r[0]:
            merged[-1][2] = r[2]
        else:
            merged.append(r)
    return [(scene.room(rid), a, b) for rid, a, b in merged]


def _turns(path: np.ndarray) -> list[tuple[float, float]]:
    """(arc length, signed angle rad CCW+) of the path's turns, nearby corners merged."""
    xz = path[:, [0, 2]]
    seg = np.diff(xz, axis=0)
    length = np.linalg.norm(seg, axis=1)
    keep = length > 1e-6
    seg, length = seg[keep], length[keep]
    if len(seg) < 2:
        return []
    headings = [_heading(d) for d in seg]
    cum = np.cumsum(length)
    corners = [(float(cum[i]), wrap_angle(headings[i + 1] - headings[i])) for i in range(len(seg) - 1)]
    clusters: list[list[float]] = []
    for at, angle in corners:
        if clusters and at - clusters[-1][0] < TURN_CLUSTER:
            clusters[-1][1] += angle
        else:
            clusters.append([at, angle])
    return [(at, angle) for at, angle in clusters if abs(math.degrees(angle)) >= SLIGHT_TURN_DEG]


def _turn_words(angle: float) -> tuple[str, str] | None:
    deg = abs(math.degrees(angle))
    if deg < SLIGHT_TURN_DEG:
        return None
    if deg > AROUND_DEG:
        return ("around", "plain")
    return ("left" if angle > 0 else "right", "slight" if deg < TURN_DEG else "plain")


def _color_needed(obj, others: list) -> bool | None:
    """Whether naming `obj` among `others` (objects of its room) needs its colour; None when
    even colour + category would not single it out."""
    same = [o for o in others if o.id != obj.id and o.category == obj.category]
    if not same:
        return False
    if all(o.color != obj.color for o in same):
        return True
    return None


def _neighbours(scene, room) -> list:
    """Rooms reachable from `room` through one doorway (scene doors), else rooms whose polygons
    touch it (scenes without door annotations)."""
    if scene.doors:
        ids = {i for d in scene.doors if room.id in d.room_ids for i in d.room_ids} - {room.id}
        return [r for r in scene.rooms if r.id in ids]
    # lazy: shapely costs ~0.2 s to import and only scenes without door annotations need it
    from shapely.geometry import Polygon

    own = Polygon(room.polygon)
    return [r for r in scene.rooms if r.id != room.id and r.level == room.level
            and own.distance(Polygon(r.polygon)) < ADJACENT_GAP]


def _room_phrase(scene, room, previous, seen_types: set[str], entry_xz: np.ndarray, heading: float) -> str | None:
    """How to name `room` entered from `previous` ("other" when a room of its type was already
    visited); None when it cannot be told apart from the previous room's other neighbours."""
    words = ("other " if room.type in seen_types else "") + room_words(room.type)
    rivals = [r for r in _neighbours(scene, previous) if r.id != room.id and r.type == room.type]
    if not rivals:
        return words

    def bearing(r) -> float:
        return wrap_angle(_heading(r.centroid - entry_xz) - heading)

    own, others = bearing(room), [bearing(r) for r in rivals]
    if own > max(others):
        return f"{words} on the left"
    if own < min(others):
        return f"{words} on the right"
    rival_categories = {o.category for r in rivals for o in scene.objects_in(r.id)}
    unique = sorted({o.category for o in scene.objects_in(room.id)} - rival_categories)
    if unique:
        return f"{words} with the {unique[0]}"
    return None


def _same_room_visible(scene) -> Visibility:
    def visible(eye: np.ndarray, obj) -> bool:
        room = scene.room_at(eye[0], eye[2], eye[1])
        return room is not None and room.id == obj.room_id

    return visible


def plan_route(scene, path: np.ndarray, start_heading: float, is_visible: Visibility | None = None,
               room_of: RoomLookup | None = None) -> RoutePlan | None:
    """The events of a path (float[N, 3] world metres, start first, goal last); None when the
    goal or a room on the way cannot be identified (see the module docstring). Defaults: objects
    in the same room are visible; rooms from `scene.room_at`."""
    path = np.asarray(path, dtype=np.float64)
    points, s = resample_path(path, SAMPLE_STEP)
    length = float(s[-1])
    if len(path) < 2 or length < 1.0:
        return None
    is_visible = is_visible or _same_room_visible(scene)
    visits = _room_visits(scene, points, s, room_of or scene_room_lookup(scene))
    if len(visits) < 2 or visits[0][0].id == visits[-1][0].id:
        return None
    goal = path[-1]
    events: list[Event] = []

    first = points[min(len(points) - 1, int(0.5 / SAMPLE_STEP))] - points[0]
    turn = _turn_words(wrap_angle(_heading(first[[0, 2]]) - start_heading))
    if turn is not None:
        events.append(Event("start_turn", 0.0, turn=turn))
    for at, angle in _turns(path):
        if 1.0 <= at < length - 0.5:
            events.append(Event("turn", at, turn=_turn_words(angle)))

    for k, (room, s_in, s_out) in enumerate(visits):
        if k == 0:
            events.append(Event("exit", s_out, room=room_words(room.type), room_type=room_words(room.type)))
        elif k > 0:
            i = int(np.searchsorted(s, s_in))
            before = max(i - int(1.0 / SAMPLE_STEP), 0)
            d = points[i] - points[before]
            seen = {r.type for r, _, _ in visits[:k]}
            phrase = _room_phrase(scene, room, visits[k - 1][0], seen, points[before][[0, 2]], _heading(d[[0, 2]]))
            if phrase is None:
                return None
            events.append(Event("through" if k < len(visits) - 1 else "enter", s_in, room=phrase,
                                room_type=room_words(room.type)))
        events.extend(_passed_landmarks(scene, room, points, s, s_in, s_out, length, is_visible))

    stop = _stop_event(scene, visits[-1][0], goal, length)
    if stop is None:
        return None
    events = [e for e in events if not (e.kind == "pass" and e.thing == stop.thing and e.color == stop.color)]
    events.append(stop)
    order = {"start_turn": 0, "exit": 1, "through": 2, "enter": 2, "turn": 3, "pass": 4, "stop": 5, "stop_room": 5}
    events.sort(key=lambda e: (e.at, order[e.kind]))
    return RoutePlan(tuple(events), length)


def _passed_landmarks(scene, room, points, s, s_in, s_out, length, is_visible) -> list[Event]:
    """At most one landmark per room: the referable visible object nearest the path stretch."""
    span = (s >= s_in) & (s <= min(s_out, length - 1.5))
    if not span.any():
        return []
    xz, stretch_s = points[span][:, [0, 2]], s[span]
    others = scene.objects_in(room.id)
    best = None
    for obj in others:
        dist = _box_distance(obj, xz)
        i = int(np.argmin(dist))
        if obj.category in FLOOR_CATEGORIES or dist[i] > PASS_DISTANCE or _color_needed(obj, others) is None:
            continue
        eye = points[span][i] + np.array([0.0, EYE_HEIGHT, 0.0])
        if not is_visible(eye, obj):
            continue
        if best is None or dist[i] < best[0]:
            best = (dist[i], obj, i)
    if best is None:
        return []
    _, obj, i = best
    j = min(i + 2, len(xz) - 1)
    d = xz[j] - xz[max(j - 4, 0)]
    side = wrap_angle(_heading(obj.center[[0, 2]] - xz[i]) - _heading(d))
    needed = _color_needed(obj, others)
    return [Event("pass", float(stretch_s[i]), thing=obj.category, color=obj.color, color_needed=needed,
                  side="left" if side > 0 else "right")]


def _stop_event(scene, goal_room, goal: np.ndarray, length: float) -> Event | None:
    others = scene.objects_in(goal_room.id)
    candidates = []
    for obj in others:
        extent = obj.bbox_max[[0, 2]] - obj.bbox_min[[0, 2]]
        dist = float(_box_distance(obj, goal[[0, 2]]))
        if dist <= STOP_DISTANCE and extent.max() <= STOP_LANDMARK_SIZE and _color_needed(obj, others) is not None:
            candidates.append((dist, obj.id, obj))
    if candidates:
        _, _, obj = min(candidates)
        needed = _color_needed(obj, others)
        return Event("stop", length, thing=obj.category, color=obj.color, color_needed=needed,
                     room=room_words(goal_room.type), room_type=room_words(goal_room.type))
    far = np.linalg.norm(goal_room.polygon - goal[[0, 2]], axis=1).max()
    if far <= SUCCESS_DISTANCE:  # the whole room lies within the success radius
        return Event("stop_room", length, room=room_words(goal_room.type), room_type=room_words(goal_room.type))
    return None


# ---------------------------------------------------------------- wording

_TEMPLATES: dict[str, tuple[str, ...]] = {
    "exit": ("exit the {room}", "walk out of the {room}", "leave the {room}", "go out of the {room}",
             "head out of the {room}", "step out of the {room}", "get out of the {room}", "move out of the {room}"),
    "enter": ("enter the {room}", "walk into the {room}", "go into the {room}", "head into the {room}",
              "step into the {room}", "proceed into the {room}", "continue into the {room}",
              "make your way into the {room}", "go inside the {room}"),
    "through": ("walk through the {room}", "go through the {room}", "cross the {room}", "continue through the {room}",
                "pass through the {room}", "walk across the {room}", "make your way through the {room}",
                "proceed through the {room}"),
    "pass": ("walk past the {thing}", "go past the {thing}", "pass the {thing} on your {side}", "walk by the {thing}",
             "continue past the {thing}", "pass the {thing}", "move past the {thing}", "keep the {thing} on your {side}",
             "head past the {thing}", "go by the {thing}"),
    "stop": ("stop next to the {thing}", "stop near the {thing}", "wait by the {thing}", "stop in front of the {thing}",
             "stop beside the {thing}", "wait next to the {thing}", "stop at the {thing} in the {room}",
             "stop once you reach the {thing}", "stand next to the {thing}", "wait near the {thing}",
             "stop when you get to the {thing}", "your goal is next to the {thing}"),
    "stop_room": ("stop inside the {room}", "wait in the {room}", "stop once you are in the {room}", "stop in the {room}",
                  "stand inside the {room}", "wait once you reach the {room}"),
    "turn_plain": ("turn {dir}", "turn to your {dir}", "take a {dir}", "make a {dir}", "go {dir}", "take a {dir} turn",
                   "make a {dir} turn", "turn to the {dir}", "head {dir}"),
    "turn_slight": ("turn slightly {dir}", "bear {dir}", "veer {dir}", "make a slight {dir}", "go slightly {dir}",
                    "take a slight {dir}", "curve {dir}"),
    "turn_around": ("turn around", "make a u-turn", "turn all the way around"),
    "start_plain": ("turn {dir}", "turn to your {dir}", "face {dir}", "turn to the {dir}", "rotate {dir}"),
    "start_slight": ("turn slightly {dir}", "bear {dir}", "face slightly {dir}", "turn a little {dir}"),
    "start_around": ("turn around", "turn around", "face the other way", "turn all the way around"),
}
ROOM_SYNONYMS: dict[str, tuple[str, ...]] = {
    "hallway": ("hall", "corridor"), "living room": ("lounge", "family room"),
    "bathroom": ("restroom", "washroom"), "dining room": ("dining area",), "office": ("study",),
    "laundry room": ("laundry",),
}
"""Other names of a room type (said instead of the type half the time)."""
OBJECT_SYNONYMS: dict[str, tuple[str, ...]] = {
    "couch": ("sofa",), "tv": ("television",), "fridge": ("refrigerator",), "bathtub": ("tub",),
    "shelves": ("bookshelf", "shelf"), "washer": ("washing machine",), "rug": ("carpet", "mat"),
    "plant": ("potted plant",), "counter": ("countertop",), "cabinet": ("cupboard",),
}
"""Other names of an object category (said instead of the category half the time)."""
_HALLWAY_THROUGH = ("walk down the {room}", "go down the {room}", "walk along the {room}")
_JOINERS = (" and ", " and ", " then ")
_OPENERS = ("now ", "next ", "then ")
_FINISHERS = (" and wait there", " and wait")


def _clause(event: Event, rng: np.random.Generator) -> str:
    if event.kind in ("turn", "start_turn"):
        direction, sharpness = event.turn
        prefix = "start" if event.kind == "start_turn" else "turn"
        key = f"{prefix}_around" if direction == "around" else f"{prefix}_{sharpness}"
        templates = _TEMPLATES[key]
        return str(rng.choice(templates)).format(dir=direction)
    templates = _TEMPLATES[event.kind]
    if event.kind == "through" and event.room_type == "hallway":
        templates = templates + _HALLWAY_THROUGH
    room = event.room
    if room is not None and event.room_type in ROOM_SYNONYMS and rng.random() < 0.5:
        room = room.replace(event.room_type, str(rng.choice(ROOM_SYNONYMS[event.room_type])), 1)
    thing = event.thing
    if thing is not None and thing in OBJECT_SYNONYMS and rng.random() < 0.5:
        thing = str(rng.choice(OBJECT_SYNONYMS[thing]))
    if thing is not None and event.color and (event.color_needed or rng.random() < 0.4):
        thing = f"{event.color} {thing}"
    if event.kind == "pass" and event.side is None:
        templates = tuple(t for t in templates if "{side}" not in t)
    return str(rng.choice(templates)).format(room=room, thing=thing, side=event.side)


def realize(plan: RoutePlan, rng: np.random.Generator) -> str:
    """One English instruction for `plan` (sentences of one to three clauses)."""
    passes = [i for i, e in enumerate(plan.events) if e.kind == "pass"]
    keep = set(rng.permutation(passes)[: int(rng.choice([0, 0, 1, 1, MAX_PASSED]))].tolist()) if passes else set()
    clauses = [_clause(e, rng) for i, e in enumerate(plan.events)
               if (e.kind != "pass" or i in keep) and not (e.kind == "turn" and e.turn[1] == "slight" and rng.random() < 0.5)]
    if plan.events[-1].kind == "stop" and clauses[-1].startswith("stop") and rng.random() < 0.15:
        clauses[-1] += str(rng.choice(_FINISHERS))
    sentences, i = [], 0
    while i < len(clauses):
        size = int(rng.choice([1, 2, 2, 3]))
        group = clauses[i:i + size]
        text = group[0]
        for c in group[1:]:
            text += str(rng.choice(_JOINERS)) + c
        if sentences and rng.random() < 0.1:
            text = str(rng.choice(_OPENERS)) + text
        sentences.append(text[0].upper() + text[1:] + ".")
        i += size
    return " ".join(sentences)


def generate_instructions(scene, path: np.ndarray, start_heading: float, rng: np.random.Generator,
                          count: int = 3, is_visible: Visibility | None = None,
                          room_of: RoomLookup | None = None, max_tries: int = 20) -> list[str] | None:
    """`count` distinct instructions for the path (None when `plan_route` rejects it, or when
    fewer distinct wordings than `count` come out of `max_tries` attempts)."""
    plan = plan_route(scene, path, start_heading, is_visible, room_of)
    if plan is None:
        return None
    texts: list[str] = []
    for _ in range(max_tries):
        text = realize(plan, rng)
        if text not in texts:
            texts.append(text)
        if len(texts) == count:
            return texts
    return None


def template_words() -> set[str]:
    """Every word the templates and synonyms can produce (besides the scene's room types,
    object categories and colours)."""
    words: set[str] = set()
    fill = {"room": "", "thing": "", "side": "left", "dir": "left"}
    for group in (*_TEMPLATES.values(), *ROOM_SYNONYMS.values(), *OBJECT_SYNONYMS.values(),
                  _HALLWAY_THROUGH, _JOINERS, _OPENERS, _FINISHERS):
        for t in group:
            words.update(tokenize(t.format(**fill)))
    words.update(["right", "left", "on", "the", "with", "other", "."])
    return words


def check_vocabulary(scene, vocab: Vocab | None = None) -> list[str]:
    """Words of the templates and of the scene's room types, categories and colours that the
    vocabulary (default: R2R) lacks; the generator must only use scenes where this is empty."""
    vocab = vocab or r2r_vocab()
    words = set(template_words())
    for room in scene.rooms:
        words.update(tokenize(room_words(room.type)))
    for obj in scene.objects:
        words.update(tokenize(obj.category))
        words.update(tokenize(obj.color))
    return sorted(w for w in words if w not in vocab.stoi)
