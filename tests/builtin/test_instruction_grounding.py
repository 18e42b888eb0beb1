"""The generated language agrees with the path, on every episode of the tiny benchmark.

The turn phrases of each instruction are parsed back (the turn templates of the generator make
the grammar) and matched, in order, to heading changes of the episode's shortest path computed
here from the polyline: a "left" phrase needs a left heading change of at least 20 deg at a
place no earlier than the previous phrase's, "around" one of at least 120 deg; the start turn is
measured from the episode's start heading. Passed landmarks are checked against the scene: an
object of the named category lies within 1.5 m of the path, is passed after the first metre and
lies ahead of the agent 1.5 m before that point (not behind the start). Every word is an R2R
word. Every turn of 60 deg or more is an event of the plan (said, or at a doorway implied by the
room change).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from waypoint_vln.builtin import instructions as gen
from waypoint_vln.data.episodes import load_split
from waypoint_vln.data.language import words
from waypoint_vln.data.vocab import r2r_vocab
from waypoint_vln.geometry import wrap_angle
from waypoint_vln.sim.simulator import Simulator

SPLITS = ("train", "val_seen", "val_unseen", "test_withheld")
MIN_AGREEING_DEG = 20.0
AROUND_MIN_DEG = 120.0


def _turn_grammar() -> re.Pattern:
    """One regex over every turn template: group `dir` holds left / right (absent for "around")."""
    keys = ("turn_plain", "turn_slight", "turn_sharp", "turn_degrees", "turn_around", "around_degrees",
            "turn_immediate", "around_immediate",
            "start_plain", "start_pivot", "start_slight", "start_around")
    templates = sorted({t for k in keys for t in gen._W[k]}, key=len, reverse=True)
    alternatives = []
    for t in templates:
        pattern = re.escape(t).replace(r"\{dir\}", "(?P<dir{}>left|right)").replace(r"\{n\}", r"(?:\d+|ninety)")
        alternatives.append(pattern)
    parts = [p.format(i) if "{}" in p else p for i, p in enumerate(alternatives)]
    return re.compile(r"\b(?:" + "|".join(f"(?:{p})" for p in parts) + r")\b")


GRAMMAR = _turn_grammar()


def turn_phrases(text: str) -> list[str]:
    """The directions ("left" / "right" / "around") of the turn phrases of a text, in order."""
    found = []
    for match in GRAMMAR.finditer(text.lower()):
        direction = next((v for v in match.groupdict().values() if v), None)
        found.append(direction or "around")
    return found


def _headings(path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(arc length at the end of each segment, heading of each segment) of a polyline."""
    d = np.diff(path[:, [0, 2]], axis=0)
    length = np.linalg.norm(d, axis=1)
    keep = length > 1e-6
    d, length = d[keep], length[keep]
    return np.cumsum(length), np.arctan2(-d[:, 0], -d[:, 1])


def _heading_at(ends: np.ndarray, headings: np.ndarray, s: float) -> float:
    return float(headings[min(int(np.searchsorted(ends, s, side="right")), len(headings) - 1)])


def turn_sites(path: np.ndarray, start_heading: float) -> list[list[float]]:
    """Per place where the path turns (the start, then each polyline corner in order): the
    heading changes (deg, left positive) measured over a few windows around it."""
    ends, headings = _headings(path)
    sites = [[math.degrees(wrap_angle(_heading_at(ends, headings, s) - start_heading)) for s in (0.05, 0.5, 1.0, 1.5)]]
    for at in ends[:-1]:
        sites.append([math.degrees(wrap_angle(_heading_at(ends, headings, at + after) - _heading_at(ends, headings, at - before)))
                      for before, after in ((0.05, 0.05), (0.2, 1.0), (1.0, 1.0), (0.5, 1.5))])
    return sites


def agrees(direction: str, changes: list[float]) -> bool:
    if direction == "around":
        return any(abs(c) >= AROUND_MIN_DEG for c in changes)
    sign = 1.0 if direction == "left" else -1.0
    return any(sign * c >= MIN_AGREEING_DEG for c in changes)


def match_in_order(phrases: list[str], sites: list[list[float]]) -> bool:
    """Whether each phrase agrees with a site, the sites in path order (one site per phrase)."""
    k = 0
    for direction in phrases:
        while k < len(sites) and not agrees(direction, sites[k]):
            k += 1
        if k == len(sites):
            return False
        k += 1
    return True


@pytest.fixture(scope="module")
def tiny_episodes(tiny_benchmark):
    """(episode, shortest path, simulator) of every tiny episode with a goal."""
    sims: dict[str, Simulator] = {}
    out = []
    for split in SPLITS:
        for episode in load_split(tiny_benchmark, split).episodes:
            sim = sims.setdefault(episode.scene_id, Simulator.from_scene_file(tiny_benchmark / "scenes" / episode.scene_id))
            path = sim.shortest_path(np.asarray(episode.start_position), episode.goal_position)
            out.append((episode, path, sim))
    return out


