"""`data check`, `data stats`, `scene` and `data generate` on bad input: one clear line, exit != 0."""

from __future__ import annotations

import gzip
import math

import pytest
from cli_helpers import assert_clean_error, assert_ok, invoke

from waypoint_vln.data.placement import MAX_FLOOR_OFFSET
from waypoint_vln.fileio import read_json

SPLIT = "val_unseen"


def first(raw: dict) -> dict:
    return raw["episodes"][0]


def check_problems(data_dir) -> tuple[int, list[str]]:
    result = invoke("data", "check", data_dir / SPLIT / f"{SPLIT}.json.gz")
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    return result.exit_code, [line.strip() for line in result.output.splitlines() if "field" in line]


def test_check_passes_the_intact_benchmark(tiny_dir):
    assert_ok(invoke("data", "check", tiny_dir))


@pytest.mark.parametrize(("change", "field", "words"), [
    (lambda e: e["goals"][0].update(radius=-1.0), "goals[0].radius", "> 0"),
    (lambda e: e["info"].update(geodesic_distance=-2.0), "info.geodesic_distance", "> 0"),
    (lambda e: e.update(reference_path=e["reference_path"][:1]), "reference_path", "one point"),
    (lambda e: e["goals"][0].update(position=list(e["start_position"])), "goals[0].position", "coincides"),
    (lambda e: e["goals"][0].update(position=[500.0, 0.0, 500.0]), "goals[0].position", "off the walkable"),
    (lambda e: e["goals"][0]["position"].__setitem__(1, e["goals"][0]["position"][1] + 50), "goals[0].position", "above"),
    (lambda e: e["start_position"].__setitem__(1, e["start_position"][1] - 3), "start_position", "below"),
    (lambda e: e["goals"][0].update(radius="3"), "goals[0].radius", "number"),
    (lambda e: e.update(trajectory_id="7"), "trajectory_id", "integer"),
    (lambda e: e.update(start_position=[1.0, math.nan, 2.0]), "start_position", "finite"),
    (lambda e: e["goals"][0].update(position=[math.inf, 0.0, 0.0]), "goals[0].position", "finite"),
    (lambda e: e.pop("scene_id"), "scene_id", "missing"),
    (lambda e: e["instruction"].pop("instruction_tokens"), "instruction_tokens", "missing"),
    (lambda e: e.update(scene_id="../../../outside/evil.glb"), "scene_id", ".."),
    (lambda e: e.update(scene_id="/tmp/evil.glb"), "scene_id", "absolute"),
])
def test_check_names_file_episode_and_field(broken_copy, change, field, words):
    data = broken_copy(lambda raw: change(first(raw)))
    code, lines = check_problems(data)
    assert code == 1
    assert any(f"{SPLIT}.json.gz: episode 1: field {field!r}" in line and words in line for line in lines), lines


def test_check_names_a_goal_the_start_cannot_reach(broken_copy, island_goal):
    data = broken_copy(lambda raw: first(raw)["goals"][0].update(position=island_goal))
    code, lines = check_problems(data)
    assert code == 1
    assert any(f"{SPLIT}.json.gz: episode 1: field 'goals[0].position'" in line and "not reachable" in line
               for line in lines), lines


def test_goal_height_tolerance_is_the_documented_one(broken_copy):
    def lift(raw, by):
        first(raw)["goals"][0]["position"][1] += by

    assert check_problems(broken_copy(lambda raw: lift(raw, MAX_FLOOR_OFFSET * 0.5), nesting="ok"))[0] == 0
    assert check_problems(broken_copy(lambda raw: lift(raw, MAX_FLOOR_OFFSET * 2), nesting="bad"))[0] == 1


def test_duplicate_episode_ids_are_refused(broken_copy):
    data = broken_copy(lambda raw: raw["episodes"][1].update(episode_id=first(raw)["episode_id"]))
    code, lines = check_problems(data)
    assert code == 1 and any("field 'episode_id': duplicate" in line for line in lines)


def test_scene_outside_the_data_dir_is_never_loaded(broken_copy, tiny_dir, tmp_path):
    outside = tmp_path / "a" / "outside"     # data is tmp_path/a/b/data: scenes/../../../outside
    outside.mkdir(parents=True)
    real_scene = next((tiny_dir / "scenes").rglob("*.glb"))
    (outside / "evil.glb").write_bytes(real_scene.read_bytes())
    data = broken_copy(lambda raw: [e.update(scene_id="../../../outside/evil.glb") for e in raw["episodes"]])
    assert (data / "scenes" / "../../../outside/evil.glb").resolve() == (outside / "evil.glb").resolve()
    code, lines = check_problems(data)
    assert code == 1 and lines and all("field 'scene_id'" in line for line in lines)
    assert sorted(p.name for p in outside.iterdir()) == ["evil.glb"]


