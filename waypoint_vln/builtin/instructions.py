"""R2R-style instructions grounded in a path and the scene's room, door and object annotations.

Two stages:
1. `plan_route(scene, path, start_heading)` turns the geometry into an ordered list of events
   (deterministic). The path's corners are merged into turns (corners within 1 m of arc form one
   turn; slight 35-60 deg, plain 60-135 deg, around > 135 deg). The start turn rotates from the
   start heading to the direction the path takes after its first metre (turns in that metre
   belong to it: one rotation, one command). Every later turn is an event at the place it
   happens: at a doorway (said with the room it leads into: "turn left into the kitchen"), at a
   landmark within 1.2 m of the corner ("turn right at the couch"), else after a stated movement
   ("walk forward a few steps, then turn left"). Room events: the room the path leaves, the rooms
   it crosses and enters, with the door used (its side seen 1.5 m before it, and its ordinal
   among the doors of that room passed on the same side: "the second door on your left"); a
   size qualifier from the floor area ("small" < 7 m2, "large" > 20 m2). Passed landmarks:
   objects within 1.5 m of the path, visible from it, passed (the nearest point of the path is
   not its start) and ahead of the agent 1.5 m before that point (within 100 deg of its
   direction), with no object of the same description within 3 m. Level changes ("go up the
   stairs") where the path's height changes by more than 1 m. The stop: the nearest object whose
   box is within 1.0 m of the goal, with a relation when one holds ("between the bed and the
   dresser" when two such objects lie on opposite sides of the goal, "the lamp next to the couch"
   when another object is within 0.8 m of it), "just inside" when the goal is within 1.5 m of
   path after the last doorway, "towards" when the stop landmark is visible and ahead at the
   goal room's door. Every room and object is named so that it is unambiguous at that point
   (colour + category when the category repeats in its room; a rival room of the same type by
   side or by an object only it holds). When the goal or a room cannot be identified,
   `plan_route` returns None and the caller picks another path.
2. `realize(plan, rng)` words the events: a style per instruction (terse, plain, verbose) sets
   how many optional clauses (passed landmarks, size words, colours, "towards") it says;
   templates and synonyms per event; clauses joined into sentences with "and", "then", or a
   subordinate opening ("once you are in the kitchen,"). Every turn of 60 deg or more is said,
   or, at a doorway, left to the room change that implies it; slight turns may go unsaid; a
   rotation never follows another without a movement between ("walk forward and turn left"). All words are in the
   R2R vocabulary (`check_vocabulary`). `generate_instructions` gives `count` distinct texts.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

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
START_ABSORB = 1.0
"""Turns that begin within this many metres of the start are part of the start turn."""
END_IGNORE = 0.5
"""Turns within this many metres of the goal are not said."""
SLIGHT_TURN_DEG, TURN_DEG, AROUND_DEG = 35.0, 60.0, 135.0
DOOR_TURN_DISTANCE = 1.2
"""A turn within this many metres of arc before a doorway (or 0.5 m after it) is said at the doorway."""
TURN_LANDMARK_DISTANCE = 1.2
"""Max horizontal distance (m) from a turn's corner to the landmark it is said at."""
SHORT_MOVE = 2.5
"""A movement shorter than this (m) before a turn is "a few steps"."""
DOOR_LOOK_BACK = 1.5
"""Metres of path before a doorway from which its side is judged."""
DOOR_SIDE_DEG = 35.0
"""A doorway within this bearing of the direction of travel is "ahead", else left / right."""
DOOR_LATERAL = 1.5
"""A room's other doorway counts as passed when its centre is within this distance (m) of the path."""
FLOOR_CATEGORIES = ("rug",)
"""Flat objects one walks over: never a passed landmark (still a stop landmark)."""
MAX_PASSED = 2
"""At most this many passed landmarks are mentioned in one instruction."""
PASS_DISTANCE = 1.5
"""Max horizontal distance (m) between a passed landmark's box and the path."""
PASS_AHEAD_DEG = 100.0
"""A passed landmark lies within this bearing of the direction of travel 1.5 m before it is passed."""
TWIN_DISTANCE = 3.0
"""A landmark is not said when an object of the same description lies this close (m) to it."""
STOP_DISTANCE = 1.0
"""Max horizontal distance (m) between the stop landmark's box and the goal."""
STOP_LANDMARK_SIZE = 2.5
"""Max horizontal extent (m) of a stop landmark (so stopping by it lands near the goal)."""
NEXT_TO_DISTANCE = 0.8
"""Max gap (m) between two object boxes for "the X next to the Y"."""
BETWEEN_DEG = 120.0
"""Two stop objects lie on opposite sides of the goal when their bearings differ by this much."""
JUST_INSIDE = 1.5
"""The goal is "just inside" its room when within this many metres of path after the doorway."""
TOWARDS_DEG = 40.0
"""The stop landmark is "ahead" at the goal room's doorway within this bearing."""
SMALL_ROOM_M2, LARGE_ROOM_M2 = 7.0, 20.0
"""Floor areas (m2) below / above which a room is "small" / "large"."""
SHARP_TURN_DEG = 110.0
"""A turn of at least this many degrees may be called "sharp"."""
LONG_HALLWAY = 6.0
"""A hallway whose polygon spans more than this (m) is "long"."""
LEVEL_CHANGE = 1.0
"""Metres of height between start and goal that make the path change level (stairs)."""
PLACE_GAP = 0.3
"""An object whose box comes this close (m) to a room edge stands against that wall."""
MIDDLE_GAP = 1.0
"""An object farther than this (m) from every room edge stands in the middle of the room."""
ADJACENT_GAP = 0.3
"""Rooms whose polygons are closer than this (m) count as neighbours."""
EYE_HEIGHT = 1.25
"""Metres above the floor from which landmarks must be visible (the camera height)."""
ORDINALS = ("first", "second", "third", "fourth")

Visibility = Callable[[np.ndarray, object], bool]
"""`(eye float[3], SceneObject) -> bool`: True when the object can be seen from the eye point."""
RoomLookup = Callable[[np.ndarray], np.ndarray]
"""`(points float[N, 3]) -> int[N]`: the room id at each point, -1 outside every room."""