def test_the_turn_grammar_parses_turn_phrases():
    assert turn_phrases("Turn around and exit the bedroom. Walk to the couch, then turn left. "
                        "Take a slight right into the bedroom on the right and stop.") == ["around", "left", "right"]
    assert turn_phrases("Make a 90 degree turn to the left and walk past the bed on your right.") == ["left"]


def test_turn_phrases_agree_with_the_path_headings(tiny_episodes):
    assert len(tiny_episodes) >= 30
    checked = 0
    for episode, path, _ in tiny_episodes:
        text = episode.instruction.instruction_text
        phrases = turn_phrases(text)
        sites = turn_sites(path, episode.start_heading)
        assert match_in_order(phrases, sites), (episode.episode_id, text, phrases, [[round(c) for c in s] for s in sites])
        checked += len(phrases)
    assert checked > 0


def test_a_wrong_turn_is_caught():
    path = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -4.0], [-4.0, 0.0, -4.0]])  # north, then west: a left turn
    sites = turn_sites(path, start_heading=0.0)
    assert match_in_order(["left"], sites) and not match_in_order(["right"], sites)
    assert not match_in_order(["left", "left"], sites) and not match_in_order(["around"], sites)


def test_every_big_turn_is_in_the_plan(tiny_episodes):
    for episode, path, sim in tiny_episodes:
        plan = gen.plan_route(sim.scene, path, episode.start_heading)
        if plan is None:  # the benchmark planned with ray-cast visibility; the default may reject
            continue
        planned = [e.at for e in plan.events if e.kind == "turn"]
        for first, _, angle in gen.turn_clusters(path):
            if abs(math.degrees(angle)) >= gen.TURN_DEG and gen.START_ABSORB <= first < plan.length - gen.END_IGNORE:
                assert first in planned, (episode.episode_id, first, planned)


def test_passed_landmarks_are_ahead_and_passed(tiny_episodes):
    names = {c: (c, *gen.OBJECT_SYNONYMS.get(c, ())) for c in {o.category for _, _, sim in tiny_episodes for o in sim.scene.objects}}
    pass_verbs = re.compile(r"\b(?:walk|go|continue|move|head) (?:forward |straight )?(?:past|by) the ([a-z ]+?)(?= on | and |,|\.|$| then)"
                            r"|\bpass (?:by )?the ([a-z ]+?)(?= on | and |,|\.|$| then)")
    checked = 0
    for episode, path, sim in tiny_episodes:
        points, s = gen.resample_path(path, gen.SAMPLE_STEP)
        for match in pass_verbs.finditer(episode.instruction.instruction_text.lower()):
            said = (match.group(1) or match.group(2)).split()
            categories = [c for c, ns in names.items() if any(" ".join(said[-len(n.split()):]) == n for n in ns)]
            if not categories:
                continue
            ok = False
            for obj in (o for o in sim.scene.objects if o.category in categories):
                dist = gen._box_distance(obj, points[:, [0, 2]])
                i = int(np.argmin(dist))
                if dist[i] > gen.PASS_DISTANCE or s[i] < gen.START_ABSORB:
                    continue
                back = max(float(s[i]) - 1.5, 0.0)
                j = int(np.searchsorted(s, back))
                heading = gen._path_heading(path, back)
                bearing = wrap_angle(gen._heading(obj.center[[0, 2]] - points[j][[0, 2]]) - heading)
                ok |= abs(math.degrees(bearing)) <= gen.PASS_AHEAD_DEG
            assert ok, (episode.episode_id, episode.instruction.instruction_text, said)
            checked += 1
    assert checked > 0


def test_every_generated_word_is_an_r2r_word(tiny_episodes):
    vocab = r2r_vocab()
    for episode, _, _ in tiny_episodes:
        assert vocab.unknown_words(episode.instruction.instruction_text) == [], episode.episode_id
        assert all(w in vocab.stoi for w in words(episode.instruction.instruction_text))


def test_a_rotation_is_never_followed_by_another_without_a_movement():
    house_path = np.array([[2.0, 0.0, 4.0], [2.0, 0.0, 2.6], [6.0, 0.0, 2.6], [6.0, 0.0, 1.0],
                           [6.0, 0.0, -2.5]])
    from test_instructions import make_house

    plan = gen.plan_route(make_house(), house_path, start_heading=math.pi)
    assert plan.events[0].kind == "start_turn"
    for seed in range(60):
        text = gen.realize(plan, np.random.default_rng(seed)).lower()
        clauses = [c.strip() for c in re.split(r"\. |\.$|,? and then |,? then |,? and |, ", text)]
        for a, b in zip(clauses, clauses[1:], strict=False):
            assert not (GRAMMAR.fullmatch(a) and GRAMMAR.match(b)), text