@pytest.mark.parametrize("content", [
    b"garbage", gzip.compress(b"not json"), gzip.compress(b"[1, 2]"),
    gzip.compress(b'{"episodes": 3, "instruction_vocab": {}}'), gzip.compress(b'{"episodes": []}'),
    gzip.compress(b'{"episodes": [{"episode_id": 1}], "instruction_vocab": {"word_list": ["<PAD>"]}}'),
])
def test_stats_and_check_on_unparsable_files_print_one_line(tmp_path, content):
    split = tmp_path / SPLIT / f"{SPLIT}.json.gz"
    split.parent.mkdir(parents=True)
    split.write_bytes(content)
    assert_clean_error(invoke("data", "stats", split), str(split))
    assert_clean_error(invoke("data", "stats", tmp_path), str(split))
    check = invoke("data", "check", split)
    assert check.exit_code == 1 and "Traceback" not in check.output and str(split) in check.output


def test_stats_on_wrong_paths_print_one_line(tmp_path):
    (tmp_path / "notes.txt").write_text("hello")
    assert_clean_error(invoke("data", "stats", tmp_path / "notes.txt"), "notes.txt")
    assert_clean_error(invoke("data", "stats", tmp_path / "missing"), "missing")
    assert_clean_error(invoke("data", "stats", tmp_path), "no split file")


@pytest.mark.parametrize(("args", "words"), [
    (["scene", "generate", "--seed", "-1", "--out", "{tmp}"], "seed"),
    (["scene", "generate", "--seed", "abc", "--out", "{tmp}"], "--seed"),
    (["data", "generate", "--profile", "tiny", "--out", "{tmp}", "--workers", "0"], "--workers"),
    (["data", "generate", "--profile", "tiny", "--out", "{tmp}", "--seed", "-5"], "seed"),
    (["data", "generate", "--profile", "huge", "--out", "{tmp}"], "profile"),
    (["data", "check", "{tmp}", "--limit", "-1"], "--limit"),
    (["scene", "show", "{tmp}/missing.glb", "--out", "{tmp}/x.png"], "missing.glb"),
])
def test_numeric_and_path_options_are_checked(tmp_path, args, words):
    out = tmp_path / "out"
    assert_clean_error(invoke(*[a.replace("{tmp}", str(out)) for a in args]), words)
    assert not out.exists() or not any(out.rglob("*.glb"))


@pytest.mark.parametrize(("options", "words"), [
    (["--size", "0"], ["--size"]), (["--x", "nan", "--z", "0"], ["--x", "finite"]),
    (["--x", "1"], ["--x", "--z"]), (["--heading", "inf"], ["--heading", "finite"]),
])
def test_scene_show_rejects_bad_numbers(tiny_dir, tmp_path, options, words):
    scene = next((tiny_dir / "scenes").rglob("*.glb"))
    assert_clean_error(invoke("scene", "show", scene, "--out", tmp_path / "x.png", *options), *words)
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("content", [b"garbage", b"", b"glTF\x02\x00\x00\x00"])
def test_unreadable_scenes_are_reported_per_episode(broken_copy, content):
    data = broken_copy(lambda raw: None)
    scene = data / "scenes" / first(read_json(data / SPLIT / f"{SPLIT}.json.gz"))["scene_id"]
    scene.write_bytes(content)
    scene.with_suffix(".navgrid.npz").unlink(missing_ok=True)
    code, lines = check_problems(data)
    assert code == 1 and any("field 'scene_id': scene cannot be loaded" in line and scene.name in line for line in lines), lines
    assert_clean_error(invoke("scene", "show", scene, "--out", data / "x.png"), scene.name)


def test_check_accepts_a_split_folder(tiny_dir):
    result = assert_ok(invoke("data", "check", tiny_dir / SPLIT))
    assert f"{SPLIT}.json.gz: 9 episodes, ok" in result.output


def test_stats_reference_must_be_one_split(tiny_dir):
    assert_clean_error(invoke("data", "stats", tiny_dir / SPLIT, "--reference", tiny_dir), "--reference", "one split")
    assert_ok(invoke("data", "stats", tiny_dir / SPLIT, "--reference", tiny_dir / "train"))
