"""`train` on bad input: config keys, values and types (YAML and --set), broken or unrunnable
data, and SIGTERM during start-up."""

from __future__ import annotations

import os
import signal

import pytest
from cli_helpers import assert_clean_error, invoke

SPLIT = "val_unseen"


@pytest.fixture
def config_file(tmp_path):
    path = tmp_path / "exp.yaml"
    path.write_text("train:\n  algorithm: il\n  num_envs: 1\nil:\n  iterations: 1\n")
    return path


def train(config_file, data_dir, out_dir, *overrides):
    args = ["train", "--config", config_file, "--no-progress", "--set", f"data_dir={data_dir}", "--set", f"out_dir={out_dir}"]
    for item in overrides:
        args += ["--set", item]
    return invoke(*args)


@pytest.mark.parametrize(("override", "words"), [
    ("il.beta_decay=-3", ["il.beta_decay"]),
    ("il.beta_decay=3", ["il.beta_decay"]),
    ("train.num_envs=-2", ["train.num_envs"]),
    ("train.eval_episodes=-1", ["train.eval_episodes"]),
    ("ppo.num_updates=-10", ["ppo.num_updates"]),
    ("il.lr=nan", ["il.lr", "finite"]),
    ("sim.cell=0", ["cell"]),
    ("train.no_such_key=1", ["train.no_such_key"]),
    ("no_such_group.key=1", ["no_such_group"]),
    ("train.num_envs=abc", ["train.num_envs", "abc"]),
    ("seed=1.5", ["seed"]),
    ("il=3", ["il"]),
    ("model.compact_channels=[4,-8]", ["model.compact_channels"]),
    ("model.compact_channels={a: 1}", ["model.compact_channels"]),
    ("train.num_envs", ["key=value"]),
])
def test_bad_overrides_name_the_key(config_file, tmp_path, override, words):
    out = tmp_path / "run"
    assert_clean_error(train(config_file, tmp_path / "data", out, override), *words)
    assert not out.exists()


@pytest.mark.parametrize(("yaml_text", "words"), [
    ("il:\n  beta_decay: -3\n", ["il.beta_decay"]),
    ("train:\n  num_envs: abc\n", ["train.num_envs"]),
    ("train:\n  bogus: 1\n", ["bogus"]),
    ("train: [1\n", ["exp.yaml", "YAML"]),
    ("- 1\n- 2\n", ["exp.yaml", "mapping"]),
    ("il:\n  iterations: -1\n", ["il.iterations"]),
])
def test_bad_yaml_names_the_file_or_key(tmp_path, yaml_text, words):
    path = tmp_path / "exp.yaml"
    path.write_text(yaml_text)
    assert_clean_error(train(path, tmp_path / "data", tmp_path / "run"), *words)
    assert_clean_error(invoke("train", "--config", tmp_path / "missing.yaml"), "missing.yaml")


@pytest.mark.parametrize(("split", "change", "words"), [
    ("train", lambda raw: raw["episodes"][1].update(episode_id=raw["episodes"][0]["episode_id"]), ["'episode_id'", "duplicate"]),
    ("train", lambda raw: raw["episodes"][0].update(scene_id="../../../outside/evil.glb"), ["'scene_id'"]),
    ("train", lambda raw: raw["episodes"][0]["instruction"].update(instruction_tokens=[1, 2]), ["'instruction_tokens'"]),
    ("train", lambda raw: raw.update(episodes="all"), ["'episodes'"]),
    (SPLIT, lambda raw: raw["episodes"][0]["goals"][0]["position"].__setitem__(1, 50.0), ["episode 1", "'goals[0].position'", "above"]),
    ("train", lambda raw: raw["episodes"][0]["goals"][0].update(position=[500.0, 0.0, 500.0]), ["'goals[0].position'", "off the walkable"]),
])
def test_broken_or_unrunnable_data_is_refused_before_training(broken_copy, config_file, tmp_path, split, change, words):
    data = broken_copy(change, split=split)
    out = tmp_path / "run"
    assert_clean_error(train(config_file, data, out), f"{split}.json.gz", *words)
    assert not out.exists()


def test_a_goal_the_start_cannot_reach_is_refused_before_training(broken_copy, config_file, island_goal, tmp_path):
    data = broken_copy(lambda raw: raw["episodes"][0]["goals"][0].update(position=island_goal), split=SPLIT)
    out = tmp_path / "run"
    assert_clean_error(train(config_file, data, out), f"{SPLIT}.json.gz", "episode 1", "'goals[0].position'", "not reachable")
    assert not out.exists()


def test_sigterm_during_start_up_exits_cleanly(tiny_dir, config_file, tmp_path, monkeypatch):
    import waypoint_vln.train.config as train_config

    loaded = []
    load_experiment = train_config.load_experiment

    def load_then_terminated(*args, **kwargs):   # SIGTERM arrives while the command starts up
        loaded.append(load_experiment(*args, **kwargs))
        os.kill(os.getpid(), signal.SIGTERM)
        raise AssertionError("SIGTERM was not turned into a clean stop")

    monkeypatch.setattr(train_config, "load_experiment", load_then_terminated)
    before = signal.getsignal(signal.SIGTERM)
    result = train(config_file, tiny_dir, tmp_path / "run")
    assert loaded and result.exit_code == 0, result.output
    assert "Traceback" not in result.output and "stopped by SIGTERM" in result.output
    assert signal.getsignal(signal.SIGTERM) == before   # the command leaves no handler behind


def test_an_empty_split_is_refused_naming_it(broken_copy, config_file, tmp_path):
    data = broken_copy(lambda raw: raw.update(episodes=[]), split="train")
    (data / "train" / "train_gt.json.gz").unlink(missing_ok=True)
    out = tmp_path / "run"
    assert_clean_error(train(config_file, data, out), "train.json.gz", "'episodes'", "no episodes")
    assert not out.exists()