@dataclass(frozen=True)
class Event:
    """One thing the instruction says, at arc length `at` (m) along the path.

    kind: "start_turn" | "exit" | "turn" | "through" | "enter" | "pass" | "stairs" | "towards" |
    "stop" | "stop_room". `turn` is ("left" | "right" | "around", "slight" | "plain") (on a room
    event: the turn made at its doorway); `room` a room phrase ("bedroom", "bedroom on the
    left"), `room_type` the words of its type ("bedroom") and `size` "small" / "large" / None;
    `thing` an object category, `color` its colour, `color_needed` when the colour is required
    to identify it; `side` the side ("left" / "right" / "ahead") of a passed landmark or a
    doorway; `ordinal` the doorway's rank (2 = second) among the doors of the room passed on
    that side, None when it is the first; `other` / `other_color` a second object ("next to" /
    "between" on a stop, the landmark of a turn); `relation` "between" | "next to" | None;
    `inside` a stop just inside its room; `gap` metres of path since the previous turn or
    doorway (on a turn); `at_door` a turn made at a doorway (the room event that follows
    carries it as `turn` and says it: "turn left into the kitchen"); `direction` "up" / "down"
    on stairs; `angle` the signed turn angle in degrees (CCW, left, positive); `place` where in
    a hallway a turn is ("end": the hallway ends 1.5 m ahead of the corner, "halfway": the
    corner lies in the middle third of the hallway stretch; `room` then names the hallway);
    on a turn `relation` "after" when its landmark is passed before the corner; on a pass or
    stop `place` is the object's place in its room (`object_place`).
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
    size: str | None = None
    ordinal: int | None = None
    other: str | None = None
    other_color: str | None = None
    other_color_needed: bool = False
    relation: str | None = None
    inside: bool = False
    gap: float | None = None
    at_door: bool = False
    direction: str | None = None
    angle: float | None = field(default=None, compare=False)
    place: str | None = None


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


def _box_gap(a, b) -> float:
    """Horizontal gap (m) between two object boxes (0 when they overlap)."""
    gap = np.maximum(np.maximum(a.bbox_min - b.bbox_max, b.bbox_min - a.bbox_max), 0.0)[[0, 2]]
    return float(np.linalg.norm(gap))


def room_words(room_type: str) -> str:
    """The words of a room type ("living_room" -> "living room")."""
    return room_type.replace("_", " ")


def turn_clusters(path: np.ndarray) -> list[tuple[float, float, float]]:
    """(arc length of the first corner, of the last corner, signed angle rad CCW+) of the path's
    turns: corners within TURN_CLUSTER metres of a turn's first corner belong to it."""
    xz = path[:, [0, 2]]
    seg = np.diff(xz, axis=0)
    length = np.linalg.norm(seg, axis=1)
    keep = length > 1e-6
    seg, length = seg[keep], length[keep]
    if len(seg) < 2:
        return []
    headings = [_heading(d) for d in seg]
    cum = np.cumsum(length)
    clusters: list[list[float]] = []
    for i in range(len(seg) - 1):
        at, angle = float(cum[i]), wrap_angle(headings[i + 1] - headings[i])
        if clusters and at - clusters[-1][0] < TURN_CLUSTER:
            clusters[-1][1] = at
            clusters[-1][2] += angle
        else:
            clusters.append([at, at, angle])
    return [(a, b, angle) for a, b, angle in clusters]


def _path_heading(path: np.ndarray, s: float) -> float:
    """Heading (rad) of the path segment at arc length s (the first segment before, the last after)."""
    seg = np.diff(path[:, [0, 2]], axis=0)
    length = np.linalg.norm(seg, axis=1)
    keep = length > 1e-6
    seg, length = seg[keep], length[keep]
    i = min(int(np.searchsorted(np.cumsum(length), s, side="right")), len(seg) - 1)
    return _heading(seg[i])


def _turn_words(angle: float) -> tuple[str, str] | None:
    deg = abs(math.degrees(angle))
    if deg < SLIGHT_TURN_DEG:
        return None
    if deg > AROUND_DEG:
        return ("around", "plain")
    return ("left" if angle > 0 else "right", "slight" if deg < TURN_DEG else "plain")


def _side(bearing: float, ahead_deg: float = 0.0) -> str:
    if abs(math.degrees(bearing)) < ahead_deg:
        return "ahead"
    return "left" if bearing > 0 else "right"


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


def _room_size(room) -> str | None:
    """ "small" / "large" by floor area; a hallway is "long" when it spans LONG_HALLWAY metres."""
    if room_words(room.type) == "hallway":
        return "long" if float(np.ptp(room.polygon, axis=0).max()) > LONG_HALLWAY else None
    if room.area < SMALL_ROOM_M2:
        return "small"
    return "large" if room.area > LARGE_ROOM_M2 else None


def _same_room_visible(scene) -> Visibility:
    def visible(eye: np.ndarray, obj) -> bool:
        room = scene.room_at(eye[0], eye[2], eye[1])
        return room is not None and room.id == obj.room_id

    return visible


@dataclass(frozen=True)
class _Route:
    """The sampled path a plan is built from."""

    scene: object
    path: np.ndarray
    points: np.ndarray
    s: np.ndarray
    is_visible: Visibility

    def point_at(self, at: float) -> np.ndarray:
        return self.points[min(int(np.searchsorted(self.s, at)), len(self.points) - 1)]

    def heading_at(self, at: float) -> float:
        return _path_heading(self.path, at)

    def eye_at(self, at: float) -> np.ndarray:
        return self.point_at(at) + np.array([0.0, EYE_HEIGHT, 0.0])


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
    route = _Route(scene, path, points, s, is_visible or _same_room_visible(scene))
    visits = _room_visits(scene, points, s, room_of or scene_room_lookup(scene))
    if len(visits) < 2 or visits[0][0].id == visits[-1][0].id:
        return None
    events: list[Event] = []

    clusters = turn_clusters(path)
    absorbed = [c for c in clusters if c[0] < START_ABSORB]
    first_heading = route.heading_at(absorbed[-1][1] + 1e-6 if absorbed else 0.0)
    start_angle = wrap_angle(first_heading - start_heading)
    turn = _turn_words(start_angle)
    if turn is not None:
        events.append(Event("start_turn", 0.0, turn=turn, angle=math.degrees(start_angle)))
    events.extend(_away_from(route, first_heading, visits[0][0]))
    turns = [(a, angle) for a, _, angle in clusters
             if START_ABSORB <= a < length - END_IGNORE and _turn_words(angle) is not None]

    crossings, door_turns = [], set()
    for k, (room, s_in, s_out) in enumerate(visits):
        if k == 0:
            events.append(Event("exit", s_out, room=room_words(room.type), room_type=room_words(room.type),
                                size=_room_size(room)))
        else:
            i = int(np.searchsorted(s, s_in))
            before = max(i - int(1.0 / SAMPLE_STEP), 0)
            d = points[i] - points[before]
            seen = {r.type for r, _, _ in visits[:k]}
            phrase = _room_phrase(scene, room, visits[k - 1][0], seen, points[before][[0, 2]], _heading(d[[0, 2]]))
            if phrase is None:
                return None
            at_door = [(a, angle) for a, angle in turns if s_in - DOOR_TURN_DISTANCE <= a <= s_in + 0.5]
            door_turn = _turn_words(at_door[0][1]) if at_door else None
            door_angle = math.degrees(at_door[0][1]) if at_door else None
            door_turns.update(at_door[:1])
            side, ordinal = _doorway(route, visits[k - 1], room, s_in)
            events.append(Event("through" if k < len(visits) - 1 else "enter", s_in, room=phrase,
                                room_type=room_words(room.type), size=_room_size(room), turn=door_turn,
                                side=side, ordinal=ordinal, angle=door_angle))
            crossings.append(s_in)
        events.extend(_passed_landmarks(route, room, s_in, s_out, length))

    previous = [0.0, *crossings]
    for a, angle in turns:
        gap = a - max([p for p in previous if p <= a], default=0.0)
        at_door = (a, angle) in door_turns
        thing, after = (None, False) if at_door else _turn_landmark(route, a)
        place, hallway = _hallway_place(route, visits, a)
        events.append(Event("turn", a, turn=_turn_words(angle), gap=gap, at_door=at_door, angle=math.degrees(angle),
                            other=thing.category if thing else None, other_color=thing.color if thing else None,
                            other_color_needed=bool(thing and _color_needed(thing, scene.objects_in(thing.room_id))),
                            relation="after" if after else None, place=place, room=hallway,
                            room_type="hallway" if hallway else None))
        previous.append(a)
    events.extend(_level_changes(points, s))

    goal_room, goal_in, _ = visits[-1]
    stop = _stop_event(route, goal_room, goal_in, length)
    if stop is None:
        return None
    events = [e for e in events if not (e.kind == "pass" and e.thing == stop.thing and e.color == stop.color)]
    towards = _towards(route, goal_room, goal_in, stop)
    if towards is not None:
        events.append(towards)
    events.append(stop)
    order = {"start_turn": 0, "away": 0.5, "exit": 1, "through": 2, "enter": 2, "towards": 3, "turn": 4, "pass": 5,
             "stairs": 5, "stop": 6, "stop_room": 6}
    events.sort(key=lambda e: (e.at, order[e.kind]))
    return RoutePlan(tuple(events), length)


