"""VLN-CE episode files: lossless round trip, real splits, and each kind of validation error."""

from __future__ import annotations

import json

import numpy as np
import pytest

from waypoint_vln.data.episodes import (
    BENCHMARK_VERSION_KEY,
    EpisodeFormatError,
    GroundTruth,
    episode_from_json,
    load_split,
    read_episodes,
    read_ground_truth,
    read_split_file,
    validate,
    write_episodes,
    write_split,
)
from waypoint_vln.data.placement import placement_problems
from waypoint_vln.data.vocab import r2r_vocab
from waypoint_vln.fileio import read_json, write_json
from waypoint_vln.sim.navmesh import WalkableGrid


def test_synthetic_split_round_trip_is_lossless(tmp_path, make_episode):
    vocab = r2r_vocab()
    episodes = [make_episode(1), make_episode(2, "Turn left and wait by the bed.")]
    gt = {"1": GroundTruth([[1.0, 0.0, -2.5], [1.0, 0.0, -2.75]], [2, 1, 0], 1)}
    write_split(tmp_path, "train", episodes, vocab, gt)
    split = load_split(tmp_path, "train")
    assert split.episodes == episodes and split.vocab == vocab and split.ground_truth == gt
    assert split.episodes[0].start_heading == pytest.approx(np.radians(60))
    np.testing.assert_array_equal(split.episodes[0].goal_position, [4.0, 0.0, 3.25])


def test_test_split_episodes_have_no_goal_keys(tmp_path, make_episode):
    ep = make_episode()
    ep.goals, ep.reference_path, ep.info = [], [], {}
    assert set(ep.to_json()) == {"episode_id", "trajectory_id", "scene_id", "start_position", "start_rotation", "instruction"}
    write_split(tmp_path, "test", [ep], r2r_vocab())
    assert load_split(tmp_path, "test").episodes[0].goal_position is None


def test_real_splits_load_and_round_trip_byte_for_byte(real_raw, r2r_ce_dir, tmp_path):
    total = 0
    for split, raw in real_raw.items():
        loaded = load_split(r2r_ce_dir, split)
        assert loaded.benchmark_version is None
        total += len(loaded.episodes)
        out = write_episodes(tmp_path / f"{split}.json.gz", loaded.episodes, loaded.vocab)
        assert json.dumps(read_json(out)) == json.dumps(raw), split
    assert total == 16844


def test_the_benchmark_version_is_an_extra_key_read_back_or_refused(tmp_path, make_episode):
    episodes, vocab = [make_episode(1)], r2r_vocab()
    path, _ = write_split(tmp_path, "train", episodes, vocab, benchmark_version="7")
    raw = read_json(path)
    assert raw[BENCHMARK_VERSION_KEY] == "7" and set(raw) == {"episodes", "instruction_vocab", BENCHMARK_VERSION_KEY}
    assert load_split(tmp_path, "train").benchmark_version == "7"
    assert read_split_file(path).episodes == read_episodes(path)[0] == episodes
    write_split(tmp_path, "train", episodes, vocab)
    assert BENCHMARK_VERSION_KEY not in read_json(path) and load_split(tmp_path, "train").benchmark_version is None
    for bad in (7, "", ["7"]):
        write_json(path, {**raw, BENCHMARK_VERSION_KEY: bad})
        with pytest.raises(EpisodeFormatError, match=r"train.json.gz: file: field 'benchmark_version': expected a non-empty string"):
            load_split(tmp_path, "train")


def test_real_ground_truth_round_trip(r2r_ce_dir, tmp_path):
    src = r2r_ce_dir / "val_seen" / "val_seen_gt.json.gz"
    gt = read_ground_truth(src)
    write_json(tmp_path / "gt.json.gz", {k: v.to_json() for k, v in gt.items()})
    assert json.dumps(read_json(tmp_path / "gt.json.gz")) == json.dumps(read_json(src))


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda e: e.pop("scene_id"), "scene_id"),
        (lambda e: e["instruction"].pop("instruction_text"), "instruction_text"),
        (lambda e: e.update(episode_id="7"), "episode_id"),
        (lambda e: e.update(start_position=[1.0, 2.0]), "start_position"),
        (lambda e: e.update(start_rotation=[0, 0, "a", 1]), "start_rotation"),
        (lambda e: e["goals"][0].update(position=None), "goals[0].position"),
        (lambda e: e["reference_path"].append([1.0]), "reference_path[3]"),
        (lambda e: e["instruction"].update(instruction_tokens=[1.5]), "instruction_tokens"),
        (lambda e: e.update(info={"geodesic_distance": "far"}), "info.geodesic_distance"),
    ],
)
def test_structural_errors_name_file_episode_and_field(make_episode, mutate, field):
    raw = make_episode(5).to_json()
    mutate(raw)
    with pytest.raises(EpisodeFormatError) as err:
        episode_from_json(raw, "x/train.json.gz")
    assert err.value.field == field
    assert "x/train.json.gz" in str(err.value) and (err.value.episode_id in (5, "7"))


