"""`data augment`: new paths in the train houses, written as the `train_aug` split of a benchmark."""

from __future__ import annotations

import hashlib
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

from waypoint_vln.builtin.benchmark import (
    AUGMENTED_SPLIT,
    BENCHMARK_VERSION,
    INSTRUCTIONS_PER_PATH,
    NEW_PATH_DISTANCE,
    SPLITS,
    WITHHELD_SPLIT,
    BenchmarkError,
    augment_benchmark,
)
from waypoint_vln.cli import app
from waypoint_vln.data.episodes import load_split
from waypoint_vln.fileio import read_json

PATHS = 3


def _digests(folder):
    return {p.relative_to(folder): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*.json.gz")) if AUGMENTED_SPLIT not in p.parts}


@pytest.fixture(scope="module")
def augmented(tiny_benchmark, tmp_path_factory):
    data = tmp_path_factory.mktemp("augmented") / "data"
    shutil.copytree(tiny_benchmark, data)
    before = _digests(data)
    summary = augment_benchmark(data, PATHS, seed=0, workers=1)
    return data, before, summary


def test_augmented_split_is_train_plus_new_paths_in_train_houses(augmented):
    data, before, summary = augmented
    aug, train = load_split(data, AUGMENTED_SPLIT), load_split(data, "train")
    assert aug.benchmark_version == BENCHMARK_VERSION
    assert [e.episode_id for e in aug.episodes[: len(train.episodes)]] == [e.episode_id for e in train.episodes]
    new = aug.episodes[len(train.episodes):]
    train_scenes = {e.scene_id for e in train.episodes}
    assert summary["new_episodes"] == len(new) == summary["new_paths"] * INSTRUCTIONS_PER_PATH > 0
    assert summary["new_paths"] + summary["paths_short"] == PATHS * len(train_scenes)
    assert {e.scene_id for e in new} <= train_scenes
    # ids continue after every split's; every new episode has its ground truth
    others = [e for name in (*SPLITS, WITHHELD_SPLIT) if name != "test" for e in load_split(data, name).episodes]
    assert min(e.episode_id for e in new) > max(e.episode_id for e in others)
    assert min(e.trajectory_id for e in new) > max(e.trajectory_id for e in others)
    assert all(str(e.episode_id) in aug.ground_truth for e in aug.episodes)
    assert read_json(data / AUGMENTED_SPLIT / "augmentation.json")["episodes"] == len(aug.episodes)
    # the benchmark's own files are untouched
    assert _digests(data) == before


def test_new_paths_repeat_no_train_or_val_seen_path(augmented):
    data, _, _ = augmented
    aug, train = load_split(data, AUGMENTED_SPLIT), load_split(data, "train")
    old = [e for name in ("train", "val_seen") for e in load_split(data, name).episodes]
    for e in aug.episodes[len(train.episodes):]:
        for o in old:
            if o.scene_id == e.scene_id:
                near_start = np.linalg.norm(np.subtract(o.start_position, e.start_position)) < NEW_PATH_DISTANCE
                near_goal = np.linalg.norm(np.subtract(o.goals[0].position, e.goals[0].position)) < NEW_PATH_DISTANCE
                assert not (near_start and near_goal), (e.episode_id, o.episode_id)


def test_augmentation_is_determined_by_its_seed(augmented, tmp_path):
    data, _, _ = augmented
    again = tmp_path / "data"
    shutil.copytree(data, again)
    augment_benchmark(again, PATHS, seed=0, workers=2)
    file = f"{AUGMENTED_SPLIT}/{AUGMENTED_SPLIT}.json.gz"
    assert (again / file).read_bytes() == (data / file).read_bytes()
    augment_benchmark(again, PATHS, seed=1, workers=1)
    assert (again / file).read_bytes() != (data / file).read_bytes()


def test_augment_refuses_what_is_no_builtin_benchmark(tmp_path):
    with pytest.raises(BenchmarkError, match="benchmark.json"):
        augment_benchmark(tmp_path, 2)
    result = CliRunner().invoke(app, ["data", "augment", "--data", str(tmp_path), "--paths-per-scene", "2"])
    assert result.exit_code == 2
    assert "error:" in result.output and "Traceback" not in result.output