def _doorway(route: _Route, previous_visit, room, s_in: float) -> tuple[str | None, int | None]:
    """(side of the doorway into `room` seen DOOR_LOOK_BACK m before it, its ordinal among the
    doorways of the previous room passed on that side, None for the first); (None, None)
    without door annotations."""
    scene = route.scene
    prev_room, prev_in, _ = previous_visit
    doors = [d for d in scene.doors if prev_room.id in d.room_ids]
    into = [d for d in doors if room.id in d.room_ids]
    if not into:
        return None, None
    crossing = route.point_at(s_in)[[0, 2]]
    door = min(into, key=lambda d: float(np.linalg.norm(d.center[[0, 2]] - crossing)))
    back = max(s_in - DOOR_LOOK_BACK, 0.0)
    side = _side(wrap_angle(_heading(door.center[[0, 2]] - route.point_at(back)[[0, 2]]) - route.heading_at(back)),
                 DOOR_SIDE_DEG)
    if side == "ahead":
        return side, None
    span = (route.s >= prev_in) & (route.s < s_in - 0.3)
    if not span.any():
        return side, None
    xz, stretch = route.points[span][:, [0, 2]], route.s[span]
    passed = 0
    for other in doors:
        if other.id == door.id:
            continue
        dist = np.linalg.norm(xz - other.center[[0, 2]], axis=1)
        i = int(np.argmin(dist))
        if dist[i] > DOOR_LATERAL or i == 0 or i == len(xz) - 1:
            continue
        bearing = wrap_angle(_heading(other.center[[0, 2]] - xz[i]) - route.heading_at(float(stretch[i])))
        if _side(bearing) == side:
            passed += 1
    return side, (passed + 1 if passed and passed < len(ORDINALS) else None)


def object_place(obj, room) -> str | None:
    """Where an object stands in its room: "corner" (its box within PLACE_GAP of two room edges
    that meet at an angle), "wall" (of one), "middle" (farther than MIDDLE_GAP from every
    edge), else None. Distances are horizontal metres from the box footprint to the polygon edges."""
    poly = np.asarray(room.polygon, dtype=np.float64)
    lo, hi = obj.bbox_min[[0, 2]], obj.bbox_max[[0, 2]]
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    near, gaps = [], []
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        d = b - a
        t = np.clip((corners - a) @ d / max(float(d @ d), 1e-12), 0.0, 1.0)
        gap = float(np.linalg.norm(corners - (a + t[:, None] * d), axis=1).min())
        gaps.append(gap)
        if gap <= PLACE_GAP:
            near.append(d / max(float(np.linalg.norm(d)), 1e-12))
    if any(abs(float(u @ v)) < 0.5 for k, u in enumerate(near) for v in near[k + 1:]):
        return "corner"
    if near:
        return "wall"
    return "middle" if min(gaps) > MIDDLE_GAP else None


def _identifiable(obj, scene) -> bool | None:
    """`_color_needed` of an object among its room's objects."""
    return _color_needed(obj, scene.objects_in(obj.room_id))


def _has_twin(obj, needed: bool, scene, near: np.ndarray) -> bool:
    """Whether another object of the same description (category, and colour when said) lies
    within TWIN_DISTANCE of the point `near` (xz), in any room."""
    for other in scene.objects:
        if other.id == obj.id or other.category != obj.category or (needed and other.color != obj.color):
            continue
        if float(_box_distance(other, near)) < TWIN_DISTANCE:
            return True
    return False


def _passed_landmarks(route: _Route, room, s_in, s_out, length) -> list[Event]:
    """At most one landmark per room: the referable visible object nearest the path stretch
    that the agent passes (module docstring)."""
    s, points, scene = route.s, route.points, route.scene
    span = (s >= s_in) & (s <= min(s_out, length - 1.5))
    if not span.any():
        return []
    xz, stretch_s = points[span][:, [0, 2]], s[span]
    others = scene.objects_in(room.id)
    best = None
    for obj in others:
        dist = _box_distance(obj, xz)
        i = int(np.argmin(dist))
        needed = _color_needed(obj, others)
        if obj.category in FLOOR_CATEGORIES or dist[i] > PASS_DISTANCE or needed is None:
            continue
        if stretch_s[i] < START_ABSORB or i == 0 or i == len(xz) - 1:
            continue
        back = max(float(stretch_s[i]) - DOOR_LOOK_BACK, 0.0)
        ahead = wrap_angle(_heading(obj.center[[0, 2]] - route.point_at(back)[[0, 2]]) - route.heading_at(back))
        if abs(math.degrees(ahead)) > PASS_AHEAD_DEG or not route.is_visible(route.eye_at(float(stretch_s[i])), obj):
            continue
        if _has_twin(obj, needed, scene, xz[i]):
            continue
        if best is None or dist[i] < best[0]:
            best = (dist[i], obj, i, needed)
    if best is None:
        return []
    _, obj, i, needed = best
    side = wrap_angle(_heading(obj.center[[0, 2]] - xz[i]) - route.heading_at(float(stretch_s[i])))
    return [Event("pass", float(stretch_s[i]), thing=obj.category, color=obj.color, color_needed=needed,
                  side=_side(side), place=object_place(obj, room))]