def test_read_episodes_collects_problems_and_names_file(tmp_path, make_episode):
    good, bad = make_episode(1).to_json(), make_episode(2).to_json()
    del bad["trajectory_id"]
    path = write_json(tmp_path / "train.json.gz", {"episodes": [good, bad], "instruction_vocab": r2r_vocab().to_json()})
    with pytest.raises(EpisodeFormatError, match=r"train.json.gz: episode 2: field 'trajectory_id': missing key"):
        read_episodes(path)
    problems = []
    episodes, _ = read_episodes(path, problems)
    assert [e.episode_id for e in episodes] == [1] and [p.field for p in problems] == ["trajectory_id"]
    write_json(path, {"episodes": []})
    with pytest.raises(EpisodeFormatError, match="instruction_vocab"):
        read_episodes(path)


def _fields(problems):
    return sorted((p.episode_id, p.field) for p in problems)


def test_semantic_validation_errors(make_episode):
    vocab = r2r_vocab()
    eps = [make_episode(i) for i in range(1, 6)]
    eps[0].start_rotation = [0.0, 0.9, 0.0, 0.9]
    eps[1].goals = []
    eps[2].instruction.instruction_tokens[3] = 99999
    eps[3].instruction.instruction_tokens = eps[3].instruction.instruction_tokens[:20]
    eps[4].episode_id = 1
    problems = validate(eps, vocab, file="d/train.json.gz", split="train")
    assert _fields(problems) == [(1, "episode_id"), (1, "start_rotation"), (2, "goals"), (3, "instruction_tokens"), (4, "instruction_tokens")]
    assert all("d/train.json.gz" in str(p) for p in problems)
    assert "norm" in str(problems[0]) or "norm" in str(problems[1])


def test_goals_may_be_missing_only_on_test(make_episode):
    ep = make_episode()
    ep.goals, ep.reference_path, ep.info = [], [], {}
    assert validate([ep], r2r_vocab(), file="f", split="test") == []
    assert _fields(validate([ep], r2r_vocab(), file="f", split="val_seen")) == [(1, "goals"), (1, "info.geodesic_distance"), (1, "reference_path")]


def test_unknown_scene_files_and_off_walkable_positions(tmp_path, make_episode):
    ep = make_episode()
    problems = validate([ep], r2r_vocab(), file="f", split="train", scenes_dir=tmp_path)
    assert _fields(problems) == [(1, "scene_id")] and "not found" in str(problems[0])
    scene = tmp_path / ep.scene_id
    scene.parent.mkdir(parents=True)
    scene.write_bytes(b"glb")

    # a flat floor over x in [0, 5], z in [-3, 4]; only z < 0 (the start, z = -2.5) is walkable
    cell, origin = 0.25, (0.0, -3.0)
    rows, cols = 29, 21
    z = origin[1] + cell * np.arange(rows)[:, None] + np.zeros((1, cols))
    grid = WalkableGrid(cell, origin, z < 0, np.zeros((rows, cols)))

    problems = validate([ep], r2r_vocab(), file="f", split="train", scenes_dir=tmp_path,
                        placement=lambda e: placement_problems(e, grid))
    assert _fields(problems) == [(1, "goals[0].position")]


def test_ground_truth_consistency(make_episode):
    gt = {
        "1": GroundTruth([[0, 0, 0]], [1, 0], 1),
        "9": GroundTruth([[0, 0, 0]], [0], 0),
    }
    problems = validate([make_episode(1)], r2r_vocab(), file="f", split="train", ground_truth=gt)
    assert _fields(problems) == [("1", "locations"), ("9", "<gt entry>")]


def test_load_split_reports_first_problem_and_count(tmp_path, make_episode):
    eps = [make_episode(1), make_episode(2)]
    for ep in eps:
        ep.start_rotation = [0.0, 0.0, 0.0, 2.0]
    write_split(tmp_path, "val_seen", eps, r2r_vocab())
    with pytest.raises(EpisodeFormatError, match=r"episode 1: field 'start_rotation'.*1 more"):
        load_split(tmp_path, "val_seen")
    with pytest.raises(FileNotFoundError, match="val_unseen.json.gz"):
        load_split(tmp_path, "val_unseen")