def _turn_landmark(route: _Route, at: float):
    """(the identifiable visible object nearest a turn's corner within TURN_LANDMARK_DISTANCE, or
    None; whether the path passes it more than 0.6 m before the corner)."""
    scene, corner = route.scene, route.point_at(at)
    best = None
    for obj in scene.objects:
        dist = float(_box_distance(obj, corner[[0, 2]]))
        if obj.category in FLOOR_CATEGORIES or dist > TURN_LANDMARK_DISTANCE:
            continue
        needed = _identifiable(obj, scene)
        if needed is None or _has_twin(obj, needed, scene, corner[[0, 2]]) or not route.is_visible(route.eye_at(at), obj):
            continue
        room = scene.room_at(corner[0], corner[2], corner[1])
        if room is None or room.id != obj.room_id:
            continue
        if best is None or dist < best[0]:
            best = (dist, obj)
    if best is None:
        return None, False
    near = (route.s > at - 3.0) & (route.s <= at)
    closest = route.s[near][int(np.argmin(_box_distance(best[1], route.points[near][:, [0, 2]])))]
    return best[1], bool(closest < at - 0.6)


def _hallway_place(route: _Route, visits, at: float) -> tuple[str | None, str | None]:
    """(place, hallway words) of a turn inside a hallway (see `Event.place`); (None, None)."""
    for room, s_in, s_out in visits:
        if room_words(room.type) != "hallway" or not s_in <= at <= s_out:
            continue
        corner = route.point_at(at)
        h = route.heading_at(max(at - 0.3, 0.0))
        ahead = corner + 1.5 * np.array([-math.sin(h), 0.0, -math.cos(h)])
        if not room.contains(ahead[0], ahead[2]):
            return "end", "hallway"
        if s_in + (s_out - s_in) / 3 < at < s_out - (s_out - s_in) / 3:
            return "halfway", "hallway"
    return None, None


def _away_from(route: _Route, first_heading: float, start_room) -> list[Event]:
    """ "walk away from the X": an identifiable object of the start room within 1.2 m of the
    start and more than 120 deg behind the first direction of travel."""
    start = route.path[0][[0, 2]]
    others = route.scene.objects_in(start_room.id)
    for obj in sorted(others, key=lambda o: (float(_box_distance(o, start)), o.id)):
        if float(_box_distance(obj, start)) > TURN_LANDMARK_DISTANCE:
            break
        needed = _color_needed(obj, others)
        bearing = wrap_angle(_heading(obj.center[[0, 2]] - start) - first_heading)
        if obj.category in FLOOR_CATEGORIES or needed is None or abs(math.degrees(bearing)) < 120.0:
            continue
        return [Event("away", 0.05, thing=obj.category, color=obj.color, color_needed=needed)]
    return []


def _level_changes(points: np.ndarray, s: np.ndarray) -> list[Event]:
    """A "stairs" event where the path climbs or descends LEVEL_CHANGE metres or more (at the
    sample where it has gone 0.3 m of the way)."""
    rise = points[-1, 1] - points[0, 1]
    if abs(rise) < LEVEL_CHANGE:
        return []
    i = int(np.argmax(np.abs(points[:, 1] - points[0, 1]) >= 0.3))
    return [Event("stairs", float(s[i]), direction="up" if rise > 0 else "down")]


def _stop_event(route: _Route, goal_room, goal_in: float, length: float) -> Event | None:
    scene, goal = route.scene, route.path[-1]
    others = scene.objects_in(goal_room.id)
    candidates = []
    for obj in others:
        extent = obj.bbox_max[[0, 2]] - obj.bbox_min[[0, 2]]
        dist = float(_box_distance(obj, goal[[0, 2]]))
        if dist <= STOP_DISTANCE and extent.max() <= STOP_LANDMARK_SIZE and _color_needed(obj, others) is not None:
            candidates.append((dist, obj.id, obj))
    inside = length - goal_in <= JUST_INSIDE
    words = room_words(goal_room.type)
    if candidates:
        candidates.sort(key=lambda c: c[:2])
        obj = candidates[0][2]
        needed = _color_needed(obj, others)
        relation, other = None, None
        bearing = _heading(obj.center[[0, 2]] - goal[[0, 2]])
        for _, _, o in candidates[1:]:
            if o.category == obj.category:
                continue
            if abs(math.degrees(wrap_angle(_heading(o.center[[0, 2]] - goal[[0, 2]]) - bearing))) >= BETWEEN_DEG:
                relation, other = "between", o
                break
        if relation is None:
            near = [o for o in others if o.id != obj.id and o.category != obj.category and o.category not in FLOOR_CATEGORIES
                    and _color_needed(o, others) is False and _box_gap(obj, o) <= NEXT_TO_DISTANCE]
            if near:
                relation, other = "next to", min(near, key=lambda o: (_box_gap(obj, o), o.id))
        return Event("stop", length, thing=obj.category, color=obj.color, color_needed=needed, place=object_place(obj, goal_room),
                     room=words, room_type=words, size=_room_size(goal_room), relation=relation,
                     other=other.category if other else None, other_color=other.color if other else None,
                     other_color_needed=bool(other and _color_needed(other, others)), inside=inside)
    far = np.linalg.norm(goal_room.polygon - goal[[0, 2]], axis=1).max()
    if far <= SUCCESS_DISTANCE or inside:  # the whole room lies within the success radius, or the goal is at its door
        return Event("stop_room", length, room=words, room_type=words, size=_room_size(goal_room), inside=inside)
    return None


def _towards(route: _Route, goal_room, goal_in: float, stop: Event) -> Event | None:
    """ "walk towards the X" at the goal room's doorway when the stop landmark is visible and ahead there."""
    if stop.kind != "stop" or route.s[-1] - goal_in < 2.0:
        return None
    obj = next(o for o in route.scene.objects_in(goal_room.id) if o.category == stop.thing and o.color == stop.color)
    at = goal_in + 0.3
    bearing = wrap_angle(_heading(obj.center[[0, 2]] - route.point_at(at)[[0, 2]]) - route.heading_at(at))
    if abs(math.degrees(bearing)) > TOWARDS_DEG or not route.is_visible(route.eye_at(at), obj):
        return None
    return Event("towards", at, thing=stop.thing, color=stop.color, color_needed=stop.color_needed)


# ---------------------------------------------------------------- wording

ROOM_SYNONYMS: dict[str, tuple[str, ...]] = {
    "hallway": ("hall", "corridor", "passageway"), "living room": ("lounge", "family room", "sitting room"),
    "bathroom": ("restroom", "washroom"), "dining room": ("dining area",), "office": ("study",),
    "laundry room": ("laundry", "utility room"),
}
"""Other names of a room type (said instead of the type half the time)."""
OBJECT_SYNONYMS: dict[str, tuple[str, ...]] = {
    "couch": ("sofa",), "tv": ("television", "tv screen"), "fridge": ("refrigerator",), "bathtub": ("tub", "bath tub"),
    "shelves": ("bookshelf", "shelf", "bookcase", "shelving"), "washer": ("washing machine",),
    "rug": ("carpet", "mat", "area rug"), "plant": ("potted plant", "house plant"), "counter": ("countertop",),
    "cabinet": ("cupboard",), "nightstand": ("night stand", "bedside table", "end table"), "stove": ("oven", "cooker"),
    "dresser": ("chest of drawers",), "lamp": ("floor lamp",), "sink": ("basin",), "armchair": ("arm chair",),
    "dryer": ("drying machine",), "desk": ("work desk",), "table": ("dining table",),
}
"""Other names of an object category (said instead of the category half the time; none is
another category's name)."""
COLOR_SYNONYMS: dict[str, tuple[str, ...]] = {
    "gray": ("grey",), "beige": ("tan", "cream"), "wooden": ("wood",), "silver": ("metal", "steel"),
    "brown": ("dark brown",), "yellow": ("golden",),
}
"""Other words for a colour (said instead of it a third of the time; colours never share a synonym)."""
PLACE_WORDS = {"corner": ("in the corner", "in the corner of the room"),
               "wall": ("against the wall", "by the wall", "along the wall"),
               "middle": ("in the middle of the room", "in the center of the room")}
"""How an object's place in its room is said (`object_place`)."""
SIZE_WORDS = {"small": ("small", "little", "tiny"), "large": ("large", "big", "huge"), "long": ("long",)}

_W = {
    "exit": ("exit the {room}", "walk out of the {room}", "leave the {room}", "go out of the {room}",
             "head out of the {room}", "step out of the {room}", "get out of the {room}", "move out of the {room}",
             "walk out of this {room}", "exit this {room}", "leave this {room}", "go out the {room}",
             "exit the {room} you are in", "walk out the door of the {room}", "leave the {room} you are in",
             "head out the door of the {room}"),
    "exit_into": ("exit the {room} into the {next}", "walk out of the {room} into the {next}",
                  "go from the {room} into the {next}", "leave the {room} and enter the {next}",
                  "step out of the {room} into the {next}", "head out of the {room} to the {next}",
                  "move from the {room} to the {next}"),
    "enter": ("enter the {room}", "walk into the {room}", "go into the {room}", "head into the {room}",
              "step into the {room}", "proceed into the {room}", "continue into the {room}", "go in the {room}",
              "make your way into the {room}", "go inside the {room}", "walk inside the {room}",
              "move into the {room}", "walk in the {room}"),
    "door": ("take the {door} into the {room}", "go through the {door} into the {room}",
             "walk through the {door} and into the {room}", "use the {door} to enter the {room}",
             "enter the {room} through the {door}", "go through the {door} to the {room}",
             "take the {door} that leads to the {room}", "go through the {door} leading into the {room}",
             "walk through the {door} which leads into the {room}"),
    "enter_turn": ("{turn} into the {room}", "{turn} and enter the {room}", "{turn} and walk into the {room}",
                   "{turn} to go into the {room}"),
    "through": ("walk through the {room}", "go through the {room}", "cross the {room}", "continue through the {room}",
                "pass through the {room}", "walk across the {room}", "make your way through the {room}",
                "proceed through the {room}", "head through the {room}", "go across the {room}",
                "travel through the {room}", "move through the {room}"),
    "through_turn": ("{turn} into the {room}", "{turn} and go through the {room}", "{turn} to enter the {room}",
                     "{turn} into the {room} and cross it"),
    "through_hallway": ("walk down the {room}", "go down the {room}", "walk along the {room}", "head down the {room}",
                        "follow the {room}", "continue down the {room}", "travel down the {room}"),
    "pass": ("walk past the {thing}", "go past the {thing}", "pass the {thing} on your {side}", "walk by the {thing}",
             "continue past the {thing}", "pass the {thing}", "move past the {thing}", "keep the {thing} on your {side}",
             "head past the {thing}", "go by the {thing}", "walk past the {thing} on your {side}",
             "you will pass the {thing} on your {side}", "walk forward past the {thing}", "go straight past the {thing}",
             "pass by the {thing}", "walk alongside the {thing}", "continue forward past the {thing}"),
    "pass_see": ("you will see a {thing} on your {side}", "you should see a {thing} to your {side}",
                 "you will notice a {thing} on your {side}", "the {thing} will be on your {side}",
                 "you will find a {thing} on your {side}"),
    "towards": ("walk towards the {thing}", "head towards the {thing}", "go towards the {thing}",
                "move towards the {thing}", "walk straight towards the {thing}", "head straight toward the {thing}",
                "walk toward the {thing}", "approach the {thing}", "walk in the direction of the {thing}",
                "head in the direction of the {thing}", "continue towards the {thing}",
                "you will see the {thing} ahead, walk towards it", "look for the {thing} ahead and walk to it",
                "the {thing} will be visible ahead, go towards it"),
    "stop": ("stop next to the {thing}", "stop near the {thing}", "wait by the {thing}", "stop in front of the {thing}",
             "stop beside the {thing}", "wait next to the {thing}", "stop at the {thing} in the {room}",
             "stop once you reach the {thing}", "stand next to the {thing}", "wait near the {thing}",
             "stop when you get to the {thing}", "your goal is next to the {thing}", "stop right by the {thing}",
             "stop by the {thing}", "wait in front of the {thing}", "stop as soon as you reach the {thing}",
             "stop close to the {thing}", "you are done once you reach the {thing}", "halt by the {thing}",
             "your destination is the {thing}", "stop near the {thing} and wait", "pause next to the {thing}",
             "remain standing by the {thing}", "stay near the {thing}", "stop at the {thing}",
             "stop walking when you reach the {thing}", "your final destination is next to the {thing}",
             "the end point is by the {thing}", "stop directly in front of the {thing}",
             "come to a halt beside the {thing}", "stand still near the {thing}", "stop facing the {thing}",
             "stop when you are near the {thing}", "wait close to the {thing}", "your goal is the {thing}",
             "find the {thing} and stop there", "stop and wait near the {thing}", "stop right next to the {thing}",
             "your stopping point is the {thing}", "end next to the {thing}", "stop and stand by the {thing}",
             "arrive at the {thing} and stop", "come to the {thing} and halt"),
    "stop_it": ("stop in front of it", "stop when you reach it", "stop next to it", "wait there", "stop there",
                "stop once you get there", "wait beside it", "stop right there"),
    "stop_between": ("stop between the {thing} and the {other}", "wait between the {thing} and the {other}",
                     "stand between the {thing} and the {other}", "stop in between the {thing} and the {other}"),
    "stop_next_to": ("stop by the {thing} next to the {other}", "wait near the {thing} next to the {other}",
                     "stop at the {thing} beside the {other}", "stop in front of the {thing} near the {other}"),
    "stop_inside": ("stop just inside the {room} by the {thing}", "wait just inside the {room} near the {thing}"),
    "stop_room": ("stop inside the {room}", "wait in the {room}", "stop once you are in the {room}", "stop in the {room}",
                  "stand inside the {room}", "wait once you reach the {room}", "stop as soon as you are in the {room}"),
    "stop_room_inside": ("stop just inside the {room}", "wait just inside the {room}", "stand just inside the {room}",
                         "stop just inside the {room} and wait", "step just inside the {room} and stop",
                         "stop just inside the entrance to the {room}"),
    "stairs_up": ("go up the stairs", "walk up the stairs", "climb the stairs", "take the stairs up", "head upstairs",
                  "go upstairs", "walk up the steps"),
    "stairs_down": ("go down the stairs", "walk down the stairs", "take the stairs down", "head downstairs",
                    "go downstairs", "walk down the steps"),
    "turn_plain": ("turn {dir}", "turn to your {dir}", "take a {dir}", "make a {dir}", "go {dir}", "take a {dir} turn",
                   "make a {dir} turn", "turn to the {dir}", "head {dir}", "hang a {dir}", "swing {dir}",
                   "turn towards the {dir}"),
    "turn_immediate": ("take an immediate {dir}", "immediately turn {dir}", "turn {dir} immediately"),
    "around_immediate": ("immediately turn around", "turn around immediately"),
    "turn_sharp": ("take a sharp {dir}", "make a sharp {dir}", "turn sharply {dir}", "make a hard {dir}"),
    "turn_degrees": ("turn {n} degrees to your {dir}", "turn {n} degrees {dir}", "make a {n} degree turn to the {dir}",
                     "turn {dir} {n} degrees"),
    "around_degrees": ("turn 180 degrees", "make a 180 degree turn", "turn around 180 degrees"),
    "turn_slight": ("turn slightly {dir}", "bear {dir}", "veer {dir}", "make a slight {dir}", "go slightly {dir}",
                    "take a slight {dir}", "curve {dir}", "turn a little to the {dir}", "veer slightly to the {dir}"),
    "turn_around": ("turn around", "make a u-turn", "turn all the way around", "turn back"),
    "start_plain": ("turn {dir}", "turn to your {dir}", "face {dir}", "turn to the {dir}", "rotate {dir}",
                    "first turn {dir}", "start by turning {dir}", "turn {dir} first", "go {dir}"),
    "start_pivot": ("pivot {dir}", "rotate yourself to the {dir}", "swivel {dir}", "turn yourself {dir}"),
    "start_slight": ("turn slightly {dir}", "bear {dir}", "face slightly {dir}", "turn a little {dir}",
                     "turn slightly to your {dir}"),
    "start_around": ("turn around", "turn around", "face the other way", "turn all the way around",
                     "face the opposite direction", "turn back", "turn around to face the other way",
                     "make a u-turn"),
    "after_landmark": ("{turn} after the {other}", "after passing the {other}, {turn}",
                       "once you pass the {other}, {turn}", "walk past the {other} and {turn}"),
    "hallway_end": ("at the end of the {room}, {turn}", "walk to the end of the {room} and {turn}",
                    "go all the way down the {room} and {turn}", "{turn} at the end of the {room}"),
    "hallway_halfway": ("halfway down the {room}, {turn}", "{turn} halfway down the {room}",
                        "walk halfway down the {room} and {turn}"),
    "away": ("walk away from the {thing}", "move away from the {thing}", "with the {thing} behind you, walk forward",
             "go forward, away from the {thing}", "walk forward with the {thing} behind you"),
    "at_landmark": ("{turn} at the {other}", "walk to the {other}, then {turn}", "when you reach the {other}, {turn}",
                    "walk until you reach the {other} and {turn}", "go to the {other} and {turn}",
                    "once you get to the {other}, {turn}", "{turn} when you get to the {other}",
                    "{turn} just past the {other}", "{turn} by the {other}"),
    "short_move": ("walk forward a few steps, then {turn}", "take a few steps forward and {turn}",
                   "go forward a few steps and {turn}", "move ahead a few steps, then {turn}",
                   "walk a few steps and {turn}", "after a few steps, {turn}", "take a couple of steps and {turn}",
                   "walk forward a bit and {turn}", "go a little further and {turn}", "step forward and {turn}"),
    "long_move": ("go straight, then {turn}", "walk straight ahead and {turn}", "continue straight and {turn}",
                  "keep walking straight, then {turn}", "walk forward and {turn}", "go straight ahead and then {turn}",
                  "walk all the way forward and {turn}", "keep going forward and {turn}",
                  "walk straight until you can {turn}", "head straight and {turn}", "go forward and {turn}",
                  "continue forward, then {turn}", "keep heading straight and {turn}",
                  "walk forward for a while, then {turn}", "continue walking and {turn}"),
}
_DOOR_NAMES = ("door", "doorway", "opening", "entrance", "open door", "door frame")
_SIDE_DOOR = ("{door} on your {side}", "{door} to your {side}", "{door} on the {side}", "{door} on the {side} side")
_AHEAD_DOOR = ("{door} ahead", "{door} in front of you", "{door} ahead of you", "{door} straight ahead",
               "{door} directly ahead")
_JOINERS = (" and ", " and ", " then ", ", then ", " and then ", ", ", " and ")
_OPENERS = ("now ", "next ", "then ", "from there ", "after that ", "from here ", "here ")
_FINALLY = ("finally ", "finally ", "in the end ")
_FINISHERS = (" and wait there", " and wait", ". That is your goal", ". You are done", ". Wait there",
              ". This is your destination", ". That is where you should stop", ". You have reached your goal",
              " and stay there", ". You will be at your destination")
_AFTER_ROOM = ("once you are in the {room}, ", "when you enter the {room}, ", "after you enter the {room}, ",
               "as soon as you enter the {room}, ", "inside the {room}, ", "once inside the {room}, ",
               "when you get into the {room}, ", "after entering the {room}, ", "in the {room}, ",
               "upon entering the {room}, ", "when you are in the {room}, ")
_AFTER_EXIT = ("after exiting the {room}, ", "once you are out of the {room}, ", "after you leave the {room}, ",
               "once you leave the {room}, ", "when you exit the {room}, ", "after leaving the {room}, ",
               "as soon as you are out of the {room}, ")
_MOVEMENT = ("walk forward", "go straight", "walk straight", "move forward", "continue straight", "keep walking",
             "go forward", "keep going", "proceed forward", "move ahead")
STYLES = ("terse", "plain", "verbose")
STYLE_WEIGHTS = (0.6, 0.3, 0.1)
"""Share of instructions in each style: terse (no optional clauses), plain, verbose (every
optional clause, more landmarks)."""
SLIGHT_DROP = {"terse": 0.7, "plain": 0.4, "verbose": 0.0}
"""Chance that a slight turn (35-60 deg) is left unsaid, per style."""
DOOR_TURN_DROP = {"terse": 0.5, "plain": 0.25, "verbose": 0.0}
"""Chance that a turn at a doorway is left to the room change that implies it, per style."""


@dataclass
class _Wording:
    """The per-instruction choices of `realize`."""

    rng: np.random.Generator
    style: str
    last_turn: str | None = None

    def pick(self, options) -> str:
        """A random option; terse instructions pick from the first half (the short ones come first)."""
        n = max(1, (len(options) + 1) // 2) if self.style == "terse" else len(options)
        return str(options[int(self.rng.integers(n))])

    def chance(self, p: float) -> bool:
        return bool(self.rng.random() < p)

    def room(self, event: Event) -> str:
        room = event.room
        if event.room_type in ROOM_SYNONYMS and self.chance(0.5):
            room = room.replace(event.room_type, self.pick(ROOM_SYNONYMS[event.room_type]), 1)
        if event.size and self.chance({"terse": 0.1, "plain": 0.35, "verbose": 0.7}[self.style]):
            other = room.startswith("other ")
            room = ("other " if other else "") + f"{self.pick(SIZE_WORDS[event.size])} " + room[6 if other else 0:]
        return room

    def thing(self, category: str, color: str | None, needed: bool) -> str:
        name = category
        if category in OBJECT_SYNONYMS and self.chance(0.5):
            name = self.pick(OBJECT_SYNONYMS[category])
        if color and (needed or self.chance({"terse": 0.1, "plain": 0.35, "verbose": 0.6}[self.style])):
            if color in COLOR_SYNONYMS and self.chance(0.33):
                color = self.pick(COLOR_SYNONYMS[color])
            name = f"{color} {name}"
        return name

    def placed(self, name: str, place: str | None) -> str:
        """`name` with its place in the room ("the plant in the corner") some of the time."""
        if place is None or not self.chance({"terse": 0.05, "plain": 0.3, "verbose": 0.6}[self.style]):
            return name
        return f"{name} {self.pick(PLACE_WORDS[place])}"

    def turn(self, turn: tuple[str, str], angle: float | None = None, start: bool = False) -> str:
        """A turn command; "again" when the previous turn went the same way, degrees when the
        angle is within 10 deg of 45, 90 or 180, "sharp" beyond SHARP_TURN_DEG."""
        direction, sharpness = turn
        again, self.last_turn = direction == self.last_turn and not start, direction
        deg = abs(angle) if angle is not None else None
        if deg is not None and self.chance(0.15):
            if direction == "around" and deg >= 170.0:
                return self.pick(_W["around_degrees"])
            n = next((n for n in (45, 90) if abs(deg - n) <= 10.0), None)
            if n is not None and direction != "around":
                word = self.pick(("90", "ninety")) if n == 90 else "45"
                return self.pick(_W["turn_degrees"]).format(n=word, dir=direction)
        if deg is not None and direction != "around" and deg >= SHARP_TURN_DEG and not start and self.chance(0.3):
            return self.pick(_W["turn_sharp"]).format(dir=direction)
        prefix = "start" if start else "turn"
        key = f"{prefix}_around" if direction == "around" else f"{prefix}_{sharpness}"
        if start and key == "start_plain" and self.chance(0.15):
            key = "start_pivot"
        text = self.pick(_W[key]).format(dir=direction)
        return f"{text} again" if again and direction != "around" and self.chance(0.4) else text

    def door(self, event: Event) -> str | None:
        if event.side is None:
            return None
        name = self.pick(_DOOR_NAMES)
        if event.ordinal:
            name = f"{ORDINALS[event.ordinal - 1]} {name}"
        if event.side == "ahead":
            return self.pick(_AHEAD_DOOR).format(door=name)
        return self.pick(_SIDE_DOOR).format(door=name, side=event.side)


def _stop_clause(event: Event, w: _Wording) -> str:
    thing = w.thing(event.thing, event.color, event.color_needed)
    if not event.relation:
        thing = w.placed(thing, event.place)
    room = w.room(event)
    if event.relation and w.chance(0.5):
        other = w.thing(event.other, event.other_color, event.other_color_needed)
        key = "stop_between" if event.relation == "between" else "stop_next_to"
        return w.pick(_W[key]).format(thing=thing, other=other)
    if event.inside and w.chance(0.6):
        return w.pick(_W["stop_inside"]).format(thing=thing, room=room)
    return w.pick(_W["stop"]).format(thing=thing, room=room)


def _rotates(event: Event | None) -> bool:
    """Whether the clause of `event` ends with a rotation (so the next rotation needs a movement first)."""
    return event is not None and (event.kind in ("turn", "start_turn") or
                                  event.kind in ("through", "enter") and event.turn is not None)


def _clause(event: Event, w: _Wording, previous: Event | None) -> str | None:
    """The words of one event (None: an optional event left out in this style)."""
    if event.turn is not None and event.turn[1] == "slight" and w.chance(SLIGHT_DROP[w.style]):
        if event.kind in ("start_turn", "turn"):
            return None
        event = replace(event, turn=None)
    if event.kind in ("through", "enter") and event.turn is not None and w.chance(DOOR_TURN_DROP[w.style]):
        event = replace(event, turn=None)  # the room change implies the turn at its doorway
    if event.kind == "start_turn":
        return w.turn(event.turn, event.angle, start=True)
    if event.kind == "away":
        if not w.chance({"terse": 0.0, "plain": 0.3, "verbose": 0.7}[w.style]):
            return None
        return w.pick(_W["away"]).format(thing=w.thing(event.thing, event.color, event.color_needed))
    if event.kind == "turn":
        if event.at_door:
            return None
        turn = w.turn(event.turn, event.angle)
        text = None
        if event.other and w.chance(0.8):
            other = w.thing(event.other, event.other_color, event.other_color_needed)
            key = "after_landmark" if event.relation == "after" else "at_landmark"
            text = w.pick(_W[key]).format(turn=turn, other=other)
        elif event.place and w.chance(0.7):
            text = w.pick(_W[f"hallway_{event.place}"]).format(turn=turn, room=w.room(event))
        if text is not None:
            return f"{w.pick(_MOVEMENT)} and {text}" if _rotates(previous) and text.startswith(turn) else text
        if event.gap is not None and event.gap < 1.5 and not _rotates(previous) and w.chance(0.3):
            key = "around_immediate" if event.turn[0] == "around" else "turn_immediate"
            return w.pick(_W[key]).format(dir=event.turn[0])
        if _rotates(previous) or event.gap is not None and (event.gap >= 1.0 and w.chance(0.6)):
            key = "short_move" if event.gap is not None and event.gap < SHORT_MOVE else "long_move"
            return w.pick(_W[key]).format(turn=turn)
        return turn
    if event.kind in ("exit", "through", "enter"):
        room = w.room(event)
        if event.kind == "through" and event.room_type == "hallway" and event.turn is None and w.chance(0.4):
            return w.pick(_W["through_hallway"]).format(room=room)
        if event.turn is not None:
            key = "enter_turn" if event.kind == "enter" else "through_turn"
            text = w.pick(_W[key]).format(turn=w.turn(event.turn, event.angle), room=room)
            return f"{w.pick(_MOVEMENT)} and {text}" if _rotates(previous) else text
        if event.kind == "through" and w.chance({"terse": 0.8, "plain": 0.5, "verbose": 0.0}[w.style]):
            return None
        door = w.door(event)
        if door and event.kind != "exit" and w.chance({"terse": 0.2, "plain": 0.4, "verbose": 0.7}[w.style]):
            return w.pick(_W["door"]).format(door=door, room=room)
        return w.pick(_W[event.kind]).format(room=room)
    if event.kind == "pass":
        thing = w.placed(w.thing(event.thing, event.color, event.color_needed), event.place)
        return w.pick(_W["pass_see" if w.chance(0.2) else "pass"]).format(thing=thing, side=event.side)
    if event.kind == "towards":
        if not w.chance({"terse": 0.0, "plain": 0.2, "verbose": 0.6}[w.style]):
            return None
        return w.pick(_W["towards"]).format(thing=w.thing(event.thing, event.color, event.color_needed))
    if event.kind == "stairs":
        return w.pick(_W[f"stairs_{event.direction}"])
    if event.kind == "stop":
        if previous is not None and previous.kind == "towards" and not event.relation and w.chance(0.6):
            return w.pick(_W["stop_it"])
        return _stop_clause(event, w)
    if event.kind == "stop_room":
        key = "stop_room_inside" if event.inside and w.chance(0.7) else "stop_room"
        return w.pick(_W[key]).format(room=w.room(event))
    raise ValueError(f"unknown event kind {event.kind!r}")


def _exit_merge(events: tuple[Event, ...], w: _Wording) -> int | None:
    """Index of the room event said together with the exit ("exit the bedroom into the hallway"):
    the one right after the exit when no turn is made at its doorway (chosen at random); None."""
    for i, e in enumerate(events[:-1]):
        following = events[i + 1]
        if e.kind == "exit" and following.kind in ("through", "enter") and following.turn is None:
            return i + 1 if w.chance({"terse": 0.8, "plain": 0.5, "verbose": 0.3}[w.style]) else None
    return None


def realize(plan: RoutePlan, rng: np.random.Generator) -> str:
    """One English instruction for `plan` (sentences of one to three clauses)."""
    style = STYLES[int(rng.choice(len(STYLES), p=STYLE_WEIGHTS))]
    w = _Wording(rng, style)
    passes = [i for i, e in enumerate(plan.events) if e.kind == "pass"]
    count = {"terse": 0, "plain": int(rng.choice([0, 0, 1])), "verbose": MAX_PASSED}[style]
    keep = set(rng.permutation(passes)[:count].tolist()) if passes else set()
    clauses: list[tuple[Event, str]] = []
    merged = _exit_merge(plan.events, w)
    for i, e in enumerate(plan.events):
        if e.kind == "pass" and i not in keep or i == merged:
            continue
        if i + 1 == merged:  # tagged with the room entered, so that it is never made a subordinate clause
            text = w.pick(_W["exit_into"]).format(room=w.room(e), next=w.room(plan.events[merged]))
            clauses.append((replace(plan.events[merged], kind="exit_into"), text))
            continue
        text = _clause(e, w, clauses[-1][0] if clauses else None)
        if text is not None:
            clauses.append((e, text))
    if plan.events[-1].kind in ("stop", "stop_room") and "wait" not in clauses[-1][1] and w.chance(0.08):
        clauses[-1] = (clauses[-1][0], clauses[-1][1] + w.pick(_FINISHERS))
    sentences: list[str] = []
    i = 0
    sizes = {"terse": [2, 2, 3], "plain": [1, 2, 2, 3], "verbose": [1, 2, 2, 3]}[style]
    while i < len(clauses):
        size = int(rng.choice(sizes))
        group = clauses[i:i + size]
        text = group[0][1]
        for k, ((prev_event, _), (_, c)) in enumerate(zip(group, group[1:], strict=False)):
            if k == 0 and prev_event.kind in ("enter", "through") and prev_event.turn is None and w.chance(0.3):
                text = w.pick(_AFTER_ROOM).format(room=w.room(prev_event)) + c
            elif k == 0 and prev_event.kind == "exit" and w.chance(0.3):
                text = w.pick(_AFTER_EXIT).format(room=w.room(prev_event)) + c
            else:
                text += w.pick(_JOINERS) + c
        last = i + size >= len(clauses)
        if sentences and last and len(group) <= 2 and w.chance(0.15):
            text = w.pick(_FINALLY) + text
        elif sentences and w.chance(0.1):
            text = w.pick(_OPENERS) + text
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
    fill = {"room": "", "next": "", "thing": "", "other": "", "side": "left", "dir": "left", "door": "", "turn": "",
            "n": "90"}
    groups = (*_W.values(), *ROOM_SYNONYMS.values(), *OBJECT_SYNONYMS.values(), *SIZE_WORDS.values(), _DOOR_NAMES,
              *COLOR_SYNONYMS.values(), *PLACE_WORDS.values(),
              _SIDE_DOOR, _AHEAD_DOOR, _JOINERS, _OPENERS, _FINALLY, _FINISHERS, _AFTER_ROOM, _AFTER_EXIT, _MOVEMENT,
              ORDINALS)
    for group in groups:
        for t in group:
            words.update(tokenize(t.format(**fill)))
    words.update(["right", "left", "around", "on", "the", "with", "other", "up", "down", "again", "ninety", "45", "."])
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
